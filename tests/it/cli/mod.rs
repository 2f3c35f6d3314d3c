//! The command line end to end, one folder or file per subcommand as in `src/cli/` (a folder's
//! `bessel_legendre.rs`: the subcommand's Bessel–Legendre options).

mod check;
mod delay_system;
mod design;
mod margin;
mod sdp;
mod simulate;
