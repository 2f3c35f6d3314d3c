//! One module per certification criterion, each implementing
//! [`crate::app::criterion::Criterion`] and registered in [`crate::app::criterion::parse`].

pub mod bessel_legendre;
pub mod theorem1;
pub mod theorem2;
pub mod zero_exclusion;
