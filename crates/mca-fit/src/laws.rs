//! The paper's porosity laws: Eq. 15 (`power`), Eq. 16 (`shifted-power`), the exponential
//! law (`exp`) and Eq. 17 (`eq17`), with analytic gradients, bounds and automatic starts.
//!
//! Owns: [`Law`] (which law, whether y0 is fitted), its parameter layout, its box (Cmax
//! above the largest porosity, exponents ≥ 0, C1 > 0) and its starting values from
//! linearised fits of ln y. Must not know: the solver's internals or how data are read.
//!
//! Parameter order (y0 first only when fitted): power [y0] Cmax m; shifted-power EP Cmax m;
//! exp [y0] m; eq17 [y0] Cmax m C1 n.

use crate::curve::{FitOptions, FitReport, Model, fit_curve};
use crate::error::FitError;

/// Which law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LawKind {
    /// Eq. 15: y = y0 (1 − C/Cmax)^m.
    Power,
    /// Eq. 16: y = y0·EP (1 − C/Cmax)^m.
    ShiftedPower,
    /// y = y0 exp(−m C).
    Exp,
    /// Eq. 17: y = y0 (1 − C/Cmax)^m / (1 + C/C1)^n.
    Eq17,
}

impl LawKind {
    /// Every built-in law, in the order the CLI lists them.
    pub const ALL: [LawKind; 4] = [
        LawKind::Power,
        LawKind::ShiftedPower,
        LawKind::Exp,
        LawKind::Eq17,
    ];

