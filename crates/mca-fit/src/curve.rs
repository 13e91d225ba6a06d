//! Curve fitting y ≈ f(x; p) on top of the LM solver, and the report with uncertainties.
//!
//! Owns: the [`Model`] trait (a scalar law of one covariate with optional analytic
//! gradient), input validation into typed [`FitError`]s, weights (1/σ²), log-space
//! residuals, and the covariance (JᵀWJ)⁻¹·s² computed from an SVD of the column-scaled
//! Jacobian at the solution. Must not know: which laws exist (`laws.rs`, `user.rs`), files or
//! how a report is printed.
//!
//! Why an SVD of the scaled Jacobian for the covariance rather than inverting JᵀJ: forming
//! JᵀJ squares the condition number (Thurber's columns differ by 10⁵ in scale), and the
//! singular values give the rank test that turns an undetermined parameter into
//! [`FitError::SingularJacobian`] instead of a silently huge standard error.

use crate::error::FitError;
use crate::lm::{self, Difference, LmOptions, LmSolution, Residuals, StopReason};
use faer::{Mat, MatMut};

/// A law y = f(x; p) of one covariate.
pub trait Model {
    /// Parameter names, in the order of the parameter vector.
    fn param_names(&self) -> Vec<String>;
    /// f(x; params).
    fn value(&self, x: f64, params: &[f64]) -> f64;
    /// Writes ∂f/∂pⱼ at x into `grad` and returns true, or returns false when the law has no
    /// analytic gradient (finite differences are used).
    fn gradient(&self, x: f64, params: &[f64], grad: &mut [f64]) -> bool {
        let _ = (x, params, grad);
        false
    }
}

/// Options of [`fit_curve`].
#[derive(Clone, Debug, Default)]
pub struct FitOptions {
    /// Lower bounds per parameter; empty means none (−∞).
    pub lower: Vec<f64>,
    /// Upper bounds per parameter; empty means none (+∞).
    pub upper: Vec<f64>,
    /// Fit ln y against ln f (needs y > 0 and f > 0); σ is then propagated as σ/y.
    pub log_space: bool,
    pub lm: LmOptions,
}

/// Everything a fit says about itself.
#[derive(Clone, Debug)]
pub struct FitReport {
    pub names: Vec<String>,
    pub params: Vec<f64>,
    /// Standard errors √diag(covariance).
    pub stderr: Vec<f64>,
    /// (JᵀWJ)⁻¹·s², with s² = RSS/(n − p) when no σ was given and 1 when σ was given.
    pub covariance: Mat<f64>,
    pub correlation: Mat<f64>,
    /// Σ wᵢ rᵢ² at the solution (in log space when `log_space`).
    pub rss: f64,
    /// RSS/(n − p); NaN when n = p.
    pub reduced_chi2: f64,
    /// n − p.
    pub dof: usize,
    pub n_points: usize,
    pub iterations: usize,
    pub evaluations: usize,
    pub reason: StopReason,
    pub converged: bool,
    /// Parameters held on a bound at the end; their standard errors describe the
    /// unconstrained curvature only and should be read with care.
    pub at_bound: Vec<bool>,
    pub log_space: bool,
    /// Whether σ was given (absolute weights) or s² was estimated from the residuals.
    pub weighted: bool,
    pub analytic_jacobian: bool,
    /// Condition number of the column-scaled Jacobian at the solution.
    pub condition: f64,
    /// What makes the fit's numbers doubtful, one sentence each (empty for a sound fit):
    /// non-finite statistics, parameters the data do not identify, an ill-conditioned
    /// Jacobian. A fit with non-finite statistics is also not `converged`.
    pub warnings: Vec<String>,
}

impl FitReport {
    /// No warning: every parameter finite and determined by the data (a standard error below
    /// [`IDENTIFIED_RELATIVE_STDERR`] times its magnitude), a well-conditioned Jacobian.
    pub fn identifiable(&self) -> bool {
        self.warnings.is_empty()
    }
}

/// A parameter whose standard error exceeds this multiple of its magnitude is not identified
/// by the data (a 100-fold uncertainty: the data say nothing about it).
pub const IDENTIFIED_RELATIVE_STDERR: f64 = 100.0;

