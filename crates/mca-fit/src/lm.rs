//! The Levenberg–Marquardt solver: a port of MINPACK's `lmder`/`lmpar`/`qrsolv` (Moré 1978)
//! with box bounds, on faer's column-pivoted QR.
//!
//! Owns: the [`Residuals`] trait (a vector function r(p) ∈ ℝⁿ and optionally its Jacobian),
//! the trust-region iteration, finite-difference Jacobians, the stop tests and their
//! [`StopReason`]. Must not know: what the residuals mean (curves, weights, log space,
//! parameter names beyond error messages) or how uncertainties are reported — that is
//! `curve.rs`.
//!
//! Why a port rather than a textbook LM: MINPACK's scaled trust region (the step solves
//! min ‖J s + f‖ subject to ‖D s‖ ≤ Δ, with D the running maximum of the Jacobian column
//! norms) and its tests on relative reduction, step and gradient are what make it match the
//! NIST certified values from both starting points; the textbook "multiply λ by 10" scheme
//! does not. The factorisation of J is faer's `col_piv_qr`; the small p×p parts (the
//! Levenberg–Marquardt parameter search and the Givens updates of `qrsolv`) are written out
//! here because faer has no equivalent and they are O(p²).
//!
//! Bounds: an active-set projection. At each Jacobian evaluation a parameter that sits on a
//! bound with the gradient pushing it outwards is held fixed; the trust-region step is solved
//! for the others and clipped to the box. When the clipped step differs from the computed one
//! the predicted reduction is recomputed from ‖f + J s‖ so the ratio test stays honest.

use crate::error::FitError;
use faer::{Mat, MatMut};

/// A residual vector function r: ℝᵖ → ℝⁿ; the solver minimises ‖r(p)‖².
pub trait Residuals {
    /// n, the number of residuals.
    fn n_residuals(&self) -> usize;
    /// p, the number of parameters.
    fn n_params(&self) -> usize;
    /// Writes r(params) into `out` (length n). Non-finite values are allowed: a trial point
    /// that gives them is rejected and the trust region shrinks.
    fn residuals(&self, params: &[f64], out: &mut [f64]);
    /// Writes ∂rᵢ/∂pⱼ into `jac` (n × p) and returns true, or returns false when there is no
    /// analytic Jacobian (the solver then uses finite differences).
    fn jacobian(&self, params: &[f64], jac: MatMut<'_, f64>) -> bool {
        let _ = (params, jac);
        false
    }
}

/// Finite-difference scheme used when the problem has no analytic Jacobian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Difference {
    /// One extra evaluation per parameter, error O(√ε) (MINPACK `fdjac2`).
    Forward,
    /// Two extra evaluations per parameter, error O(ε^⅔).
    Central,
}

/// Tolerances and limits, with MINPACK's meanings.
#[derive(Clone, Debug)]
pub struct LmOptions {
    /// Stop when both the actual and the predicted relative reduction of ‖r‖² are below this.
    pub ftol: f64,
    /// Stop when the trust-region radius is below `xtol · ‖D p‖`.
    pub xtol: f64,
    /// Stop when the cosine between r and every Jacobian column is below this.
    pub gtol: f64,
    /// Limit on residual evaluations (finite differences included); 0 picks 200·(p + 1),
    /// times p + 1 when the Jacobian is numerical.
    pub max_evaluations: usize,
    /// Initial trust-region radius as a multiple of ‖D p₀‖ (MINPACK `factor`, 100).
    pub factor: f64,
    /// Finite-difference scheme when there is no analytic Jacobian.
    pub difference: Difference,
}

impl Default for LmOptions {
    fn default() -> Self {
        // Tighter than SciPy's 1e-8 defaults because the NIST acceptance asks for 6
        // significant digits in the parameters of ill-conditioned problems; the tests stop
        // at machine precision (reasons 6–8) at worst, which count as converged.
        Self {
            ftol: 1e-15,
            xtol: 1e-15,
            gtol: 1e-14,
            max_evaluations: 0,
            factor: 100.0,
            difference: Difference::Forward,
        }
    }
}