    /// The CLI/JSON name.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Power => "power",
            LawKind::ShiftedPower => "shifted-power",
            LawKind::Exp => "exp",
            LawKind::Eq17 => "eq17",
        }
    }

    /// Inverse of [`LawKind::name`].
    pub fn from_name(name: &str) -> Option<LawKind> {
        LawKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A built-in law with y0 either fixed (normalised data, y0 = 1 by default) or fitted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Law {
    pub kind: LawKind,
    /// Whether y0 is a fitted parameter. Never for `shifted-power`, where only the product
    /// y0·EP is identifiable.
    pub fit_y0: bool,
    /// The fixed value of y0 when it is not fitted.
    pub y0: f64,
}

impl Law {
    /// A law for normalised data: y0 fixed to 1.
    pub fn normalised(kind: LawKind) -> Law {
        Law {
            kind,
            fit_y0: false,
            y0: 1.0,
        }
    }

    /// A law with y0 fitted (refused for `shifted-power`, see [`Law::fit_y0`]).
    pub fn with_fitted_y0(kind: LawKind) -> Result<Law, FitError> {
        if kind == LawKind::ShiftedPower {
            return Err(FitError::Invalid(
                "shifted-power cannot fit y0: only the product y0·EP is determined by the data"
                    .into(),
            ));
        }
        Ok(Law {
            kind,
            fit_y0: true,
            y0: 1.0,
        })
    }

    fn has_y0(&self) -> bool {
        self.fit_y0 && self.kind != LawKind::ShiftedPower
    }

    /// Number of fitted parameters.
    pub fn n_params(&self) -> usize {
        let core = match self.kind {
            LawKind::Power => 2,
            LawKind::ShiftedPower => 3,
            LawKind::Exp => 1,
            LawKind::Eq17 => 4,
        };
        core + usize::from(self.has_y0())
    }

    /// (y0, the law's own parameters) from a parameter vector.
    fn split<'a>(&self, p: &'a [f64]) -> (f64, &'a [f64]) {
        if self.has_y0() {
            (p[0], &p[1..])
        } else {
            (self.y0, p)
        }
    }

    /// The box: Cmax strictly above the largest porosity (so 1 − C/Cmax > 0 at every
    /// point and ln of it exists), m and n ≥ 0 for the power laws, C1 > 0, EP ≥ 0.
    pub fn bounds(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let inf = f64::INFINITY;
        let max_x = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let cmax_low = cmax_floor(max_x);
        let core: Vec<(f64, f64)> = match self.kind {
            LawKind::Power => vec![(cmax_low, inf), (0.0, inf)],
            LawKind::ShiftedPower => vec![(0.0, inf), (cmax_low, inf), (0.0, inf)],
            // the exponential law is defined for any rate; growth is not excluded
            LawKind::Exp => vec![(-inf, inf)],
            LawKind::Eq17 => vec![(cmax_low, inf), (0.0, inf), (1e-12, inf), (-inf, inf)],
        };
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        if self.has_y0() {
            lower.push(-inf);
            upper.push(inf);
        }
        for (l, u) in core {
            lower.push(l);
            upper.push(u);
        }
        (lower, upper)
    }

    /// Starting values from linearised least squares of ln y (positive y only):
    /// ln y = ln y0 + m ln(1 − C/Cmax) is linear in (ln y0, m) for fixed Cmax, so Cmax is
    /// searched on a grid and refined by golden section; ln y = ln y0 − m C is linear.
    pub fn start(&self, x: &[f64], y: &[f64]) -> Vec<f64> {
        let pts: Vec<(f64, f64)> = x
            .iter()
            .zip(y)
            .filter(|(a, b)| a.is_finite() && b.is_finite() && **b > 0.0)
            .map(|(&a, &b)| (a, b.ln()))
            .collect();
        let max_x = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let fixed_ln_y0 = if self.has_y0() || self.kind == LawKind::ShiftedPower {
            None
        } else if self.y0 > 0.0 {
            Some(self.y0.ln())
        } else {
            None
        };
        let mut out = Vec::new();
        match self.kind {
            LawKind::Exp => {
                let (ln_y0, slope) = linear_fit(&pts, |c| c, fixed_ln_y0);
                if self.has_y0() {
                    out.push(ln_y0.exp());
                }
                out.push(-slope);
            }
            LawKind::Power | LawKind::ShiftedPower | LawKind::Eq17 => {
                let (cmax, ln_a, m) = power_start(&pts, max_x, fixed_ln_y0);
                match self.kind {
                    LawKind::ShiftedPower => {
                        out.push(ln_a.exp() / self.y0);
                    }
                    _ if self.has_y0() => out.push(ln_a.exp()),
                    _ => {}
                }
                if self.kind == LawKind::Eq17 {
                    let (ln_a, cmax, m, c1, n) = eq17_start(&pts, max_x, fixed_ln_y0);
                    if self.has_y0() {
                        out[0] = ln_a.exp();
                    }
                    out.extend_from_slice(&[cmax, m.max(0.0), c1, n]);
                } else {
                    out.push(cmax);
                    out.push(m.max(0.0));
                }
            }
        }
        // keep the start strictly inside the box
        let (lower, upper) = self.bounds(x);
        for j in 0..out.len() {
            if !out[j].is_finite() {
                out[j] = if lower[j].is_finite() {
                    lower[j] * 1.5 + 0.1
                } else {
                    1.0
                };
            }
            out[j] = out[j].clamp(lower[j], upper[j]);
        }
        out
    }

    /// Fits this law with its own bounds and automatic start.
    pub fn fit(
        &self,
        x: &[f64],
        y: &[f64],
        sigma: Option<&[f64]>,
        options: &FitOptions,
    ) -> Result<FitReport, FitError> {
        let start = self.start(x, y);
        self.fit_from(x, y, sigma, &start, options)
    }

    /// Fits this law from a given start; bounds in `options` override the law's own when
    /// non-empty.
    pub fn fit_from(
        &self,
        x: &[f64],
        y: &[f64],
        sigma: Option<&[f64]>,
        start: &[f64],
        options: &FitOptions,
    ) -> Result<FitReport, FitError> {
        let mut opts = options.clone();
        let (lower, upper) = self.bounds(x);
        if opts.lower.is_empty() {
            opts.lower = lower;
        }
        if opts.upper.is_empty() {
            opts.upper = upper;
        }
        fit_curve(self, x, y, sigma, start, &opts)
    }
}

