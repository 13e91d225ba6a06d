//! The typed errors of every fit in this crate.
//!
//! Owns: [`FitError`], one variant per way a fit can refuse or fail, each carrying the data
//! that a caller needs to name the problem in one line. Must not know: how a caller shows
//! errors (exit codes, files, columns): messages speak of points, parameters and indices.

use thiserror::Error;

/// Why a fit was refused or failed. Input problems are detected before any iteration.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// Fewer data points than the fit needs (p, or p + 1 when s² must be estimated).
    #[error("{points} data points but the fit needs at least {needed} ({params} parameters)")]
    TooFewPoints {
        points: usize,
        params: usize,
        needed: usize,
    },
    /// x, y and σ (or start and bounds) have different lengths.
    #[error("length mismatch: {what} has {found} entries, expected {expected}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A data value (x, y or σ) is NaN or infinite.
    #[error("non-finite {what} at point {index}: {value}")]
    NonFiniteData {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// A σ is zero or negative, so its weight 1/σ² is meaningless.
    #[error("non-positive sigma at point {index}: {value}")]
    NonPositiveSigma { index: usize, value: f64 },
    /// Log-space fitting needs y > 0.
    #[error("log-space fit needs y > 0, but point {index} has y = {value}")]
    NonPositiveForLog { index: usize, value: f64 },
    /// A starting value is NaN or infinite.
    #[error("starting value of parameter `{name}` is not finite: {value}")]
    NonFiniteParameter { name: String, value: f64 },
    /// The model (or its Jacobian) is NaN/infinite (or ≤ 0 in log space) at the start.
    #[error("the model is not finite at the starting values (point {index}, x = {x}): {detail}")]
    NonFiniteStart {
        index: usize,
        x: f64,
        detail: &'static str,
    },
    /// A lower bound is above its upper bound, or a bound is NaN.
    #[error("invalid bounds for `{name}`: [{lower}, {upper}]")]
    InvalidBounds {
        name: String,
        lower: f64,
        upper: f64,
    },
    /// The starting value lies outside its box.
    #[error("starting value {value} of `{name}` lies outside its bounds [{lower}, {upper}]")]
    StartOutsideBounds {
        name: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// The Jacobian at the solution has lower rank than the number of parameters: some
    /// combination of parameters is not determined by the data. The best parameters found are
    /// returned so the caller can show them, but no standard errors exist.
    #[error(
        "the Jacobian is singular at the solution (rank {rank} of {params_len}; condition {condition:.3e}): \
         parameters are not separately determined by the data"
    )]
    SingularJacobian {
        rank: usize,
        params_len: usize,
        condition: f64,
        params: Vec<f64>,
        rss: f64,
    },
    /// The model became non-finite at an accepted point (it can only happen in the Jacobian).
    #[error("the model Jacobian is not finite at iteration {iteration}")]
    NonFiniteJacobian { iteration: usize },
    /// The formula of a user law could not be parsed or differentiated.
    #[error("cannot parse expression `{expr}`: {message}")]
    Expression { expr: String, message: String },
    /// A parameter named by the caller is not a variable of the expression.
    #[error("parameter `{name}` is not used by the expression (its parameters: {known})")]
    UnknownParameter { name: String, known: String },
    /// A parameter of the expression got no starting value.
    #[error("parameter `{name}` of the expression has no starting value")]
    MissingStart { name: String },
    /// A built-in law cannot be used as asked (e.g. change-point sides with too few points).
    #[error("{0}")]
    Invalid(String),
}
