//! # mca-fit
//!
//! Nonlinear least squares (Levenberg–Marquardt in the style of MINPACK `lmder`) on faer,
//! the paper's porosity laws with analytic Jacobians, change-point fits and user laws.
//!
//! Must not know about: automata, samples, files or the command line; it depends on no
//! other mca crate.
