//! Site-percolation threshold estimation on the built-in periodic lattices.
//!
//! Owns: running many Newman–Ziff trials (in parallel, deterministic), the canonical
//! wrapping probability `R_L(p)` by binomial convolution (NZ 2001, Eq. (2)), the
//! estimators of `p_c` built on it, and jackknife standard errors.
//!
//! Must not know about: the command line, output formats or timing. Parallelism is an
//! explicit argument ([`Par`]).
//!
//! # Method
//! A trial occupies the `N` sites of an `L`-periodic lattice in a random order and
//! records `n*`, the occupation at which a cluster first winds around the torus. Over
//! `T` trials, the microcanonical wrapping probability is the empirical distribution
//! function `R_n = #{n* <= n} / T`, and the canonical one is
//! `R_L(p) = Σ_n C(N,n) p^n (1-p)^(N-n) R_n` (NZ 2001, Eq. (2)), with the binomial
//! weights evaluated in log space from the mode outwards (no overflow for any `N`, and
//! terms below `e^-40` of the mode are dropped).
//!
//! [`Method::Crossing`] (the default) returns the `p` where `R_L(p) = R_{L/2}(p)`: at
//! `p_c` the wrapping probability tends to a universal, size-independent value, so the
//! curves of two sizes cross near `p_c` with a bias that falls off like
//! `L^(-1/ν - ω)` and needs no knowledge of that universal value (which differs between
//! 2D and 3D and with the torus shape). [`Method::Level`] solves `R_L(p) = level` for a
//! known universal value instead, and [`Method::MeanFirstWrap`] is the plain mean of
//! `n*/N`, whose bias falls off only like `L^(-1/ν)`; both are kept as diagnostics.
//!
//! Standard errors come from a delete-one-group jackknife over `batches` groups of
//! trials (trial `t` is in group `t mod batches`), which carries the nonlinearity of the
//! crossing through correctly.
//!
//! # Determinism
//! Trial `t` of size tag `s` (0 for `L`, 1 for the comparison size) draws from
//! ChaCha8 seeded with `seed` on stream `s << 32 | t`. Results are collected in trial
//! order, so the estimate is bitwise identical for any thread count.

use rayon::prelude::*;

use crate::lattice::{Lattice, LatticeError, LatticeKind};
use crate::newman_ziff::{FirstWrap, Scratch, run_trial, trial_rng};

/// Which wrapping event defines `n*`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Criterion {
    /// A cluster winds around the torus in any direction (NZ's `R^(e)`).
    Any,
    /// A cluster winds with a non-zero x component (NZ's `R^(1)`).
    X,
    /// Windings along every axis have been seen.
    All,
}

impl Criterion {
    fn pick(self, w: &FirstWrap) -> u32 {
        match self {
            Criterion::Any => w.any,
            Criterion::X => w.x,
            Criterion::All => w.all,
        }
    }
}

/// How `p_c` is read off the wrapping data.
///
/// [`Method::Crossing`] is the default because its finite-size bias is the smallest
/// measured (see the crate docs' table) and it needs no universal constant;
/// [`Method::Level`] is the NZ 2001 choice when the universal wrapping probability of
/// the torus shape is known exactly (2D square torus: 0.690473725 for
/// [`Criterion::Any`], 0.521058290 for [`Criterion::X`]); [`Method::MeanFirstWrap`] is
/// cheap and good in 3D, biased in 2D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// `p` where `R_L(p) = R_small(p)`, with a second set of trials at size `small`.
    Crossing {
        /// The comparison size (`2 <= small < L`); `L / 2` is the usual choice.
        small: u32,
    },
    /// `p` where `R_L(p) = level` (a known universal wrapping probability at `p_c`).
    Level {
        /// Target wrapping probability, in `(0, 1)`.
        level: f64,
    },
    /// Mean of `n*/N` over trials.
    MeanFirstWrap,
}

/// Serial or rayon-parallel trials (the result is bitwise the same either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Par {
    /// One thread, no pool.
    Seq,
    /// The current rayon pool (the global one unless the caller installed another).
    #[default]
    Rayon,
    /// A private rayon pool of this many threads (`>= 1`), built for the call.
    Threads(usize),
}

