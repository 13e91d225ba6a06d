//! # mca-fit
//!
//! Nonlinear least squares (Levenberg–Marquardt in the style of MINPACK `lmder`) on faer,
//! the paper's porosity laws with analytic Jacobians, change-point fits and user laws.
//!
//! Layout: `lm` (the solver on residual vectors), `curve` (y ≈ f(x; p), weights, log space
//! and the uncertainty report), `laws` (Eqs. 15–17 and the exponential law with automatic
//! starts and bounds), `user` (formulas parsed and differentiated by exmex),
//! `change_point` (two laws split at a profiled C*), `error` (`FitError`).
//!
//! Must not know about: automata, samples, files or the command line; it depends on no
//! other mca crate.

pub mod change_point;
pub mod curve;
pub mod error;
pub mod laws;
pub mod lm;
pub mod user;

pub use change_point::{ChangePointReport, ProfilePoint, fit_change_point};
pub use curve::{FitOptions, FitReport, Model, covariance, fit_curve};
pub use error::FitError;
pub use laws::{Law, LawKind};
pub use lm::{Difference, LmOptions, LmSolution, Residuals, StopReason, levenberg_marquardt};
pub use user::ExprModel;