/// Why the iteration stopped (MINPACK `info` 1–8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// info 1: relative reduction of the sum of squares below `ftol`.
    RelativeReduction,
    /// info 2: relative step size below `xtol`.
    StepSize,
    /// info 3: both 1 and 2.
    ReductionAndStep,
    /// info 4: gradient (cosine of r against the Jacobian columns) below `gtol`, including an
    /// exact fit (r = 0) and a fit whose every parameter is held at a bound.
    Gradient,
    /// info 5: the evaluation limit was reached; the result is not a minimum.
    MaxEvaluations,
    /// info 6: no further reduction of the sum of squares is possible in floating point.
    ReductionAtPrecision,
    /// info 7: no further change of the parameters is possible in floating point.
    StepAtPrecision,
    /// info 8: the gradient is zero to machine precision.
    GradientAtPrecision,
}

impl StopReason {
    /// True for every reason except the evaluation limit: 6–8 mean the tolerances were
    /// tighter than floating point allows, i.e. the minimum was reached to machine precision.
    pub fn converged(self) -> bool {
        !matches!(self, StopReason::MaxEvaluations)
    }

    /// A short stable identifier (for JSON output).
    pub fn code(self) -> &'static str {
        match self {
            StopReason::RelativeReduction => "relative-reduction",
            StopReason::StepSize => "step-size",
            StopReason::ReductionAndStep => "relative-reduction-and-step-size",
            StopReason::Gradient => "gradient",
            StopReason::MaxEvaluations => "max-evaluations",
            StopReason::ReductionAtPrecision => "reduction-at-machine-precision",
            StopReason::StepAtPrecision => "step-at-machine-precision",
            StopReason::GradientAtPrecision => "gradient-at-machine-precision",
        }
    }

    /// One sentence for people.
    pub fn describe(self) -> &'static str {
        match self {
            StopReason::RelativeReduction => "relative reduction of the sum of squares below ftol",
            StopReason::StepSize => "relative step size below xtol",
            StopReason::ReductionAndStep => "relative reduction below ftol and step below xtol",
            StopReason::Gradient => "gradient orthogonal to the residuals within gtol",
            StopReason::MaxEvaluations => "evaluation limit reached before convergence",
            StopReason::ReductionAtPrecision => {
                "no further reduction possible in floating point (ftol too small)"
            }
            StopReason::StepAtPrecision => {
                "no further improvement of the parameters possible in floating point (xtol too small)"
            }
            StopReason::GradientAtPrecision => {
                "gradient zero to machine precision (gtol too small)"
            }
        }
    }
}

/// The outcome of [`levenberg_marquardt`].
#[derive(Clone, Debug)]
pub struct LmSolution {
    pub params: Vec<f64>,
    pub residuals: Vec<f64>,
    /// ‖r‖² at `params`.
    pub rss: f64,
    /// Number of Jacobian evaluations (outer iterations).
    pub iterations: usize,
    /// Residual evaluations, finite differences included.
    pub evaluations: usize,
    pub reason: StopReason,
    /// Whether the problem supplied an analytic Jacobian.
    pub analytic_jacobian: bool,
    /// Per parameter: held on a bound at the end (the gradient pushes outwards).
    pub at_bound: Vec<bool>,
}

/// ‖v‖ without overflow or harmful underflow (the purpose of MINPACK's `enorm`).
pub(crate) fn enorm(v: &[f64]) -> f64 {
    let scale = v.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    let sum: f64 = v.iter().map(|&x| (x / scale) * (x / scale)).sum();
    scale * sum.sqrt()
}