/// Inputs of [`estimate_threshold`].
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdConfig {
    /// Which lattice.
    pub kind: LatticeKind,
    /// Linear size `L` in cells (`>= 2`; `>= 4` for the default crossing with `L / 2`).
    pub size: u32,
    /// Trials per size (`>= 2`).
    pub trials: u32,
    /// Seed of all random streams.
    pub seed: u64,
    /// Wrapping event.
    pub criterion: Criterion,
    /// Estimator.
    pub method: Method,
    /// Jackknife groups (`2 ..= trials`).
    pub batches: u32,
    /// Parallelism.
    pub par: Par,
}

impl ThresholdConfig {
    /// The default estimator for `kind` at size `size`: crossing of `R_L` and `R_{L/2}`
    /// for the any-direction criterion, 20 jackknife groups.
    pub fn new(kind: LatticeKind, size: u32, trials: u32, seed: u64) -> ThresholdConfig {
        ThresholdConfig {
            kind,
            size,
            trials,
            seed,
            criterion: Criterion::Any,
            method: Method::Crossing { small: size / 2 },
            batches: 20.min(trials.max(2)),
            par: Par::Rayon,
        }
    }
}

/// Why an estimate could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThresholdError {
    /// The lattice could not be built.
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    /// At least 2 trials are needed for an error estimate.
    #[error("trials = {trials}: at least 2 are needed")]
    TooFewTrials { trials: u32 },
    /// Jackknife groups must be in `2..=trials`.
    #[error("batches = {batches}: must be between 2 and trials = {trials}")]
    BadBatches { batches: u32, trials: u32 },
    /// The comparison size of a crossing must be in `2..L`.
    #[error("crossing size {small} must be between 2 and size - 1 = {max}")]
    BadSmallSize { small: u32, max: u32 },
    /// A level must be strictly between 0 and 1.
    #[error("level {level} must be strictly between 0 and 1")]
    BadLevel { level: f64 },
    /// A private thread pool could not be built.
    #[error("cannot start {threads} worker threads: {reason}")]
    ThreadPool { threads: usize, reason: String },
    /// The two curves did not cross inside the critical window (too few trials).
    #[error(
        "the wrapping curves of sizes {small} and {size} do not cross near p_c; use more trials"
    )]
    NoCrossing { size: u32, small: u32 },
}

/// Result of [`estimate_threshold`].
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdEstimate {
    /// Estimated threshold.
    pub pc: f64,
    /// Jackknife standard error of `pc`.
    pub pc_stderr: f64,
    /// Sites of the size-`L` lattice.
    pub n_sites: usize,
    /// Mean of `n*/N` at size `L` (diagnostic; biased like `L^(-1/ν)`).
    pub mean_first_wrap: f64,
    /// `R_L(pc)`: the wrapping probability at the estimate.
    pub wrap_at_pc: f64,
    /// Worker threads the trials ran on.
    pub threads: usize,
    /// The configuration that produced it.
    pub config: ThresholdConfig,
}

/// Canonical wrapping probability `R(p)` of a set of trials.
///
/// ```
/// use mca_percolation::WrapCurve;
///
/// // 4 sites, trials first wrapped at n = 2, 3, 3, 4
/// let r = WrapCurve::new(4, &[2, 3, 3, 4]);
/// assert_eq!(r.at(0.0), 0.0);
/// assert_eq!(r.at(1.0), 1.0);
/// assert!(r.at(0.4) < r.at(0.6));
/// ```
#[derive(Debug, Clone)]
pub struct WrapCurve {
    /// `cum[n]` = number of trials with `n* <= n`, for `n = 0..=N`.
    cum: Vec<u32>,
    trials: u32,
}

impl WrapCurve {
    /// Curve of `n_sites` sites from first-wrap occupations `first` (each clamped to
    /// `n_sites`).
    pub fn new(n_sites: usize, first: &[u32]) -> WrapCurve {
        let mut cum = vec![0u32; n_sites + 1];
        for &f in first {
            cum[(f as usize).min(n_sites)] += 1;
        }
        for n in 1..=n_sites {
            cum[n] += cum[n - 1];
        }
        WrapCurve {
            cum,
            trials: first.len() as u32,
        }
    }