/// The smallest admissible Cmax for data up to porosity `max_x`: a relative margin of 10⁻⁹
/// keeps 1 − C/Cmax ≥ 10⁻⁹ at the largest porosity.
fn cmax_floor(max_x: f64) -> f64 {
    if max_x > 0.0 {
        max_x * (1.0 + 1e-9)
    } else {
        1e-12
    }
}

/// Least squares of v on g(u): returns (intercept, slope); with `fixed_intercept` only the
/// slope is fitted.
fn linear_fit(
    pts: &[(f64, f64)],
    g: impl Fn(f64) -> f64,
    fixed_intercept: Option<f64>,
) -> (f64, f64) {
    let n = pts.len() as f64;
    if pts.is_empty() {
        return (fixed_intercept.unwrap_or(0.0), 0.0);
    }
    match fixed_intercept {
        Some(a) => {
            let (mut sgg, mut sgv) = (0.0, 0.0);
            for &(u, v) in pts {
                let gu = g(u);
                sgg += gu * gu;
                sgv += gu * (v - a);
            }
            (a, if sgg > 0.0 { sgv / sgg } else { 0.0 })
        }
        None => {
            let mg = pts.iter().map(|&(u, _)| g(u)).sum::<f64>() / n;
            let mv = pts.iter().map(|&(_, v)| v).sum::<f64>() / n;
            let (mut sgg, mut sgv) = (0.0, 0.0);
            for &(u, v) in pts {
                let d = g(u) - mg;
                sgg += d * d;
                sgv += d * (v - mv);
            }
            let slope = if sgg > 0.0 { sgv / sgg } else { 0.0 };
            (mv - slope * mg, slope)
        }
    }
}

/// (ln y0, Cmax, m, C1, n) for Eq. 17: for each (C1, n) on a grid, ln y + n ln(1 + C/C1)
/// is the linearised power law, so the power start applies; the grid point with the least
/// log-space residual wins. Why a grid: (Cmax, m) and (C1, n) bend the curve alike over
/// the usual porosity range, and a single guess for the denominator often starts the
/// iteration in the wrong valley.
fn eq17_start(
    pts: &[(f64, f64)],
    max_x: f64,
    fixed_ln_y0: Option<f64>,
) -> (f64, f64, f64, f64, f64) {
    let base = if max_x > 0.0 { max_x } else { 1.0 };
    let mut best = (f64::INFINITY, 0.0, 2.0 * base, 1.0, base, 0.5);
    for i in 0..13 {
        // C1 from base/20 to 20·base, geometric
        let c1 = base * 10f64.powf(-1.3 + 0.2167 * i as f64);
        for &n in &[0.25, 0.5, 1.0, 1.5, 2.0, 3.0] {
            let shifted: Vec<(f64, f64)> = pts
                .iter()
                .map(|&(c, v)| (c, v + n * (1.0 + c / c1).ln()))
                .collect();
            let (cmax, a, m) = power_start(&shifted, max_x, fixed_ln_y0);
            if m < 0.0 {
                continue;
            }
            let g = |c: f64| (1.0 - c / cmax).ln();
            let rss: f64 = shifted
                .iter()
                .map(|&(c, v)| (v - a - m * g(c)).powi(2))
                .sum();
            if rss < best.0 {
                best = (rss, a, cmax, m, c1, n);
            }
        }
    }
    (best.1, best.2, best.3, best.4, best.5)
}

