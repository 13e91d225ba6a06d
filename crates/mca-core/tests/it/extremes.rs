//! Stability at the extremes (the table is docs/stability-extremes.md): for each
//! extreme input the explicit path (`run_compression`) is right within a stated tolerance, or
//! refuses before it starts, or stops with a clear error the moment it goes unstable.
//!
//! "Right" is measured against two answers: the material constants (E0, ν), which a solid brick
//! approaches with its size (base 5: E_eff/E0 = 0.9289 at ν = 0.3, docs/model.md), and the static
//! equilibrium of the same discrete model on the same sample (`solve_modulus`, CG), which the
//! explicit path must reproduce when it is quasi-static.
//!
//! Every test runs in seconds in the test profile.

use mca_core::{
    CompressionScene, CoreError, EngineParams, Material, NoObserver, Numerics, Predictor,
    RotationLawKind, RunReport, StaticParams, StopReason, run_compression, solve_modulus, timestep,
};
use mca_lattice::{BrickSpec, LatticeError, Packing, PoreSpec, Sample};

fn brick(base: f64, height: f64, porosity: f64, seed: u64) -> Result<Sample, LatticeError> {
    Sample::build(
        BrickSpec {
            packing: Packing::Fcc,
            diameter_m: 1e-6,
            base,
            height,
        },
        PoreSpec {
            porosity,
            seed,
            ..PoreSpec::default()
        },
    )
}

fn solid5() -> Sample {
    brick(5.0, 7.5, 0.0, 1).unwrap()
}

fn material(nu: f64) -> Material {
    Material {
        poisson_ratio: nu,
        ..Material::zro2(f64::INFINITY)
    }
}

fn engine(predictor: Predictor) -> EngineParams {
    EngineParams {
        numerics: Numerics {
            predictor,
            threads: 1,
            ..Numerics::default()
        },
        ..EngineParams::default()
    }
}

/// The elastic scene of the docs/model.md size table: 0.2 % strain, v = 0.5 m/s.
fn elastic() -> CompressionScene {
    CompressionScene {
        max_strain: 2e-3,
        ..CompressionScene::default()
    }
}

fn run(sample: &Sample, m: &Material, e: &EngineParams, s: &CompressionScene) -> RunReport {
    run_compression(sample, m, e, s, &mut NoObserver).unwrap()
}

/// Runs the explicit elastic scene and the static solve on `sample`; returns (explicit E/E0,
/// explicit ν_eff, static E/E0, static ν_eff).
fn explicit_and_static(sample: &Sample, m: &Material, e: &EngineParams) -> (f64, f64, f64, f64) {
    let r = run(sample, m, e, &elastic());
    assert!(r.complete && r.error.is_none(), "{:?}", r.error);
    let st = solve_modulus(sample, m, e, &StaticParams::default()).unwrap();
    let e0 = m.young_modulus_pa;
    (
        r.summary.e_eff_pa / e0,
        r.summary.nu_eff,
        st.e_eff_pa / e0,
        st.nu_eff,
    )
}

/// ν = 0, 0.45, 0.49 with the default two-pass predictor: ν_eff within 0.015 of ν,
/// E_eff/E0 within 0.08 of 1 (the base-5 size effect: 0.929 at ν = 0.3), and E_eff within the
/// stated fraction of the static equilibrium of the same brick (ν_eff within 0.01). The
/// explicit-static gap grows as D = 3ν/(1+ν) → 1: the predictor passes contract the mean-stress
/// fixed point by |D| each, so two (or four) passes leave part of it unconverged, which biases
/// E_eff high (measured: 0.03 % at ν = 0, +1.1 % at 0.45, +2.6 % at 0.49, +4.3 % at 0.499 and
/// ν_eff 0.012 high; at 0.49 four-pass and v = 0.1 m/s still +1.5 %). Hence the explicit limit
/// ν ≤ 0.49 (0.499 is refused, next tests); `mca modulus` has no such bias.
#[test]
fn poisson_zero_and_near_incompressible_are_right() {
    let sample = solid5();
    let mut failures = Vec::new();
    for (nu, tol) in [(0.0, 0.005), (0.45, 0.015), (0.49, 0.03)] {
        let m = material(nu);
        let (e, n, es, ns) = explicit_and_static(&sample, &m, &engine(Predictor::TwoPass));
        eprintln!(
            "ν {nu}: explicit E/E0 {e:.4} ν_eff {n:.4}; static {es:.4} {ns:.4}; gap {:+.2} %",
            100.0 * (e / es - 1.0)
        );
        if (n - nu).abs() >= 0.015
            || (e - 1.0).abs() >= 0.08
            || (e / es - 1.0).abs() >= tol
            || (n - ns).abs() >= 0.01
        {
            failures.push(nu);
        }
    }
    assert!(failures.is_empty(), "out of tolerance at ν = {failures:?}");
}