    /// `self` minus the trials of `other` (same lattice): the leave-one-group-out curve.
    fn minus(&self, other: &WrapCurve) -> WrapCurve {
        let cum = self
            .cum
            .iter()
            .zip(&other.cum)
            .map(|(a, b)| a - b)
            .collect();
        WrapCurve {
            cum,
            trials: self.trials - other.trials,
        }
    }

    /// Number of sites `N`.
    pub fn n_sites(&self) -> usize {
        self.cum.len() - 1
    }

    /// Microcanonical `R_n`: fraction of trials wrapped with `n` sites occupied.
    pub fn micro(&self, n: usize) -> f64 {
        if self.trials == 0 {
            return 0.0;
        }
        f64::from(self.cum[n.min(self.n_sites())]) / f64::from(self.trials)
    }

    /// Canonical `R(p) = Σ_n B(N, n, p) R_n`, `p` clamped to `[0, 1]`.
    pub fn at(&self, p: f64) -> f64 {
        let n_sites = self.n_sites();
        if self.trials == 0 || n_sites == 0 || p.is_nan() {
            return 0.0;
        }
        if p <= 0.0 {
            return self.micro(0);
        }
        if p >= 1.0 {
            return self.micro(n_sites);
        }
        let nf = n_sites as f64;
        let mode = (((nf + 1.0) * p).floor() as usize).min(n_sites);
        let odds = (p / (1.0 - p)).ln();
        // log weights relative to the mode; stop once a term is below e^-40 of it
        const CUT: f64 = -40.0;
        let mut num = self.micro(mode);
        let mut den = 1.0;
        let mut lw = 0.0;
        for n in mode + 1..=n_sites {
            lw += ((nf - n as f64 + 1.0) / n as f64).ln() + odds;
            if lw < CUT {
                break;
            }
            let w = lw.exp();
            num += w * self.micro(n);
            den += w;
        }
        lw = 0.0;
        for n in (0..mode).rev() {
            lw += ((n as f64 + 1.0) / (nf - n as f64)).ln() - odds;
            if lw < CUT {
                break;
            }
            let w = lw.exp();
            num += w * self.micro(n);
            den += w;
        }
        num / den
    }

    /// The `p` where `R(p) = level`, by bisection (`R` is non-decreasing in `p`).
    pub fn inverse(&self, level: f64) -> f64 {
        bisect(|p| self.at(p) - level, 0.0, 1.0)
    }
}

/// Root of a non-decreasing `f` on `[lo, hi]` with `f(lo) <= 0 <= f(hi)`, to 1e-12.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// First-wrap occupations of `trials` trials on `lattice`, trial `t` on stream
/// `tag << 32 | t`, in trial order.
pub fn sample_first_wraps(
    lattice: &Lattice,
    trials: u32,
    seed: u64,
    tag: u32,
    par: Par,
) -> Vec<FirstWrap> {
    let n = lattice.n_sites();
    let one = |s: &mut Scratch, t: u32| {
        let mut rng = trial_rng(seed, (u64::from(tag) << 32) | u64::from(t));
        run_trial(lattice, &mut rng, s)
    };
    match par {
        Par::Seq => {
            let mut s = Scratch::new(n);
            (0..trials).map(|t| one(&mut s, t)).collect()
        }
        Par::Rayon => (0..trials)
            .into_par_iter()
            .map_init(|| Scratch::new(n), one)
            .collect(),
        Par::Threads(threads) => {
            match rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .build()
            {
                Ok(pool) => {
                    pool.install(|| sample_first_wraps(lattice, trials, seed, tag, Par::Rayon))
                }
                // no pool: the same numbers on one thread
                Err(_) => sample_first_wraps(lattice, trials, seed, tag, Par::Seq),
            }
        }
    }
}

/// Estimate the site-percolation threshold of `config.kind`.
///
/// ```
/// use mca_percolation::{LatticeKind, ThresholdConfig, estimate_threshold};
///
/// let est = estimate_threshold(&ThresholdConfig::new(LatticeKind::Square, 16, 200, 1)).unwrap();
/// assert!((est.pc - 0.5927).abs() < 0.03);
/// ```
pub fn estimate_threshold(config: &ThresholdConfig) -> Result<ThresholdEstimate, ThresholdError> {
    match config.par {
        Par::Threads(threads) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .build()
                .map_err(|e| ThresholdError::ThreadPool {
                    threads,
                    reason: e.to_string(),
                })?;
            let mut inner = config.clone();
            inner.par = Par::Rayon;
            let mut est = pool.install(|| estimate_in_current_pool(&inner))?;
            est.config = config.clone();
            Ok(est)
        }
        _ => estimate_in_current_pool(config),
    }
}

