//! The paper's porosity laws: Eq. 15 (`power`), Eq. 16 (`shifted-power`), the exponential
//! law (`exp`) and Eq. 17 (`eq17`), with analytic gradients, bounds and automatic starts.
//!
//! Owns: [`Law`] (which law, whether y0 is fitted), its parameter layout, its box (Cmax
//! above the largest porosity, exponents ≥ 0, C1 > 0) and its starting values from
//! linearised fits (of ln y for the power and exponential laws; of y itself, linear in two
//! coefficients at fixed exponents, for Eq. 17). Must not know: the solver's internals or how
//! data are read.
//!
//! Parameter order (y0 first only when fitted): power \[y0\] Cmax m; shifted-power EP Cmax m;
//! exp \[y0\] m; eq17 \[y0\] Cmax m C1 n.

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
    /// Eq. 17: y = y0 (1 − (C/Cmax)^m) / (1 + (C/C1)^n). (Not (1 − C/Cmax)^m / (1 + C/C1)^n:
    /// with the paper's parameters that form gives y/y0 = 0.16 at C = 0.1, far below the
    /// paper's own Fig. 10b; see docs/model.md.)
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
    /// point and ln of it exists), m ≥ 0 for the power laws, EP ≥ 0; for Eq. 17 Cmax above
    /// the largest porosity (the numerator stays positive), m, n > 0 (at 0 the term would be
    /// a constant 1, undefined at C = 0) and C1 > 0.
    pub fn bounds(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let inf = f64::INFINITY;
        let max_x = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let cmax_low = cmax_floor(max_x);
        let core: Vec<(f64, f64)> = match self.kind {
            LawKind::Power => vec![(cmax_low, inf), (0.0, inf)],
            LawKind::ShiftedPower => vec![(0.0, inf), (cmax_low, inf), (0.0, inf)],
            // the exponential law is defined for any rate; growth is not excluded
            LawKind::Exp => vec![(-inf, inf)],
            LawKind::Eq17 => vec![
                (cmax_low, inf),
                (EQ17_MIN_EXPONENT, inf),
                (1e-12, inf),
                (EQ17_MIN_EXPONENT, inf),
            ],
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
        let pts = thin_for_start(pts);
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
            LawKind::Power | LawKind::ShiftedPower => {
                let (cmax, ln_a, m) = power_start(&pts, max_x, fixed_ln_y0);
                match self.kind {
                    LawKind::ShiftedPower => {
                        out.push(ln_a.exp() / self.y0);
                    }
                    _ if self.has_y0() => out.push(ln_a.exp()),
                    _ => {}
                }
                out.push(cmax);
                out.push(m.max(0.0));
            }
            // the best of the candidate starts, already inside the box
            LawKind::Eq17 => return self.starts(x, y).swap_remove(0),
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

    /// Fits this law with its own bounds and automatic start. Eq. 17 has separate local
    /// minima, so it is fitted from each of its candidate starts and the least residual
    /// wins (the first on a tie).
    pub fn fit(
        &self,
        x: &[f64],
        y: &[f64],
        sigma: Option<&[f64]>,
        options: &FitOptions,
    ) -> Result<FitReport, FitError> {
        let mut best: Option<FitReport> = None;
        let mut first_error = None;
        for start in self.starts(x, y) {
            match self.fit_from(x, y, sigma, &start, options) {
                Ok(r) => {
                    if best.as_ref().is_none_or(|b| r.rss < b.rss) {
                        best = Some(r);
                    }
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        match (best, first_error) {
            (Some(r), _) => Ok(r),
            (None, Some(e)) => Err(e),
            (None, None) => Err(FitError::Invalid("no starting point for the fit".into())),
        }
    }

    /// The candidate starts of [`Law::fit`]: [`Law::start`] alone, or for Eq. 17 the refined
    /// minima of its linearised search (see `eq17_starts`), each inside the box.
    pub fn starts(&self, x: &[f64], y: &[f64]) -> Vec<Vec<f64>> {
        if self.kind != LawKind::Eq17 {
            return vec![self.start(x, y)];
        }
        let raw: Vec<(f64, f64)> = x
            .iter()
            .zip(y)
            .filter(|(a, b)| a.is_finite() && b.is_finite() && **a >= 0.0)
            .map(|(&a, &b)| (a, b))
            .collect();
        let raw = thin_for_start(raw);
        let max_x = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let fixed_y0 = (!self.has_y0()).then_some(self.y0);
        let (lower, upper) = self.bounds(x);
        eq17_starts(&raw, max_x, fixed_y0)
            .into_iter()
            .map(|[y0, cmax, m, c1, n]| {
                let mut p = Vec::with_capacity(5);
                if self.has_y0() {
                    p.push(y0);
                }
                p.extend_from_slice(&[cmax, m, c1, n]);
                for j in 0..p.len() {
                    if !p[j].is_finite() {
                        p[j] = 1.0;
                    }
                    p[j] = p[j].clamp(lower[j], upper[j]);
                }
                p
            })
            .collect()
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

/// The smallest exponent m or n of Eq. 17 (a positive floor: at 0 the term (C/c)^0 would be
/// 1 at every C but undefined at C = 0).
const EQ17_MIN_EXPONENT: f64 = 1e-6;

/// Candidate starts (y0, Cmax, m, C1, n) for Eq. 17, best first.
///
/// At fixed exponents (m, n) the law is linear in two coefficients: y (1 + β C^n) =
/// y0 (1 − α C^m) with α = Cmax^−m, β = C1^−n gives y = y0 − (y0 α) C^m − β (y C^n), a linear
/// least-squares problem in (y0, y0 α, β) (in (y0 α, β) when y0 is fixed). Its residual is
/// the fit's residual times (1 + β C^n), so it is reweighted by 1/(1 + β C^n)² from the
/// previous solve (three passes), which makes it the fit's own least squares at the fixed
/// point. Only α, β > 0 (a real Cmax and C1) are admissible. The exponents are searched on a
/// geometric grid (61 × 61 over 0.2–12); the residual's valley is narrow and curved and the
/// problem has separate local minima (two grid points of different valleys can be within 10 %
/// of each other; a 25 × 25 grid missed the true basin in 1 of about 50 noise-free draws), so
/// the eight best local minima of the grid are each refined by a pattern search (moves on a
/// 3 × 3 stencil until none improves, then half the spacing, down to 2^−12 of the grid) and all
/// eight are returned: [`Law::fit`] runs Levenberg–Marquardt from each and keeps the best. Why
/// not ln y as for the power laws: 1 − (C/Cmax)^m has no logarithmic linearisation.
fn eq17_starts(pts: &[(f64, f64)], max_x: f64, fixed_y0: Option<f64>) -> Vec<[f64; 5]> {
    let base = if max_x > 0.0 { max_x } else { 1.0 };
    let rows: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|&(c, _)| c > 0.0 || fixed_y0.is_none())
        .collect();
    // (rss, y0, α, β) at exponents (m, n) in the scaled porosity C/base; None when inadmissible
    let solve = |m: f64, n: f64| -> Option<(f64, f64, f64, f64)> {
        let mut beta_prev = 0.0;
        let mut out = None;
        for _ in 0..REWEIGHT_PASSES {
            let mut a = [[0.0; 3]; 3];
            let mut r = [0.0; 3];
            for &(c, y) in &rows {
                let (cm, cn) = scaled_powers(c / base, m, n);
                let w = 1.0 / (1.0 + beta_prev * cn).powi(2);
                // columns: 1 → y0, −C^m → y0 α, −y C^n → β; y0 known: move it to the left
                let (col, v) = match fixed_y0 {
                    Some(y0) => ([0.0, -cm, -y * cn], y - y0),
                    None => ([1.0, -cm, -y * cn], y),
                };
                for i in 0..3 {
                    r[i] += w * col[i] * v;
                    for j in 0..3 {
                        a[i][j] += w * col[i] * col[j];
                    }
                }
            }
            let (y0, ya, beta) = match fixed_y0 {
                Some(y0) => {
                    a[0][0] = 1.0; // the y0 row is empty: pin its unknown to 0
                    let sol = solve3(a, r)?;
                    (y0, sol[1], sol[2])
                }
                None => {
                    let sol = solve3(a, r)?;
                    (sol[0], sol[1], sol[2])
                }
            };
            // only the last pass must be admissible: an early unweighted pass may leave the
            // admissible region on the way to the weighted solution
            out = (y0 > 0.0 && ya > 0.0 && beta > 0.0).then_some((y0, ya / y0, beta));
            beta_prev = beta.max(0.0);
        }
        let (y0, alpha, beta) = out?;
        let rss: f64 = rows
            .iter()
            .map(|&(c, y)| {
                let (cm, cn) = scaled_powers(c / base, m, n);
                (y - y0 * (1.0 - alpha * cm) / (1.0 + beta * cn)).powi(2)
            })
            .sum();
        rss.is_finite().then_some((rss, y0, alpha, beta))
    };
    let (lo, hi) = (0.2f64.ln(), 12f64.ln());
    let steps = 60;
    let grid_spacing = (hi - lo) / steps as f64;
    // (ln m, ln n, rss, (rss, y0, α, β))
    type Point = (f64, f64, f64, (f64, f64, f64, f64));
    let side = steps + 1;
    let cells: Vec<Option<Point>> = (0..side * side)
        .map(|k| {
            let (i, j) = (k / side, k % side);
            let (lm, ln_) = (lo + grid_spacing * i as f64, lo + grid_spacing * j as f64);
            solve(lm.exp(), ln_.exp()).map(|sol| (lm, ln_, sol.0, sol))
        })
        .collect();
    // the grid's local minima (no admissible neighbour lower), one per basin
    let mut grid: Vec<Point> = Vec::new();
    for i in 0..side {
        for j in 0..side {
            let Some(p) = cells[i * side + j] else {
                continue;
            };
            let lowest = (-1i64..=1).all(|di| {
                (-1i64..=1).all(|dj| {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if a < 0 || b < 0 || a >= side as i64 || b >= side as i64 {
                        return true;
                    }
                    cells[a as usize * side + b as usize].is_none_or(|q| q.2 >= p.2)
                })
            });
            if lowest {
                grid.push(p);
            }
        }
    }
    grid.sort_by(|a, b| a.2.total_cmp(&b.2));
    let mut refined: Vec<Point> = Vec::new();
    for &start in grid.iter().take(8) {
        let mut here = start;
        let mut spacing = grid_spacing;
        for _ in 0..12 {
            for _ in 0..16 {
                let (cm, cn) = (here.0, here.1);
                let mut moved = false;
                for di in -1..=1 {
                    for dj in -1..=1 {
                        let (lm, ln_) = (cm + spacing * di as f64, cn + spacing * dj as f64);
                        if let Some(sol) = solve(lm.exp(), ln_.exp())
                            && sol.0 < here.2
                        {
                            here = (lm, ln_, sol.0, sol);
                            moved = true;
                        }
                    }
                }
                if !moved {
                    break;
                }
            }
            spacing *= 0.5;
        }
        refined.push(here);
    }
    refined.sort_by(|a, b| a.2.total_cmp(&b.2));
    let cmax_low = cmax_floor(max_x) * (1.0 + 1e-6);
    let mut out: Vec<[f64; 5]> = refined
        .iter()
        .map(|&(lm, ln_, _, (_, y0, alpha, beta))| {
            let (m, n) = (lm.exp(), ln_.exp());
            // α = (base/Cmax)^m and β = (base/C1)^n in the scaled variable C/base
            let cmax = (base * alpha.powf(-1.0 / m)).max(cmax_low);
            let c1 = base * beta.powf(-1.0 / n);
            [y0, cmax, m, c1, n]
        })
        .collect();
    if out.is_empty() {
        // no admissible grid point: a neutral start inside the box
        out.push([fixed_y0.unwrap_or(1.0), 2.0 * base, 2.0, base, 1.0]);
    }
    out
}

/// Reweighting passes of the Eq. 17 start's linear solve.
const REWEIGHT_PASSES: usize = 3;

/// (s^m, s^n) for a scaled porosity s ≥ 0 (0 at s = 0).
fn scaled_powers(s: f64, m: f64, n: f64) -> (f64, f64) {
    if s > 0.0 {
        (s.powf(m), s.powf(n))
    } else {
        (0.0, 0.0)
    }
}

/// The solution of a 3 × 3 symmetric system by Cramer's rule (None when singular).
fn solve3(a: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(a);
    let scale: f64 = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    if d.abs() <= 1e-14 * scale.powi(3) {
        return None;
    }
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = r[i];
        }
        *o = det3(m) / d;
    }
    Some(out)
}

/// (Cmax, ln prefactor, m) minimising the log-space residual of the linearised power law.
/// The most points a start heuristic looks at. A start only has to land in the basin of the
/// minimum (the fit itself uses every point); its grid searches pass over the points a few
/// hundred times, which for a million rows would cost more than the fit.
pub const START_POINTS: usize = 4096;

/// Every k-th point, so that at most [`START_POINTS`] remain (unchanged below that, so small
/// data sets start exactly as before).
fn thin_for_start(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if points.len() <= START_POINTS {
        return points;
    }
    let stride = points.len().div_ceil(START_POINTS);
    points.into_iter().step_by(stride).collect()
}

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

/// (C/Cmax)^m and (C/C1)^n of Eq. 17 (both 0 at C = 0).
#[inline]
fn eq17_terms(c: f64, q: &[f64]) -> (f64, f64) {
    if c > 0.0 {
        ((c / q[0]).powf(q[1]), (c / q[2]).powf(q[3]))
    } else {
        (0.0, 0.0)
    }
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
            LawKind::Eq17 => {
                let (a, b) = eq17_terms(c, q);
                y0 * (1.0 - a) / (1.0 + b)
            }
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
                // a = (C/Cmax)^m, b = (C/C1)^n; ∂a/∂Cmax = −m a/Cmax, ∂a/∂m = a ln(C/Cmax),
                // ∂b/∂C1 = −n b/C1, ∂b/∂n = b ln(C/C1); a ln(·) → 0 as C → 0 (written as 0)
                let (cmax, m, c1, n) = (q[0], q[1], q[2], q[3]);
                let (a, b) = eq17_terms(c, q);
                let num = 1.0 - a;
                let den = 1.0 + b;
                if off == 1 {
                    g[0] = num / den;
                }
                let a_ln = if c > 0.0 { a * (c / cmax).ln() } else { 0.0 };
                let b_ln = if c > 0.0 { b * (c / c1).ln() } else { 0.0 };
                g[off] = y0 * m * a / (cmax * den);
                g[off + 1] = -y0 * a_ln / den;
                g[off + 2] = y0 * num * n * b / (c1 * den * den);
                g[off + 3] = -y0 * num * b_ln / (den * den);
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

    /// The paper's Eq. 17 parameters (Fig. 10b: Cmax 0.3481, m 4.8947, C1 0.4018, n 0.6903)
    /// give σ/σ0 = 0.81 / 0.72 / 0.58 / 0.47 at C = 0.05 / 0.1 / 0.2 / 0.25 (two decimals, so
    /// the tolerance is half a unit of the last digit).
    #[test]
    fn eq17_with_the_paper_parameters() {
        let law = Law::normalised(LawKind::Eq17);
        let p = [0.3481, 4.8947, 0.4018, 0.6903];
        for (c, expect) in [(0.05, 0.81), (0.1, 0.72), (0.2, 0.58), (0.25, 0.47)] {
            let v = law.value(c, &p);
            assert!((v - expect).abs() <= 0.005, "C = {c}: {v} vs {expect}");
        }
        assert_eq!(law.value(0.0, &p), 1.0);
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