/// ν < 0 down to the two-pass limit −0.5: right within the same tolerances (measured against
/// the static solve: +0.04 % at −0.2, −1.4 % at −0.5 where D = −3). Below ν ≈ −0.35 the
/// default dt (0.5 R/c_p) lies above the stable limit of the Eq. 14 rotation law (0.397 R/c_s,
/// 0.486 R/c_p at ν = −0.5), so these runs use dt 0.4 R/c_p.
#[test]
fn negative_poisson_ratios_are_right_down_to_the_two_pass_limit() {
    let sample = solid5();
    for nu in [-0.2, -0.5] {
        let m = material(nu);
        let mut params = engine(Predictor::TwoPass);
        params.numerics.dt_factor = 0.4;
        let (e, n, es, ns) = explicit_and_static(&sample, &m, &params);
        eprintln!("ν {nu}: explicit E/E0 {e:.4} ν_eff {n:.4}; static {es:.4} {ns:.4}");
        assert!((n - nu).abs() < 0.015, "ν {nu}: ν_eff {n}");
        assert!((e - 1.0).abs() < 0.08, "ν {nu}: E/E0 {e}");
        assert!(
            (e / es - 1.0).abs() < 0.02,
            "ν {nu}: explicit {e} static {es}"
        );
        assert!((n - ns).abs() < 0.01, "ν {nu}: ν_eff {n} static {ns}");
    }
}

/// Below each predictor's measured limit, and above 0.49, the explicit path refuses before it
/// starts, naming the key, the range and the static solver; at the limits it is accepted. The
/// static solver takes every ν in (−1, 0.5).
#[test]
fn poisson_ratio_below_the_predictor_limit_is_refused() {
    let sample = solid5();
    for (predictor, limit, bad) in [
        (Predictor::TwoPass, -0.5, [-0.55, -0.9, 0.499]),
        (Predictor::FourPass, -0.25, [-0.3, -0.5, 0.495]),
        (Predictor::Lagged, -0.2, [-0.27, -0.9, 0.499]),
    ] {
        assert_eq!(
            mca_core::simulation::min_explicit_poisson_ratio(predictor),
            limit
        );
        // dt 0.4 R/c_p: the default 0.5 is above the stable limit at ν = −0.5 (previous test)
        let mut e = engine(predictor);
        e.numerics.dt_factor = 0.4;
        for nu in bad {
            let err = run_compression(&sample, &material(nu), &e, &elastic(), &mut NoObserver)
                .unwrap_err();
            assert!(
                matches!(err, CoreError::PoissonRatioUnstable { .. }),
                "{predictor:?} ν {nu}: {err}"
            );
            let text = err.to_string();
            assert!(
                text.starts_with(&format!("material.poisson_ratio = {nu} ")),
                "{text}"
            );
            assert!(
                text.contains(&format!("must be in [{limit}, 0.49]"))
                    && text.contains("mca modulus"),
                "{text}"
            );
        }
        let run =
            mca_core::compression::CompressionRun::new(&sample, &material(limit), &e, &elastic());
        assert!(run.is_ok(), "{predictor:?} at its limit {limit}");
    }
    // the static path has no predictor: ν = −0.9 is solved
    let m = material(-0.9);
    let st = solve_modulus(
        &sample,
        &m,
        &EngineParams::default(),
        &StaticParams::default(),
    )
    .unwrap();
    eprintln!(
        "static ν −0.9: E/E0 {:.4} ν_eff {:.4}",
        st.e_eff_pa / m.young_modulus_pa,
        st.nu_eff
    );
    assert!((st.nu_eff + 0.9).abs() < 0.05, "{}", st.nu_eff);
}