/// The condition number of the column-scaled Jacobian above which its covariance carries no
/// digits worth reporting (half of double precision's).
pub const ILL_CONDITIONED: f64 = 1e8;

fn diagnose(
    names: &[String],
    params: &[f64],
    stderr: &[f64],
    rss: f64,
    condition: f64,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if !rss.is_finite() {
        warnings.push(format!(
            "the residual sum of squares is {rss}: the data or the model overflow double precision"
        ));
    }
    for ((name, &value), &se) in names.iter().zip(params).zip(stderr) {
        if !value.is_finite() || !se.is_finite() {
            warnings.push(format!("{name} = {value} ± {se} is not finite"));
        } else if se > IDENTIFIED_RELATIVE_STDERR * value.abs() {
            warnings.push(format!(
                "{name} = {value:e} ± {se:e} is not identified by the data (its standard error \
                 is more than {IDENTIFIED_RELATIVE_STDERR}× its value): fix it, or give data \
                 that constrain it"
            ));
        }
    }
    if condition.is_nan() || condition > ILL_CONDITIONED {
        warnings.push(format!(
            "the Jacobian is ill-conditioned (condition number {condition:.2e}): parameters are \
             nearly dependent and their errors unreliable"
        ));
    }
    warnings
}

/// The weighted residuals of a curve fit.
pub(crate) struct CurveResiduals<'a> {
    model: &'a dyn Model,
    x: &'a [f64],
    /// y, or ln y in log space
    target: Vec<f64>,
    /// √wᵢ
    sqrt_w: Vec<f64>,
    log_space: bool,
    p: usize,
}

impl Residuals for CurveResiduals<'_> {
    fn n_residuals(&self) -> usize {
        self.x.len()
    }
    fn n_params(&self) -> usize {
        self.p
    }
    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        for i in 0..self.x.len() {
            let f = self.model.value(self.x[i], params);
            // ln of f ≤ 0 is NaN/−∞: the solver rejects such a trial point
            let f = if self.log_space { f.ln() } else { f };
            out[i] = self.sqrt_w[i] * (f - self.target[i]);
        }
    }
    fn jacobian(&self, params: &[f64], mut jac: MatMut<'_, f64>) -> bool {
        let mut grad = vec![0.0; self.p];
        for i in 0..self.x.len() {
            if !self.model.gradient(self.x[i], params, &mut grad) {
                return false;
            }
            let scale = if self.log_space {
                self.sqrt_w[i] / self.model.value(self.x[i], params)
            } else {
                self.sqrt_w[i]
            };
            for j in 0..self.p {
                jac[(i, j)] = scale * grad[j];
            }
        }
        true
    }
}

/// A validated problem: residuals plus the box, ready for the solver.
pub(crate) struct Prepared<'a> {
    pub residuals: CurveResiduals<'a>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub weighted: bool,
    pub names: Vec<String>,
}

