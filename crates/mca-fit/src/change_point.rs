//! Change-point fits: one law below an unknown porosity C*, another above, with C* and its
//! uncertainty from the profile of the residual sum of squares.
//!
//! Owns: the scan over splits of the sorted data, the profile, the C* estimate and its
//! interval. Must not know: how the laws are fitted inside (it calls `Law::fit`) or how
//! results are shown.
//!
//! Method. For a split between consecutive distinct porosities the two laws are fitted
//! independently (automatic starts, the laws' own bounds); RSS(split) is their sum. The
//! profile is a step function of C*: every C* in the same gap between data points gives
//! the same partition. The best gap is where the RSS is least; inside it C* is where the two
//! fitted curves cross (the physically continuous break) or the gap's midpoint when they do
//! not cross there. The 68% profile interval is the union of gaps whose RSS exceeds the
//! minimum by at most s² (Δχ² = 1 for one parameter, s² = RSS_min/(n − p) without σ, 1 with
//! σ); the reported standard error is the largest distance from the estimate to the ends of
//! that interval, so estimate ± stderr covers it.

use crate::curve::{FitOptions, FitReport, Model};
use crate::error::FitError;
use crate::laws::Law;

/// One split of the profile: C* anywhere in (lo, hi) gives this RSS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfilePoint {
    pub lo: f64,
    pub hi: f64,
    pub rss: f64,
}

/// The result of [`fit_change_point`].
#[derive(Clone, Debug)]
pub struct ChangePointReport {
    pub c_star: f64,
    /// Half-width that makes c_star ± stderr cover the 68% profile interval.
    pub c_star_stderr: f64,
    /// The 68% profile interval (lo, hi).
    pub interval: (f64, f64),
    /// Whether c_star is the crossing of the two fitted curves (else the gap midpoint).
    pub crossing: bool,
    pub below: FitReport,
    pub above: FitReport,
    /// RSS of both sides at the best split.
    pub rss: f64,
    /// Total number of fitted parameters (both laws and C*).
    pub n_params: usize,
    pub n_points: usize,
    pub profile: Vec<ProfilePoint>,
    /// RSS of the `below` law fitted to all points (NaN if that fit failed): the
    /// no-break alternative.
    pub single_law_rss: f64,
    /// F = ((RSS_single − RSS)/(p_total − p_below)) / (RSS/(n − p_total)): how much the
    /// break improves on one law. The interval on C* is conditional on a break existing;
    /// an F of order 1 says the data do not show one. (The split search makes the usual
    /// F distribution optimistic, so read it as a screen, not a p-value.)
    pub f_statistic: f64,
}

/// Fits `below` to points with x < C* and `above` to points with x > C*.
///
/// Each side needs at least p + 1 points (p its parameters) so that it can be fitted and
/// have a standard error. Splits where a side fails to fit are left out of the profile.
pub fn fit_change_point(
    below: &Law,
    above: &Law,
    x: &[f64],
    y: &[f64],
    sigma: Option<&[f64]>,
    options: &FitOptions,
) -> Result<ChangePointReport, FitError> {
    let n = x.len();
    if y.len() != n {
        return Err(FitError::LengthMismatch {
            what: "y",
            expected: n,
            found: y.len(),
        });
    }
    if let Some(s) = sigma
        && s.len() != n
    {
        return Err(FitError::LengthMismatch {
            what: "sigma",
            expected: n,
            found: s.len(),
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
    let (pb, pa) = (below.n_params(), above.n_params());
    let total_p = pb + pa + 1;
    let (need_b, need_a) = (pb + 1, pa + 1);
    if n < need_b + need_a {
        return Err(FitError::TooFewPoints {
            points: n,
            params: total_p,
            needed: need_b + need_a,
        });
    }

    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let xs: Vec<f64> = order.iter().map(|&i| x[i]).collect();
    let ys: Vec<f64> = order.iter().map(|&i| y[i]).collect();
    let ss: Option<Vec<f64>> = sigma.map(|s| order.iter().map(|&i| s[i]).collect());

    let fit_split = |k: usize| -> Result<(FitReport, FitReport), FitError> {
        let sb = ss.as_ref().map(|s| &s[..k]);
        let sa = ss.as_ref().map(|s| &s[k..]);
        let b = below.fit(&xs[..k], &ys[..k], sb, options)?;
        let a = above.fit(&xs[k..], &ys[k..], sa, options)?;
        Ok((b, a))
    };

    let mut profile = Vec::new();
    let mut best: Option<(usize, f64)> = None;
    for k in need_b..=n - need_a {
        if xs[k - 1] == xs[k] {
            continue; // no C* separates equal porosities
        }
        // a split whose side is singular or fails still has a best RSS but no report;
        // the profile only needs the RSS, so use the converged sides only
        if let Ok((b, a)) = fit_split(k) {
            let rss = b.rss + a.rss;
            profile.push(ProfilePoint {
                lo: xs[k - 1],
                hi: xs[k],
                rss,
            });
            if best.is_none_or(|(_, r)| rss < r) {
                best = Some((k, rss));
            }
        }
    }
    let Some((k_best, rss_min)) = best else {
        return Err(FitError::Invalid(
            "no split of the data could be fitted by both laws".into(),
        ));
    };
    let (below_fit, above_fit) = fit_split(k_best)?;

    let dof = n.saturating_sub(total_p);
    let s2 = if sigma.is_some() {
        1.0
    } else if dof > 0 {
        rss_min / dof as f64
    } else {
        f64::INFINITY
    };
    let mut lo = xs[k_best - 1];
    let mut hi = xs[k_best];
    for pt in &profile {
        if pt.rss <= rss_min + s2 {
            lo = lo.min(pt.lo);
            hi = hi.max(pt.hi);
        }
    }

    // crossing of the two fitted curves inside the best gap, by bisection
    let (g_lo, g_hi) = (xs[k_best - 1], xs[k_best]);
    let diff = |c: f64| below.value(c, &below_fit.params) - above.value(c, &above_fit.params);
    let (d_lo, d_hi) = (diff(g_lo), diff(g_hi));
    let (c_star, crossing) = if d_lo.is_finite() && d_hi.is_finite() && d_lo * d_hi <= 0.0 {
        let (mut a, mut b, mut fa) = (g_lo, g_hi, d_lo);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            let fm = diff(m);
            if fm == 0.0 || (b - a) <= 4.0 * f64::EPSILON * m.abs().max(1.0) {
                a = m;
                b = m;
                break;
            }
            if (fm < 0.0) == (fa < 0.0) {
                a = m;
                fa = fm;
            } else {
                b = m;
            }
        }
        (0.5 * (a + b), true)
    } else {
        (0.5 * (g_lo + g_hi), false)
    };
    let c_star_stderr = (c_star - lo).max(hi - c_star);

    let single_law_rss = below
        .fit(&xs, &ys, ss.as_deref(), options)
        .map(|r| r.rss)
        .unwrap_or(f64::NAN);
    let extra = (total_p - pb) as f64;
    let f_statistic = if dof > 0 && rss_min > 0.0 {
        ((single_law_rss - rss_min) / extra) / (rss_min / dof as f64)
    } else {
        f64::NAN
    };

    Ok(ChangePointReport {
        c_star,
        c_star_stderr,
        interval: (lo, hi),
        crossing,
        below: below_fit,
        above: above_fit,
        rss: rss_min,
        n_params: total_p,
        n_points: n,
        profile,
        single_law_rss,
        f_statistic,
    })
}