/// (Cmax, ln prefactor, m) minimising the log-space residual of the linearised power law.
fn power_start(pts: &[(f64, f64)], max_x: f64, fixed_ln_y0: Option<f64>) -> (f64, f64, f64) {
    let base = if max_x > 0.0 { max_x } else { 1.0 };
    let rss_at = |u: f64| -> (f64, f64, f64) {
        // Cmax = base (1 + 10^u): u from −4 (Cmax just above the data) to 1.5 (≈ 30×)
        let cmax = base * (1.0 + 10f64.powf(u));
        let g = |c: f64| (1.0 - c / cmax).ln();
        let (a, m) = linear_fit(pts, g, fixed_ln_y0);
        let rss: f64 = pts.iter().map(|&(c, v)| (v - a - m * g(c)).powi(2)).sum();
        (if rss.is_finite() { rss } else { f64::INFINITY }, a, m)
    };
    let grid: Vec<f64> = (0..=110).map(|k| -4.0 + 0.05 * k as f64).collect();
    let mut best = 0;
    let mut best_rss = f64::INFINITY;
    for (k, &u) in grid.iter().enumerate() {
        let (r, _, _) = rss_at(u);
        if r < best_rss {
            best_rss = r;
            best = k;
        }
    }
    // golden section on the bracketing grid cells
    let (mut lo, mut hi) = (
        grid[best.saturating_sub(1)],
        grid[(best + 1).min(grid.len() - 1)],
    );
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let a = hi - phi * (hi - lo);
        let b = lo + phi * (hi - lo);
        if rss_at(a).0 < rss_at(b).0 {
            hi = b;
        } else {
            lo = a;
        }
    }
    let u = 0.5 * (lo + hi);
    let (_, a, m) = rss_at(u);
    (base * (1.0 + 10f64.powf(u)), a, m)
}

impl Model for Law {
    fn param_names(&self) -> Vec<String> {
        let mut names: Vec<&str> = Vec::new();
        if self.has_y0() {
            names.push("y0");
        }
        names.extend_from_slice(match self.kind {
            LawKind::Power => &["Cmax", "m"],
            LawKind::ShiftedPower => &["EP", "Cmax", "m"],
            LawKind::Exp => &["m"],
            LawKind::Eq17 => &["Cmax", "m", "C1", "n"],
        });
        names.into_iter().map(String::from).collect()
    }

    fn value(&self, c: f64, p: &[f64]) -> f64 {
        let (y0, q) = self.split(p);
        match self.kind {
            LawKind::Power => y0 * (1.0 - c / q[0]).powf(q[1]),
            LawKind::ShiftedPower => y0 * q[0] * (1.0 - c / q[1]).powf(q[2]),
            LawKind::Exp => y0 * (-q[0] * c).exp(),
            LawKind::Eq17 => y0 * (1.0 - c / q[0]).powf(q[1]) / (1.0 + c / q[2]).powf(q[3]),
        }
    }