/// Checks the data, start and bounds and builds the residuals (no iteration yet).
pub(crate) fn prepare<'a>(
    model: &'a dyn Model,
    x: &'a [f64],
    y: &[f64],
    sigma: Option<&[f64]>,
    start: &[f64],
    options: &FitOptions,
) -> Result<Prepared<'a>, FitError> {
    let names = model.param_names();
    let p = names.len();
    let n = x.len();
    let check_len = |what, found: usize, expected| {
        if found != expected {
            Err(FitError::LengthMismatch {
                what,
                expected,
                found,
            })
        } else {
            Ok(())
        }
    };
    check_len("y", y.len(), n)?;
    if let Some(s) = sigma {
        check_len("sigma", s.len(), n)?;
    }
    check_len("start", start.len(), p)?;
    if !options.lower.is_empty() {
        check_len("lower bounds", options.lower.len(), p)?;
    }
    if !options.upper.is_empty() {
        check_len("upper bounds", options.upper.len(), p)?;
    }
    // without σ one degree of freedom is needed to estimate s²
    let needed = if sigma.is_some() { p } else { p + 1 };
    if n < needed.max(1) {
        return Err(FitError::TooFewPoints {
            points: n,
            params: p,
            needed: needed.max(1),
        });
    }
    for (what, v) in [("x", x), ("y", y)] {
        if let Some(i) = v.iter().position(|a| !a.is_finite()) {
            return Err(FitError::NonFiniteData {
                what,
                index: i,
                value: v[i],
            });
        }
    }
    if let Some(s) = sigma {
        if let Some(i) = s.iter().position(|a| !a.is_finite()) {
            return Err(FitError::NonFiniteData {
                what: "sigma",
                index: i,
                value: s[i],
            });
        }
        if let Some(i) = s.iter().position(|&a| a <= 0.0) {
            return Err(FitError::NonPositiveSigma {
                index: i,
                value: s[i],
            });
        }
    }
    if options.log_space
        && let Some(i) = y.iter().position(|&a| a <= 0.0)
    {
        return Err(FitError::NonPositiveForLog {
            index: i,
            value: y[i],
        });
    }
    for j in 0..p {
        if !start[j].is_finite() {
            return Err(FitError::NonFiniteParameter {
                name: names[j].clone(),
                value: start[j],
            });
        }
    }
    let lower: Vec<f64> = if options.lower.is_empty() {
        vec![f64::NEG_INFINITY; p]
    } else {
        options.lower.clone()
    };
    let upper: Vec<f64> = if options.upper.is_empty() {
        vec![f64::INFINITY; p]
    } else {
        options.upper.clone()
    };
    for j in 0..p {
        if lower[j].is_nan() || upper[j].is_nan() || lower[j] > upper[j] {
            return Err(FitError::InvalidBounds {
                name: names[j].clone(),
                lower: lower[j],
                upper: upper[j],
            });
        }
        if start[j] < lower[j] || start[j] > upper[j] {
            return Err(FitError::StartOutsideBounds {
                name: names[j].clone(),
                value: start[j],
                lower: lower[j],
                upper: upper[j],
            });
        }
    }
    let mut grad = vec![0.0; p];
    for i in 0..n {
        let f = model.value(x[i], start);
        if !f.is_finite() {
            return Err(FitError::NonFiniteStart {
                index: i,
                x: x[i],
                detail: "model value is not finite",
            });
        }
        if options.log_space && f <= 0.0 {
            return Err(FitError::NonFiniteStart {
                index: i,
                x: x[i],
                detail: "model value is not positive, so its log is undefined",
            });
        }
        if model.gradient(x[i], start, &mut grad) && grad.iter().any(|g| !g.is_finite()) {
            return Err(FitError::NonFiniteStart {
                index: i,
                x: x[i],
                detail: "model gradient is not finite",
            });
        }
    }
    let sqrt_w: Vec<f64> = match sigma {
        // in log space σ(ln y) ≈ σ/y (first-order propagation)
        Some(s) if options.log_space => (0..n).map(|i| y[i] / s[i]).collect(),
        Some(s) => s.iter().map(|v| 1.0 / v).collect(),
        None => vec![1.0; n],
    };
    let target = if options.log_space {
        y.iter().map(|v| v.ln()).collect()
    } else {
        y.to_vec()
    };
    Ok(Prepared {
        residuals: CurveResiduals {
            model,
            x,
            target,
            sqrt_w,
            log_space: options.log_space,
            p,
        },
        lower,
        upper,
        weighted: sigma.is_some(),
        names,
    })
}

/// Runs the solver on a prepared problem (no uncertainties).
pub(crate) fn solve(
    prep: &Prepared<'_>,
    start: &[f64],
    lm: &LmOptions,
) -> Result<LmSolution, FitError> {
    lm::levenberg_marquardt(&prep.residuals, start, &prep.lower, &prep.upper, lm)
}

/// Fits `model` to (x, y) from `start` and reports parameters with uncertainties.
///
/// `sigma`, when given, are the standard deviations of y (weights 1/σ², covariance not
/// rescaled); otherwise s² = RSS/(n − p) scales the covariance, as NIST and SciPy do.
pub fn fit_curve(
    model: &dyn Model,
    x: &[f64],
    y: &[f64],
    sigma: Option<&[f64]>,
    start: &[f64],
    options: &FitOptions,
) -> Result<FitReport, FitError> {
    let prep = prepare(model, x, y, sigma, start, options)?;
    let sol = solve(&prep, start, &options.lm)?;
    report(&prep, sol)
}