/// A finite blow-up cannot slip through: the lagged predictor at ν = 0.3 loaded to fracture ran
/// away (kinetic energy 75× the work done) and, before the energy detector, ended "complete" on
/// a spurious stress drop with a garbage strength. Now it stops with `EnergyRunaway` at the step
/// the energy balance broke, complete = false and no moduli or strength in the summary.
#[test]
fn lagged_runaway_is_stopped_by_the_energy_detector() {
    let sample = solid5();
    let m = Material {
        strength_pa: 2e9,
        ..material(0.3)
    };
    let scene = CompressionScene {
        max_strain: 0.05,
        ..CompressionScene::default()
    };
    let r = run(&sample, &m, &engine(Predictor::Lagged), &scene);
    eprintln!("{:?} after {} steps", r.error, r.summary.steps);
    assert!(!r.complete);
    assert_eq!(r.stop, StopReason::NonFinite);
    match r.error {
        Some(CoreError::EnergyRunaway {
            step,
            kinetic_j,
            work_j,
        }) => {
            assert_eq!(step, r.summary.steps);
            assert!(kinetic_j > 2.0 * work_j);
        }
        other => panic!("expected EnergyRunaway, got {other:?}"),
    }
    assert!(r.summary.e_eff_pa.is_nan() && r.summary.nu_eff.is_nan());
    assert!(r.summary.strength_pa.is_nan());
    // the same brick with the default predictor: no false alarm, to fracture
    let r = run(&sample, &m, &engine(Predictor::TwoPass), &scene);
    assert!(r.complete && r.error.is_none(), "{:?}", r.error);
}

/// Time-step factors from 0.5 R/c_p to just below the stable limit give the same E_eff within
/// 2e-4 (measured 5e-5 with the harmonic-mean law); just above the limit is refused. The
/// limit at ν = 0.3 is 0.6 R/c_s = 1.122 R/c_p with the harmonic-mean rotation law and
/// √(7/16) of that, 0.742 R/c_p, with the Eq. 14 law (timestep::rotation_dt_scale).
#[test]
fn time_step_factors_up_to_the_stable_limit_agree_and_above_it_are_refused() {
    let sample = solid5();
    let m = material(0.3);
    let unit = timestep::time_unit(&m, 1e-6);
    for (kind, expected_limit) in [
        (RotationLawKind::HarmonicMean, 1.122),
        (RotationLawKind::PaperEq14, 1.122 * (7.0f64 / 16.0).sqrt()),
    ] {
        let k = mca_core::law::RotationLaw::of(&m, kind, 1.0).stiffness();
        let limit = timestep::stable_limit(&m, 1e-6, k) / unit;
        assert!((limit - expected_limit).abs() < 0.001, "{limit}");
        let mut e_ref = f64::NAN;
        for f in [0.5, 0.7 * limit, 0.85 * limit, 0.999 * limit] {
            let mut e = engine(Predictor::TwoPass);
            e.numerics.dt_factor = f;
            e.model.rotation_law = kind;
            let r = run(&sample, &m, &e, &elastic());
            assert!(r.complete, "{} dt {f}: {:?}", kind.name(), r.error);
            let ee = r.summary.e_eff_pa / m.young_modulus_pa;
            eprintln!(
                "{} dt {f:.4} R/c_p: E/E0 {ee:.6} ν_eff {:.5}",
                kind.name(),
                r.summary.nu_eff
            );
            if e_ref.is_nan() {
                e_ref = ee;
            }
            assert!((ee / e_ref - 1.0).abs() < 2e-4, "dt {f}: {ee} vs {e_ref}");
        }
        let mut e = engine(Predictor::TwoPass);
        e.numerics.dt_factor = 1.001 * limit;
        e.model.rotation_law = kind;
        let err = run_compression(&sample, &m, &e, &elastic(), &mut NoObserver).unwrap_err();
        assert!(matches!(err, CoreError::TimeStepTooLarge { .. }), "{err}");
        assert!(err.to_string().contains("above the stable limit"), "{err}");
    }
}

/// Base 2 and 3 automata (18 and 48 automata): stable, and the explicit path reproduces the
/// static equilibrium of the same tiny brick within 1 % (E) and 0.015 (ν; base 2: 0.009). Their
/// E_eff/E0 (0.64, 0.80) is the discrete model's size effect, not a material property; it
/// grows monotonically towards the base-5 value 0.929.
#[test]
fn tiny_bricks_base_2_and_3_match_their_static_equilibrium() {
    let m = material(0.3);
    let mut last = 0.0;
    for base in [2.0, 3.0, 5.0] {
        let sample = brick(base, 1.5 * base, 0.0, 1).unwrap();
        let (e, n, es, ns) = explicit_and_static(&sample, &m, &engine(Predictor::TwoPass));
        eprintln!(
            "base {base} ({} automata): explicit E/E0 {e:.4} ν_eff {n:.4}; static {es:.4} {ns:.4}",
            sample.len()
        );
        assert!((e / es - 1.0).abs() < 0.01, "base {base}: {e} vs {es}");
        assert!((n - ns).abs() < 0.015, "base {base}: ν {n} vs {ns}");
        assert!(e > last, "base {base}: E/E0 {e} not above {last}");
        last = e;
    }
}