    fn gradient(&self, c: f64, p: &[f64], g: &mut [f64]) -> bool {
        let (y0, q) = self.split(p);
        let off = usize::from(self.has_y0());
        // ∂/∂Cmax of b^m with b = 1 − C/Cmax is m b^(m−1) C/Cmax²; written as m b^m (C/Cmax²)/b
        // it avoids b^(m−1) overflowing for m < 1 and b → 0
        match self.kind {
            LawKind::Power => {
                let (cmax, m) = (q[0], q[1]);
                let b = 1.0 - c / cmax;
                let bm = b.powf(m);
                if off == 1 {
                    g[0] = bm;
                }
                g[off] = y0 * m * bm * (c / (cmax * cmax)) / b;
                g[off + 1] = y0 * bm * b.ln();
            }
            LawKind::ShiftedPower => {
                let (ep, cmax, m) = (q[0], q[1], q[2]);
                let b = 1.0 - c / cmax;
                let bm = b.powf(m);
                g[0] = y0 * bm;
                g[1] = y0 * ep * m * bm * (c / (cmax * cmax)) / b;
                g[2] = y0 * ep * bm * b.ln();
            }
            LawKind::Exp => {
                let e = (-q[0] * c).exp();
                if off == 1 {
                    g[0] = e;
                }
                g[off] = -c * y0 * e;
            }
            LawKind::Eq17 => {
                let (cmax, m, c1, n) = (q[0], q[1], q[2], q[3]);
                let b = 1.0 - c / cmax;
                let d = 1.0 + c / c1;
                let shape = b.powf(m) / d.powf(n);
                let y = y0 * shape;
                if off == 1 {
                    g[0] = shape;
                }
                g[off] = y * m * (c / (cmax * cmax)) / b;
                g[off + 1] = y * b.ln();
                g[off + 2] = y * n * (c / (c1 * c1)) / d;
                g[off + 3] = -y * d.ln();
            }
        }
        // at C = 0 with b = 1 the quotients above are 0/1, never 0/0; any NaN is real
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic gradients agree with central differences (relative 1e-7: the
    /// difference quotient's own error at h = 1e-6·|p| is O(h²) ≈ 1e-12 plus rounding
    /// ε/h ≈ 1e-10, so 1e-7 only fails on a wrong formula).
    #[test]
    fn gradients_match_central_differences() {
        let cases: Vec<(Law, Vec<f64>)> = vec![
            (Law::normalised(LawKind::Power), vec![0.7213, 1.9026]),
            (
                Law::with_fitted_y0(LawKind::Power).unwrap(),
                vec![1.3, 0.7213, 1.9026],
            ),
            (Law::normalised(LawKind::ShiftedPower), vec![0.8, 0.75, 1.5]),
            (Law::normalised(LawKind::Exp), vec![4.2]),
            (Law::with_fitted_y0(LawKind::Exp).unwrap(), vec![2.0, 4.2]),
            (Law::normalised(LawKind::Eq17), vec![0.72, 1.9, 0.3, 1.1]),
            (
                Law::with_fitted_y0(LawKind::Eq17).unwrap(),
                vec![0.9, 0.72, 1.9, 0.3, 1.1],
            ),
        ];
        for (law, p) in cases {
            for &c in &[0.0, 0.05, 0.2, 0.45] {
                let mut g = vec![0.0; p.len()];
                assert!(law.gradient(c, &p, &mut g));
                for j in 0..p.len() {
                    let h = 1e-6 * p[j].abs();
                    let mut a = p.clone();
                    let mut b = p.clone();
                    a[j] += h;
                    b[j] -= h;
                    let fd = (law.value(c, &a) - law.value(c, &b)) / (2.0 * h);
                    let tol = 1e-7 * fd.abs().max(1e-8);
                    assert!(
                        (g[j] - fd).abs() <= tol,
                        "{:?} c={c} j={j}: {} vs {fd}",
                        law.kind,
                        g[j]
                    );
                }
            }
        }
    }

    #[test]
    fn names_round_trip() {
        for k in LawKind::ALL {
            assert_eq!(LawKind::from_name(k.name()), Some(k));
        }
        assert_eq!(LawKind::from_name("linear"), None);
    }

    #[test]
    fn shifted_power_refuses_a_fitted_y0() {
        assert!(matches!(
            Law::with_fitted_y0(LawKind::ShiftedPower),
            Err(FitError::Invalid(_))
        ));
    }

    #[test]
    fn power_start_is_exact_on_noise_free_data() {
        let law = Law::normalised(LawKind::Power);
        let x: Vec<f64> = (0..30).map(|i| 0.015 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|&c| law.value(c, &[0.7213, 1.9026])).collect();
        let s = law.start(&x, &y);
        // the linearisation is exact at the true Cmax, so only the golden-section
        // resolution (~1e-10 in log10 of the offset) limits the start
        assert!((s[0] - 0.7213).abs() < 1e-6, "{s:?}");
        assert!((s[1] - 1.9026).abs() < 1e-5, "{s:?}");
    }
}