fn estimate_in_current_pool(config: &ThresholdConfig) -> Result<ThresholdEstimate, ThresholdError> {
    let c = config;
    if c.trials < 2 {
        return Err(ThresholdError::TooFewTrials { trials: c.trials });
    }
    if c.batches < 2 || c.batches > c.trials {
        return Err(ThresholdError::BadBatches {
            batches: c.batches,
            trials: c.trials,
        });
    }
    match c.method {
        Method::Crossing { small } if small < 2 || small >= c.size => {
            return Err(ThresholdError::BadSmallSize {
                small,
                max: c.size.saturating_sub(1),
            });
        }
        Method::Level { level } if !(level > 0.0 && level < 1.0) => {
            return Err(ThresholdError::BadLevel { level });
        }
        _ => {}
    }
    let lattice = Lattice::new(c.kind, c.size)?;
    let n = lattice.n_sites();
    let first: Vec<u32> = sample_first_wraps(&lattice, c.trials, c.seed, 0, c.par)
        .iter()
        .map(|w| c.criterion.pick(w))
        .collect();
    let big = Groups::new(n, &first, c.batches);
    let mean_first_wrap =
        first.iter().map(|&f| f64::from(f)).sum::<f64>() / (f64::from(c.trials) * n as f64);

    // one estimator, applied to the full data and to each leave-one-group-out subset
    let (pc, jack): (f64, Vec<f64>) = match c.method {
        Method::MeanFirstWrap => {
            let mean = |curve: &WrapCurve| mean_of_curve(curve);
            (mean(&big.all), big.loo.iter().map(mean).collect())
        }
        Method::Level { level } => (
            big.all.inverse(level),
            big.loo.iter().map(|r| r.inverse(level)).collect(),
        ),
        Method::Crossing { small } => {
            let small_lattice = Lattice::new(c.kind, small)?;
            let first_small: Vec<u32> =
                sample_first_wraps(&small_lattice, c.trials, c.seed, 1, c.par)
                    .iter()
                    .map(|w| c.criterion.pick(w))
                    .collect();
            let sm = Groups::new(small_lattice.n_sites(), &first_small, c.batches);
            let cross = |a: &WrapCurve, b: &WrapCurve| crossing(a, b);
            let pc = cross(&big.all, &sm.all).ok_or(ThresholdError::NoCrossing {
                size: c.size,
                small,
            })?;
            let mut jack = Vec::with_capacity(c.batches as usize);
            for (a, b) in big.loo.iter().zip(&sm.loo) {
                jack.push(cross(a, b).ok_or(ThresholdError::NoCrossing {
                    size: c.size,
                    small,
                })?);
            }
            (pc, jack)
        }
    };
    Ok(ThresholdEstimate {
        pc,
        pc_stderr: jackknife_stderr(&jack),
        n_sites: n,
        mean_first_wrap,
        wrap_at_pc: big.all.at(pc),
        threads: if c.par == Par::Seq {
            1
        } else {
            rayon::current_num_threads()
        },
        config: c.clone(),
    })
}

/// All trials as one curve plus the leave-one-group-out curves.
struct Groups {
    all: WrapCurve,
    loo: Vec<WrapCurve>,
}

impl Groups {
    fn new(n_sites: usize, first: &[u32], batches: u32) -> Groups {
        let all = WrapCurve::new(n_sites, first);
        let loo = (0..batches as usize)
            .map(|b| {
                let members: Vec<u32> = first
                    .iter()
                    .skip(b)
                    .step_by(batches as usize)
                    .copied()
                    .collect();
                all.minus(&WrapCurve::new(n_sites, &members))
            })
            .collect();
        Groups { all, loo }
    }
}