/// Builds the report from a solution: covariance from the Jacobian at the solution.
pub(crate) fn report(prep: &Prepared<'_>, sol: LmSolution) -> Result<FitReport, FitError> {
    let n = prep.residuals.x.len();
    let p = prep.names.len();
    // Central differences when there is no analytic Jacobian: the standard errors are
    // second derivatives of nothing, but they inherit the Jacobian's error, and forward
    // differences (√ε) would cost about half the digits.
    let (jac, extra, _) = lm::jacobian(
        &prep.residuals,
        &sol.params,
        &sol.residuals,
        &prep.lower,
        &prep.upper,
        Difference::Central,
    );
    let dof = n - p;
    let reduced_chi2 = if dof > 0 {
        sol.rss / dof as f64
    } else {
        f64::NAN
    };
    let s2 = if prep.weighted { 1.0 } else { reduced_chi2 };

    let (cov, condition) =
        covariance(&jac, s2).map_err(|(rank, condition)| FitError::SingularJacobian {
            rank,
            params_len: p,
            condition,
            params: sol.params.clone(),
            rss: sol.rss,
        })?;
    let stderr: Vec<f64> = (0..p).map(|j| cov[(j, j)].max(0.0).sqrt()).collect();
    let correlation = Mat::<f64>::from_fn(p, p, |i, j| {
        if i == j {
            1.0
        } else {
            cov[(i, j)] / (stderr[i] * stderr[j])
        }
    });
    let warnings = diagnose(&prep.names, &sol.params, &stderr, sol.rss, condition);
    let finite = sol.rss.is_finite()
        && sol.params.iter().all(|v| v.is_finite())
        && stderr.iter().all(|s| s.is_finite());
    Ok(FitReport {
        names: prep.names.clone(),
        params: sol.params,
        stderr,
        covariance: cov,
        correlation,
        rss: sol.rss,
        reduced_chi2,
        dof,
        n_points: n,
        iterations: sol.iterations,
        evaluations: sol.evaluations + extra,
        // a fit whose statistics are not finite has not converged to anything reportable
        converged: sol.reason.converged() && finite,
        reason: sol.reason,
        at_bound: sol.at_bound,
        log_space: prep.residuals.log_space,
        weighted: prep.weighted,
        analytic_jacobian: sol.analytic_jacobian,
        condition,
        warnings,
    })
}

/// Relative singular-value threshold of the column-scaled Jacobian below which it counts as
/// rank-deficient. Scaling makes the test independent of parameter units; 10⁻¹² leaves
/// about four digits in standard errors at the threshold (their error grows like κ·ε).
const RANK_TOLERANCE: f64 = 1e-12;

/// (JᵀJ)⁻¹·s² via the SVD of J·D⁻¹ (D = column norms), with its condition number; or
/// Err((rank, condition)) when J is rank-deficient.
pub fn covariance(jac: &Mat<f64>, s2: f64) -> Result<(Mat<f64>, f64), (usize, f64)> {
    let (n, p) = jac.shape();
    let norms: Vec<f64> = (0..p)
        .map(|j| lm::enorm(&(0..n).map(|i| jac[(i, j)]).collect::<Vec<_>>()))
        .collect();
    let zero_cols = norms.iter().filter(|&&d| d == 0.0).count();
    if zero_cols > 0 {
        return Err((p - zero_cols, f64::INFINITY));
    }
    let scaled = Mat::<f64>::from_fn(n, p, |i, j| jac[(i, j)] / norms[j]);
    let svd = match scaled.thin_svd() {
        Ok(s) => s,
        Err(_) => return Err((0, f64::INFINITY)),
    };
    let sv: Vec<f64> = (0..p).map(|k| svd.S()[k]).collect();
    let smax = sv.iter().fold(0.0f64, |m, &s| m.max(s));
    let smin = sv.iter().fold(f64::INFINITY, |m, &s| m.min(s));
    let condition = smax / smin;
    let rank = sv.iter().filter(|&&s| s > smax * RANK_TOLERANCE).count();
    if rank < p {
        return Err((rank, condition));
    }
    let v = svd.V();
    let cov = Mat::<f64>::from_fn(p, p, |i, j| {
        let mut sum = 0.0;
        for k in 0..p {
            sum += v[(i, k)] * v[(j, k)] / (sv[k] * sv[k]);
        }
        s2 * sum / (norms[i] * norms[j])
    });
    Ok((cov, condition))
}