/// The Jacobian of `problem` at `params`, analytic when available, otherwise by finite
/// differences that stay inside `[lower, upper]`. Returns the matrix, the number of
/// residual evaluations spent and whether it was analytic. `f0` is r(params).
pub fn jacobian(
    problem: &dyn Residuals,
    params: &[f64],
    f0: &[f64],
    lower: &[f64],
    upper: &[f64],
    difference: Difference,
) -> (Mat<f64>, usize, bool) {
    let n = problem.n_residuals();
    let p = params.len();
    let mut jac = Mat::<f64>::zeros(n, p);
    if problem.jacobian(params, jac.as_mut()) {
        return (jac, 0, true);
    }
    let eps = f64::EPSILON;
    let mut evaluations = 0;
    let mut x = params.to_vec();
    let mut fa = vec![0.0; n];
    let mut fb = vec![0.0; n];
    for j in 0..p {
        let xj = params[j];
        let scale = if xj == 0.0 { 1.0 } else { xj.abs() };
        let central = difference == Difference::Central;
        let mut h = if central { eps.cbrt() } else { eps.sqrt() } * scale;
        // step inwards near an upper bound (the model may be undefined outside the box)
        if xj + h > upper[j] {
            h = -h;
        }
        let can_central = central && xj + h.abs() <= upper[j] && xj - h.abs() >= lower[j];
        if can_central {
            let h = h.abs();
            x[j] = xj + h;
            problem.residuals(&x, &mut fa);
            x[j] = xj - h;
            problem.residuals(&x, &mut fb);
            // the actually representable step, for exactness of the quotient
            let step = (xj + h) - (xj - h);
            for i in 0..n {
                jac[(i, j)] = (fa[i] - fb[i]) / step;
            }
            evaluations += 2;
        } else {
            x[j] = xj + h;
            problem.residuals(&x, &mut fa);
            let step = x[j] - xj;
            for i in 0..n {
                jac[(i, j)] = (fa[i] - f0[i]) / step;
            }
            evaluations += 1;
        }
        x[j] = xj;
    }
    (jac, evaluations, false)
}

