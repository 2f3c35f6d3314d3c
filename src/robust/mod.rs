//! Certificates for the vehicles users have, not the double integrators of the paper: the
//! residual acceleration of a real vehicle under the nominal feedback linearization (model
//! error, current), the heading loop, and the operating-envelope certificate that ties them to
//! the adaptive loop's invariant sets (docs/robustness.md).

mod envelope;
mod residual;
mod sector;
mod yaw;

pub use envelope::{
    BoundarySampler, EnvelopeAxis, EnvelopeBound, EnvelopeCertificate, EnvelopeProblem, EnvelopeReport, Failure, InitialBall, InitialSet,
    SectorReport, Thrust, UltimateEnvelope,
};
pub use residual::{exact_residual, CoefficientBox, CurrentBound, Envelope, ResidualBound, ResidualTerms};
pub use sector::SectorBound;
pub use yaw::{HeadingLoop, YawBound};