/// Porosity near the loss of connectivity (base 8, height 12, seeds 1–3): C = 0.7 leaves no
/// solid cluster spanning the loading layers for any seed, and sample building refuses with
/// `NoLoadPath`; C = 0.65 loses it for seed 1. C = 0.6 builds and runs; see the next test.
#[test]
fn porosity_without_a_load_path_is_refused_by_sample_building() {
    for seed in 1..=3 {
        let e = brick(8.0, 12.0, 0.7, seed).unwrap_err();
        assert!(matches!(e, LatticeError::NoLoadPath { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("no solid path between its loading layers")
        );
    }
    assert!(matches!(
        brick(8.0, 12.0, 0.65, 1),
        Err(LatticeError::NoLoadPath { .. })
    ));
    assert!(brick(8.0, 12.0, 0.65, 2).is_ok());
    assert!(brick(8.0, 12.0, 0.6, 1).is_ok());
}

/// Very slow loading (the paper's 0.01 m/s) on a tiny brick to 0.2 % strain (24 108 steps):
/// E_eff and ν_eff equal the default 0.5 m/s run's within 2e-4 and 1e-4 (measured 1.1e-4).
#[test]
fn very_slow_loading_matches_the_default_rate() {
    let sample = solid5();
    let m = material(0.3);
    let scene = |v: f64| CompressionScene {
        velocity_m_s: v,
        max_strain: 2e-3,
        ..CompressionScene::default()
    };
    let slow = run(&sample, &m, &engine(Predictor::TwoPass), &scene(0.01));
    let fast = run(&sample, &m, &engine(Predictor::TwoPass), &scene(0.5));
    assert!(slow.complete && fast.complete);
    let (a, b) = (slow.summary.e_eff_pa, fast.summary.e_eff_pa);
    eprintln!(
        "v 0.01: E/E0 {:.6} ({} steps); v 0.5: {:.6}",
        a / m.young_modulus_pa,
        slow.summary.steps,
        b / m.young_modulus_pa
    );
    assert!((a / b - 1.0).abs() < 2e-4, "{a} vs {b}");
    assert!((slow.summary.nu_eff - fast.summary.nu_eff).abs() < 1e-4);
}

/// Fast loading: above 0.005 c_p (21.2 m/s for ZrO2) the run is refused before it starts
/// (at 50 m/s E_eff was 2 % low and the strength 7 % high); a max_strain reached inside the
/// velocity ramp is refused too. On the porous base-5 brick, 5 m/s is indistinguishable from
/// 0.5 m/s (E_eff +0.01 %, measured) and 10 m/s within the trade-off study's quick-look bound
/// of 0.5 % (measured −0.20 %; −0.10 % with the plain end layers of `face-area-plain-ends`).
#[test]
fn fast_loading_is_refused_above_the_measured_limit() {
    let sample = solid5();
    let m = material(0.3);
    let limit = timestep::max_loading_velocity(&m);
    assert!((limit - 21.18).abs() < 0.01, "{limit}");
    let e = engine(Predictor::TwoPass);
    for v in [25.0, 50.0, 500.0] {
        let scene = CompressionScene {
            velocity_m_s: v,
            ..CompressionScene::default()
        };
        let err = run_compression(&sample, &m, &e, &scene, &mut NoObserver).unwrap_err();
        assert!(matches!(err, CoreError::LoadingTooFast { .. }), "{err}");
        assert!(
            err.to_string()
                .starts_with(&format!("loading.velocity_m_s = {v} is too fast")),
            "{err}"
        );
    }
    let err = run_compression(
        &sample,
        &m,
        &e,
        &CompressionScene {
            velocity_m_s: 5.0,
            ..elastic()
        },
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(matches!(err, CoreError::RampTooLong { .. }), "{err}");
    assert!(err.to_string().starts_with("loading.max_strain = 0.002 "));
    // 10 m/s: accepted and right (porous base-5 brick to fracture, as measured)
    let sample = brick(5.0, 7.5, 0.1, 1).unwrap();
    let m = Material::zro2(2e9);
    let scene = |v: f64| CompressionScene {
        velocity_m_s: v,
        max_strain: 0.05,
        ..CompressionScene::default()
    };
    let a = run(&sample, &m, &e, &scene(10.0)).summary;
    let b = run(&sample, &m, &e, &scene(0.5)).summary;
    let c = run(&sample, &m, &e, &scene(5.0)).summary;
    eprintln!(
        "C 0.1: v 10 E/E0 {:.5} σ {:.4e}; v 5 {:.5}; v 0.5 {:.5} σ {:.4e}",
        a.e_eff_pa / 80e9,
        a.strength_pa,
        c.e_eff_pa / 80e9,
        b.e_eff_pa / 80e9,
        b.strength_pa
    );
    assert!((c.e_eff_pa / b.e_eff_pa - 1.0).abs() < 5e-4);
    assert!((a.e_eff_pa / b.e_eff_pa - 1.0).abs() < 5e-3);
    assert!((a.strength_pa / b.strength_pa - 1.0).abs() < 0.05);
}

/// A porous brick near the incompressible end (C = 0.5, base 10, seed 1, 1020 automata,
/// ν = 0.45 and 0.49): before every automaton's mean-stress gain was kept at or below the bulk's,
/// pore-wall sites with gain 4/3 made the two-pass predictor's 1 − D Γ negative and the run was
/// stopped by the energy detector within 130 steps (measured: steps 66 and 110). Now it completes
/// and lands within 3 % of the static equilibrium, the bound of the ν = 0.49 row above (measured
/// +0.05 % at 0.45 and −1.2 % at 0.49).
#[test]
fn porous_near_incompressible_runs_are_stable() {
    let sample = brick(10.0, 15.0, 0.5, 1).unwrap();
    for nu in [0.45, 0.49] {
        let m = material(nu);
        let (e_explicit, _, e_static, _) =
            explicit_and_static(&sample, &m, &engine(Predictor::TwoPass));
        eprintln!("C 0.5 ν {nu}: explicit E/E0 {e_explicit:.5}, static {e_static:.5}");
        assert!((e_explicit / e_static - 1.0).abs() < 0.03, "ν {nu}");
    }
}

/// Porosity 0.6, near the loss of connectivity (base 8, seed 2, 406 automata), with the
/// softer harmonic-mean rotation law: at the default 0.5 m/s the soft network is not loaded
/// quasi-statically (E_eff 24 % above the static equilibrium), which the summary's
/// `max_kinetic_ratio` flags (1.9 > 0.05); at 0.02 m/s the explicit path is right (within 1 %
/// of the static solve) and the ratio is small. (With the stiffer Eq. 14 law the same brick
/// at 0.5 m/s is within 1 % of the static solve but still flagged, KE/W 0.75: the flag is
/// conservative there.)
#[test]
fn porosity_060_is_flagged_at_the_default_rate_and_right_when_slow() {
    let m = material(0.3);
    let sample = brick(8.0, 12.0, 0.6, 2).unwrap();
    let mut params = engine(Predictor::TwoPass);
    params.model.rotation_law = RotationLawKind::HarmonicMean;
    let st = solve_modulus(&sample, &m, &params, &StaticParams::default()).unwrap();
    for (v, quasi_static) in [(0.5, false), (0.02, true)] {
        let scene = CompressionScene {
            velocity_m_s: v,
            ..elastic()
        };
        let r = run(&sample, &m, &params, &scene);
        let s = &r.summary;
        eprintln!(
            "C 0.6 seed 2 v {v}: explicit E/E0 {:.5} ν {:.4} KE/W {:.3}; static {:.5} {:.4}",
            s.e_eff_pa / 80e9,
            s.nu_eff,
            s.max_kinetic_ratio,
            st.e_eff_pa / 80e9,
            st.nu_eff
        );
        assert!(r.complete);
        let gap = (s.e_eff_pa / st.e_eff_pa - 1.0).abs();
        if quasi_static {
            assert!(s.max_kinetic_ratio < 0.05 && gap < 0.01, "v {v}: gap {gap}");
        } else {
            assert!(s.max_kinetic_ratio > 0.5 && gap > 0.1, "v {v}: gap {gap}");
        }
    }
}