/// Minimises ‖r(p)‖² from `start` within `lower ≤ p ≤ upper` (use ±∞ for none).
///
/// The caller has checked lengths, the bounds and that `start` lies in them; this function
/// still refuses a non-finite r(start) with [`FitError::NonFiniteStart`] (index = residual).
pub fn levenberg_marquardt(
    problem: &dyn Residuals,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    options: &LmOptions,
) -> Result<LmSolution, FitError> {
    let n = problem.n_residuals();
    let p = start.len();
    let epsmch = f64::EPSILON;

    let mut x = start.to_vec();
    let mut fvec = vec![0.0; n];
    problem.residuals(&x, &mut fvec);
    let mut nfev = 1usize;
    if let Some(index) = fvec.iter().position(|v| !v.is_finite()) {
        return Err(FitError::NonFiniteStart {
            index,
            x: f64::NAN,
            detail: "non-finite residual",
        });
    }
    let mut fnorm = enorm(&fvec);

    let mut diag = vec![0.0; p];
    let mut par = 0.0;
    let mut delta = 0.0;
    let mut xnorm = 0.0;
    let mut iter = 1usize; // MINPACK's counter: 1 + successful steps
    let mut njev = 0usize;
    let mut analytic;
    let mut max_fev = options.max_evaluations;
    let mut at_bound = vec![false; p];

    let mut trial = vec![0.0; p];
    let mut ftrial = vec![0.0; n];
    let mut step = vec![0.0; p];

    let reason = 'outer: loop {
        let (jac, fd_evals, is_analytic) =
            jacobian(problem, &x, &fvec, lower, upper, options.difference);
        nfev += fd_evals;
        njev += 1;
        analytic = is_analytic;
        if max_fev == 0 {
            max_fev = 200 * (p + 1) * if analytic { 1 } else { p + 1 };
        }
        if jac.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
            return Err(FitError::NonFiniteJacobian { iteration: njev });
        }

        // Active set: hold a parameter on its bound when descent (−Jᵀr) points outwards.
        let mut free = Vec::with_capacity(p);
        for j in 0..p {
            let g: f64 = (0..n).map(|i| jac[(i, j)] * fvec[i]).sum();
            let held = (x[j] <= lower[j] && g > 0.0) || (x[j] >= upper[j] && g < 0.0);
            at_bound[j] = held;
            if !held {
                free.push(j);
            }
        }
        let pf = free.len();

        // Column norms of the full Jacobian: they seed and grow the scaling D for every
        // parameter, held or not, so D does not jump when the active set changes.
        let acnorm: Vec<f64> = (0..p)
            .map(|j| enorm(&(0..n).map(|i| jac[(i, j)]).collect::<Vec<_>>()))
            .collect();
        if iter == 1 && njev == 1 {
            for j in 0..p {
                diag[j] = if acnorm[j] == 0.0 { 1.0 } else { acnorm[j] };
            }
            xnorm = enorm(&x.iter().zip(&diag).map(|(a, d)| a * d).collect::<Vec<_>>());
            delta = options.factor * xnorm;
            if delta == 0.0 {
                delta = options.factor;
            }
        }
        if pf == 0 {
            // every parameter is pinned to a bound by the gradient: a constrained minimum
            break 'outer StopReason::Gradient;
        }

        // QR with column pivoting of the free columns: J_F P = Q R.
        let jf = Mat::<f64>::from_fn(n, pf, |i, k| jac[(i, free[k])]);
        let qr = jf.col_piv_qr();
        let ipvt: Vec<usize> = qr.P().arrays().0.to_vec();
        let q = qr.compute_thin_Q();
        let mut r = Mat::<f64>::from_fn(pf, pf, |i, j| if i <= j { qr.R()[(i, j)] } else { 0.0 });
        let qtf: Vec<f64> = (0..pf)
            .map(|k| (0..n).map(|i| q[(i, k)] * fvec[i]).sum())
            .collect();
        // Gradient test on the free (projected) gradient.
        let mut gnorm = 0.0f64;
        if fnorm != 0.0 {
            for j in 0..pf {
                let l = ipvt[j];
                let an = acnorm[free[l]];
                if an != 0.0 {
                    let sum: f64 = (0..=j).map(|i| r[(i, j)] * (qtf[i] / fnorm)).sum();
                    gnorm = gnorm.max((sum / an).abs());
                }
            }
        }
        if gnorm <= options.gtol {
            break 'outer StopReason::Gradient;
        }

        for j in 0..p {
            diag[j] = diag[j].max(acnorm[j]);
        }
        let diag_f: Vec<f64> = free.iter().map(|&j| diag[j]).collect();

        let mut sfree = vec![0.0; pf];
        let mut sdiag = vec![0.0; pf];
        loop {
            lmpar(
                &mut r, &ipvt, &diag_f, &qtf, delta, &mut par, &mut sfree, &mut sdiag,
            );

            // the step in full coordinates, clipped to the box
            step.iter_mut().for_each(|s| *s = 0.0);
            for (k, &j) in free.iter().enumerate() {
                step[j] = -sfree[k];
            }
            let mut clipped = false;
            for j in 0..p {
                let want = x[j] + step[j];
                let t = want.clamp(lower[j], upper[j]);
                if t != want {
                    clipped = true;
                }
                trial[j] = t;
                step[j] = t - x[j];
            }
            let pnorm = enorm(
                &step
                    .iter()
                    .zip(&diag)
                    .map(|(s, d)| s * d)
                    .collect::<Vec<_>>(),
            );
            if iter == 1 {
                delta = delta.min(pnorm);
            }

            problem.residuals(&trial, &mut ftrial);
            nfev += 1;
            let mut fnorm1 = enorm(&ftrial);
            if !fnorm1.is_finite() {
                // outside the model's domain: a failed step (shrinks the region below)
                fnorm1 = f64::INFINITY;
            }

            let actred = if 0.1 * fnorm1 < fnorm {
                1.0 - (fnorm1 / fnorm).powi(2)
            } else {
                -1.0
            };

            let (prered, dirder) = if !clipped {
                // MINPACK: ‖J s‖ from R and the permuted step, plus the λ‖D s‖² term
                let mut wa3 = vec![0.0; pf];
                for j in 0..pf {
                    let t = -sfree[ipvt[j]];
                    for i in 0..=j {
                        wa3[i] += r[(i, j)] * t;
                    }
                }
                let temp1 = enorm(&wa3) / fnorm;
                let temp2 = par.sqrt() * pnorm / fnorm;
                (
                    temp1 * temp1 + temp2 * temp2 / 0.5,
                    -(temp1 * temp1 + temp2 * temp2),
                )
            } else {
                // the clipped step is not the LM solution: use the linear model directly
                let mut fjs = 0.0;
                let mut js2 = 0.0;
                for i in 0..n {
                    let js: f64 = (0..p).map(|j| jac[(i, j)] * step[j]).sum();
                    fjs += fvec[i] * js;
                    js2 += js * js;
                }
                let f2 = fnorm * fnorm;
                (-(2.0 * fjs + js2) / f2, fjs / f2)
            };

            let ratio = if prered > 0.0 { actred / prered } else { 0.0 };

            if ratio <= 0.25 {
                let mut temp = if actred >= 0.0 {
                    0.5
                } else {
                    0.5 * dirder / (dirder + 0.5 * actred)
                };
                if 0.1 * fnorm1 >= fnorm || temp < 0.1 || !temp.is_finite() {
                    temp = 0.1;
                }
                delta = temp * delta.min(pnorm / 0.1);
                par /= temp;
            } else if par == 0.0 || ratio >= 0.75 {
                delta = pnorm / 0.5;
                par *= 0.5;
            }

            if ratio >= 1e-4 {
                x.copy_from_slice(&trial);
                fvec.copy_from_slice(&ftrial);
                xnorm = enorm(&x.iter().zip(&diag).map(|(a, d)| a * d).collect::<Vec<_>>());
                fnorm = fnorm1;
                iter += 1;
            }

            let f_ok = actred.abs() <= options.ftol && prered <= options.ftol && 0.5 * ratio <= 1.0;
            let x_ok = delta <= options.xtol * xnorm;
            if f_ok && x_ok {
                break 'outer StopReason::ReductionAndStep;
            }
            if f_ok {
                break 'outer StopReason::RelativeReduction;
            }
            if x_ok {
                break 'outer StopReason::StepSize;
            }
            if nfev >= max_fev {
                break 'outer StopReason::MaxEvaluations;
            }
            if actred.abs() <= epsmch && prered <= epsmch && 0.5 * ratio <= 1.0 {
                break 'outer StopReason::ReductionAtPrecision;
            }
            if delta <= epsmch * xnorm {
                break 'outer StopReason::StepAtPrecision;
            }
            if gnorm <= epsmch {
                break 'outer StopReason::GradientAtPrecision;
            }
            if ratio >= 1e-4 {
                break;
            }
        }
    };

    let rss = fvec.iter().map(|v| v * v).sum();
    Ok(LmSolution {
        params: x,
        residuals: fvec,
        rss,
        iterations: njev,
        evaluations: nfev,
        reason,
        analytic_jacobian: analytic,
        at_bound,
    })
}