/// Mean of `n*/N` from a curve's counts.
fn mean_of_curve(curve: &WrapCurve) -> f64 {
    let n = curve.n_sites();
    let mut sum = 0.0;
    let mut prev = 0u32;
    for k in 0..=n {
        sum += f64::from(curve.cum[k] - prev) * k as f64;
        prev = curve.cum[k];
    }
    sum / (f64::from(curve.trials) * n as f64)
}

/// The `p` where `big(p) = small(p)`, searched inside the window where `big` rises from
/// 0.05 to 0.95 (outside it both curves flatten towards 0 or 1 and the difference has
/// no useful sign). `None` when the difference does not change sign there.
fn crossing(big: &WrapCurve, small: &WrapCurve) -> Option<f64> {
    let d = |p: f64| big.at(p) - small.at(p);
    let lo = big.inverse(0.05);
    let hi = big.inverse(0.95);
    if d(lo) > 0.0 || d(hi) < 0.0 {
        return None;
    }
    // the difference is not monotone overall, but bisection only needs the sign change
    let (mut lo, mut hi) = (lo, hi);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if d(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Delete-one-group jackknife standard error.
fn jackknife_stderr(values: &[f64]) -> f64 {
    let g = values.len() as f64;
    let mean = values.iter().sum::<f64>() / g;
    let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    ((g - 1.0) / g * ss).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_curve_matches_direct_binomial_sum() {
        // small N: compare with the textbook sum
        let first = [3u32, 4, 4, 6, 7, 9];
        let curve = WrapCurve::new(10, &first);
        for p in [0.1f64, 0.35, 0.5, 0.8] {
            let mut direct = 0.0;
            for k in 0..=10u32 {
                let binom = (0..k).fold(1.0, |acc, i| acc * f64::from(10 - i) / f64::from(i + 1));
                direct += binom
                    * p.powi(k as i32)
                    * (1.0 - p).powi(10 - k as i32)
                    * curve.micro(k as usize);
            }
            assert!((curve.at(p) - direct).abs() < 1e-12, "p = {p}");
        }
    }

    #[test]
    fn canonical_curve_is_stable_for_large_n() {
        let n = 1_000_000;
        let curve = WrapCurve::new(n, &[n as u32 / 2]);
        assert!((curve.at(0.5) - 0.5).abs() < 0.01);
        assert!(curve.at(0.49) < 1e-6 && curve.at(0.51) > 1.0 - 1e-6);
    }

    #[test]
    fn inverse_and_mean_agree_for_a_step() {
        let curve = WrapCurve::new(100, &[40; 5]);
        assert!((mean_of_curve(&curve) - 0.4).abs() < 1e-12);
        assert!((curve.inverse(0.5) - 0.4).abs() < 0.01);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let mut c = ThresholdConfig::new(LatticeKind::Square, 8, 1, 0);
        assert_eq!(
            estimate_threshold(&c),
            Err(ThresholdError::TooFewTrials { trials: 1 })
        );
        c.trials = 10;
        c.batches = 11;
        assert!(matches!(
            estimate_threshold(&c),
            Err(ThresholdError::BadBatches { .. })
        ));
        c.batches = 5;
        c.method = Method::Crossing { small: 8 };
        assert!(matches!(
            estimate_threshold(&c),
            Err(ThresholdError::BadSmallSize { .. })
        ));
        c.method = Method::Level { level: 1.0 };
        assert!(matches!(
            estimate_threshold(&c),
            Err(ThresholdError::BadLevel { .. })
        ));
        c.size = 1;
        c.method = Method::MeanFirstWrap;
        assert!(matches!(
            estimate_threshold(&c),
            Err(ThresholdError::Lattice(_))
        ));
    }

    #[test]
    fn same_result_serial_and_parallel() {
        let mut c = ThresholdConfig::new(LatticeKind::Bcc, 6, 40, 9);
        c.par = Par::Seq;
        let a = estimate_threshold(&c).unwrap();
        c.par = Par::Rayon;
        let b = estimate_threshold(&c).unwrap();
        assert_eq!(a.pc.to_bits(), b.pc.to_bits());
        assert_eq!(a.pc_stderr.to_bits(), b.pc_stderr.to_bits());
        c.par = Par::Threads(3);
        let d = estimate_threshold(&c).unwrap();
        assert_eq!(d.threads, 3);
        assert_eq!(a.pc.to_bits(), d.pc.to_bits());
    }
}