/// MINPACK `lmpar`: find λ ≥ 0 such that the solution s of (JᵀJ + λDᵀD) s = Jᵀf (given as
/// R, its pivots and Qᵀf) has ‖D s‖ within 10% of Δ, or λ = 0 if the Gauss–Newton step is
/// already inside. On return `x` holds the step with the sign convention J x ≈ f (the caller
/// negates it) and the strict lower triangle of `r` holds the factor S of `qrsolv`.
fn lmpar(
    r: &mut Mat<f64>,
    ipvt: &[usize],
    diag: &[f64],
    qtb: &[f64],
    delta: f64,
    par: &mut f64,
    x: &mut [f64],
    sdiag: &mut [f64],
) {
    let n = ipvt.len();
    let dwarf = f64::MIN_POSITIVE;

    // Gauss–Newton direction; a singular R gives the least-squares solution on its
    // leading nonsingular block (MINPACK's treatment of rank deficiency).
    let mut nsing = n;
    let mut wa1 = qtb.to_vec();
    for j in 0..n {
        if r[(j, j)] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa1[j] = 0.0;
        }
    }
    for k in (0..nsing).rev() {
        wa1[k] /= r[(k, k)];
        let temp = wa1[k];
        for i in 0..k {
            wa1[i] -= r[(i, k)] * temp;
        }
    }
    for j in 0..n {
        x[ipvt[j]] = wa1[j];
    }

    let mut wa2: Vec<f64> = (0..n).map(|j| diag[j] * x[j]).collect();
    let mut dxnorm = enorm(&wa2);
    let mut fp = dxnorm - delta;
    if fp <= 0.1 * delta {
        *par = 0.0;
        return;
    }

    // lower bound parl of λ (zero when R is singular)
    let mut parl = 0.0;
    if nsing >= n {
        for j in 0..n {
            let l = ipvt[j];
            wa1[j] = diag[l] * (wa2[l] / dxnorm);
        }
        for j in 0..n {
            let sum: f64 = (0..j).map(|i| r[(i, j)] * wa1[i]).sum();
            wa1[j] = (wa1[j] - sum) / r[(j, j)];
        }
        let temp = enorm(&wa1);
        parl = ((fp / delta) / temp) / temp;
    }

    // upper bound paru
    for j in 0..n {
        let sum: f64 = (0..=j).map(|i| r[(i, j)] * qtb[i]).sum();
        let l = ipvt[j];
        wa1[j] = sum / diag[l];
    }
    let gnorm = enorm(&wa1);
    let mut paru = gnorm / delta;
    if paru == 0.0 {
        paru = dwarf / delta.min(0.1);
    }

    *par = par.max(parl).min(paru);
    if *par == 0.0 {
        *par = gnorm / dxnorm;
    }

    let mut iter = 0;
    loop {
        iter += 1;
        if *par == 0.0 {
            *par = dwarf.max(0.001 * paru);
        }
        let temp = par.sqrt();
        for j in 0..n {
            wa1[j] = temp * diag[j];
        }
        qrsolv(r, ipvt, &wa1, qtb, x, sdiag);
        for j in 0..n {
            wa2[j] = diag[j] * x[j];
        }
        dxnorm = enorm(&wa2);
        let temp = fp;
        fp = dxnorm - delta;

        if fp.abs() <= 0.1 * delta || (parl == 0.0 && fp <= temp && temp < 0.0) || iter == 10 {
            break;
        }

        // Newton correction of λ
        for j in 0..n {
            let l = ipvt[j];
            wa1[j] = diag[l] * (wa2[l] / dxnorm);
        }
        for j in 0..n {
            wa1[j] /= sdiag[j];
            let temp = wa1[j];
            for i in j + 1..n {
                wa1[i] -= r[(i, j)] * temp;
            }
        }
        let temp = enorm(&wa1);
        let parc = ((fp / delta) / temp) / temp;
        if fp > 0.0 {
            parl = parl.max(*par);
        }
        if fp < 0.0 {
            paru = paru.min(*par);
        }
        *par = parl.max(*par + parc);
    }
}

/// MINPACK `qrsolv`: given R (upper triangle of `r`, pivots `ipvt`) and a diagonal D, solve
/// the least-squares problem [J; D] x ≈ [f; 0] by Givens rotations that eliminate D from
/// the stacked matrix. The upper triangle of `r` is kept; its strict lower triangle receives
/// Sᵀ and `sdiag` the diagonal of S, where SᵀS = Pᵀ(JᵀJ + DD)P.
fn qrsolv(
    r: &mut Mat<f64>,
    ipvt: &[usize],
    diag: &[f64],
    qtb: &[f64],
    x: &mut [f64],
    sdiag: &mut [f64],
) {
    let n = ipvt.len();
    let mut wa = qtb.to_vec();
    for j in 0..n {
        for i in j..n {
            r[(i, j)] = r[(j, i)];
        }
        x[j] = r[(j, j)];
    }

    for j in 0..n {
        let l = ipvt[j];
        if diag[l] != 0.0 {
            for s in sdiag[j..].iter_mut() {
                *s = 0.0;
            }
            sdiag[j] = diag[l];
            let mut qtbpj = 0.0;
            for k in j..n {
                if sdiag[k] == 0.0 {
                    continue;
                }
                let (sin, cos);
                if r[(k, k)].abs() < sdiag[k].abs() {
                    let cotan = r[(k, k)] / sdiag[k];
                    sin = 0.5 / (0.25 + 0.25 * cotan * cotan).sqrt();
                    cos = sin * cotan;
                } else {
                    let tan = sdiag[k] / r[(k, k)];
                    cos = 0.5 / (0.25 + 0.25 * tan * tan).sqrt();
                    sin = cos * tan;
                }
                r[(k, k)] = cos * r[(k, k)] + sin * sdiag[k];
                let temp = cos * wa[k] + sin * qtbpj;
                qtbpj = -sin * wa[k] + cos * qtbpj;
                wa[k] = temp;
                for i in k + 1..n {
                    let temp = cos * r[(i, k)] + sin * sdiag[i];
                    sdiag[i] = -sin * r[(i, k)] + cos * sdiag[i];
                    r[(i, k)] = temp;
                }
            }
        }
        sdiag[j] = r[(j, j)];
        r[(j, j)] = x[j];
    }

    let mut nsing = n;
    for j in 0..n {
        if sdiag[j] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa[j] = 0.0;
        }
    }
    for k in (0..nsing).rev() {
        let sum: f64 = (k + 1..nsing).map(|i| r[(i, k)] * wa[i]).sum();
        wa[k] = (wa[k] - sum) / sdiag[k];
    }
    for j in 0..n {
        x[ipvt[j]] = wa[j];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as residuals: r = (10(p₁ − p₀²), 1 − p₀); minimum 0 at (1, 1).
    struct Rosenbrock;
    impl Residuals for Rosenbrock {
        fn n_residuals(&self) -> usize {
            2
        }
        fn n_params(&self) -> usize {
            2
        }
        fn residuals(&self, p: &[f64], out: &mut [f64]) {
            out[0] = 10.0 * (p[1] - p[0] * p[0]);
            out[1] = 1.0 - p[0];
        }
    }

    #[test]
    fn rosenbrock_from_the_classic_start_with_finite_differences() {
        let inf = f64::INFINITY;
        let sol = levenberg_marquardt(
            &Rosenbrock,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[inf, inf],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(sol.reason.converged(), "{:?}", sol.reason);
        // exact minimum; forward differences limit agreement to ~√ε in the Jacobian, but
        // a zero-residual problem converges to the root regardless
        assert!((sol.params[0] - 1.0).abs() < 1e-10, "{:?}", sol.params);
        assert!((sol.params[1] - 1.0).abs() < 1e-10, "{:?}", sol.params);
        assert!(sol.rss < 1e-20);
    }

    #[test]
    fn a_bound_that_excludes_the_minimum_holds_the_parameter_on_it() {
        let inf = f64::INFINITY;
        // minimum at p0 = 1 excluded by p0 ≤ 0.5: constrained minimum at p0 = 0.5,
        // p1 = 0.25 (r₀ = 0 there, r₁ = 0.5)
        let sol = levenberg_marquardt(
            &Rosenbrock,
            &[-1.2, 1.0],
            &[-inf, -inf],
            &[0.5, inf],
            &LmOptions::default(),
        )
        .unwrap();
        assert!(sol.reason.converged(), "{:?}", sol.reason);
        assert_eq!(sol.params[0], 0.5);
        assert!((sol.params[1] - 0.25).abs() < 1e-10, "{:?}", sol.params);
        assert!(sol.at_bound[0] && !sol.at_bound[1]);
        assert!((sol.rss - 0.25).abs() < 1e-12);
    }

    #[test]
    fn enorm_survives_huge_and_tiny_components() {
        assert!((enorm(&[3e200, 4e200]) / 5e200 - 1.0).abs() < 1e-15);
        assert!((enorm(&[3e-200, 4e-200]) - 5e-200).abs() < 1e-214);
        assert_eq!(enorm(&[]), 0.0);
    }
}
