//! The elastic start of a fracture run (docs/model.md "Elastic start"): the explicit state built
//! from the static field is in equilibrium and moves with steady loading, it reaches the same
//! strength as the run from rest, and it keeps the engine's guarantees (bit-identical for any
//! thread count, a resumed run equal to the uninterrupted one).

use mca_core::compression::CompressionRun;
use mca_core::{
    CompressionScene, EngineParams, Material, Numerics, Recorder, StaticParams, StaticStart,
    run_compression,
};

use crate::helpers::fcc;

fn start(fraction: f64) -> Option<StaticStart> {
    Some(StaticStart {
        fraction,
        params: StaticParams::default(),
    })
}

/// The state the start builds is in static equilibrium (the out-of-balance force left by the
/// two Newton steps is far below the linear field's, which is of the order of the strain), the
/// first steps after it keep the kinetic energy of steady loading (no free vibration is
/// launched), and its linear branch has the static solver's modulus.
#[test]
fn the_start_state_is_in_equilibrium_and_moves_with_steady_loading() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(6.0, 9.0, 0.2, 3);
    let engine = EngineParams::default();
    let scene = CompressionScene {
        max_steps: 400,
        row_every_steps: 10,
        static_start: start(0.9),
        ..CompressionScene::default()
    };
    let mut rec = Recorder::default();
    let r = run_compression(&sample, &material, &engine, &scene, &mut rec).unwrap();
    let es = r
        .summary
        .elastic_start
        .expect("a fracture run starts elastically");
    // the linear field's residual is of the order of the start strain (geometric terms)
    assert!(
        es.residual_linear > 0.01 * es.start_strain,
        "{es:?} (the test should see a residual to remove)"
    );
    // Newton with the linear stiffness converges linearly with a rate of the order of the
    // strain: two steps leave ~ε² of the linear residual
    assert!(es.residual < 1e-2 * es.residual_linear, "{es:?}");
    assert!(es.start_strain < es.predicted_first_break_strain);
    assert_eq!(
        r.summary.broken_pairs, 0,
        "no pair breaks before the first-break strain"
    );
    // the static start row, then the explicit rows
    let start_row = &rec.rows[1];
    assert_eq!(start_row.strain, es.start_strain);
    let ke0 = start_row.kinetic_energy_j;
    assert!(ke0 > 0.0);
    for row in &rec.rows[2..] {
        // steady loading: KE stays that of the velocity profile (a state out of balance by
        // the linear field's residual oscillates by tens of per cent here)
        assert!(
            (row.kinetic_energy_j / ke0 - 1.0).abs() < 0.01,
            "step {}: KE {:e} against {ke0:e} at the start",
            row.step,
            row.kinetic_energy_j
        );
    }
    // the linear branch is the static solver's: the start row's secant modulus equals it up
    // to the geometric nonlinearity of a ~1 % strain (the Newton steps moved the reaction by
    // ~0.1 % on the default scene)
    let secant = start_row.stress_pa / start_row.strain;
    assert!(
        (secant / es.e_eff_pa - 1.0).abs() < 5e-3,
        "secant {secant:e} against static {:e}",
        es.e_eff_pa
    );
    assert_eq!(r.summary.e_eff_pa, es.e_eff_pa);
}

/// On a solid brick, whose strength is set by the elastic field alone, the elastic start gives
/// the strength and the strain at the peak of the run from rest within 0.5 % (the acceptance
/// bound; the run from rest itself moves by ~0.1 % when its velocity ramp is made 1.5 times
/// longer, docs/reports/static-start.md) with fewer than half the steps.
#[test]
fn on_a_solid_brick_the_start_reaches_the_strength_of_the_run_from_rest() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(6.0, 9.0, 0.0, 1);
    let engine = EngineParams::default();
    let from_rest = CompressionScene {
        max_strain: 0.04,
        stop_drop_fraction: 0.7,
        ..CompressionScene::default()
    };
    let started = CompressionScene {
        static_start: start(0.9),
        ..from_rest
    };
    let mut none = mca_core::NoObserver;
    let a = run_compression(&sample, &material, &engine, &from_rest, &mut none).unwrap();
    let b = run_compression(&sample, &material, &engine, &started, &mut none).unwrap();
    let (a, b) = (&a.summary, &b.summary);
    assert!(a.peak_passed && b.peak_passed);
    assert!(b.elastic_start.is_some() && a.elastic_start.is_none());
    let rel = |x: f64, y: f64| (x / y - 1.0).abs();
    assert!(
        rel(b.strength_pa, a.strength_pa) < 5e-3,
        "strength {:e} against {:e}",
        b.strength_pa,
        a.strength_pa
    );
    assert!(
        rel(b.strain_at_peak, a.strain_at_peak) < 5e-3,
        "strain at peak {} against {}",
        b.strain_at_peak,
        a.strain_at_peak
    );
    assert!(
        rel(b.strain_at_first_break, a.strain_at_first_break) < 5e-3,
        "first break {} against {}",
        b.strain_at_first_break,
        a.strain_at_first_break
    );
    assert!(
        2 * b.steps < a.steps,
        "{} steps against {}",
        b.steps,
        a.steps
    );
}

/// The static solve is deterministic for any thread count, so a run with an elastic start is
/// bit-identical on 1 and 2 threads, like any run.
#[test]
fn an_elastically_started_run_is_bit_identical_on_one_and_two_threads() {
    let sample = fcc(8.0, 10.0, 0.2, 9);
    let scene = CompressionScene {
        velocity_m_s: 10.0,
        max_strain: 0.4,
        max_steps: 600,
        ramp_time_s: Some(5e-9),
        row_every_steps: 10,
        static_start: start(0.9),
        ..CompressionScene::default()
    };
    let material = Material::zro2(1.0e9);
    let runs: Vec<_> = [1, 2]
        .map(|threads| {
            let mut rec = Recorder::default();
            let engine = EngineParams {
                numerics: Numerics {
                    threads,
                    ..Numerics::default()
                },
                ..EngineParams::default()
            };
            let r = run_compression(&sample, &material, &engine, &scene, &mut rec).unwrap();
            (r, rec)
        })
        .into_iter()
        .collect();
    let (a, b) = (&runs[0], &runs[1]);
    assert!(a.0.summary.elastic_start.is_some());
    assert!(
        a.0.summary.broken_pairs > 0,
        "the test should exercise fracture"
    );
    assert_eq!(a.1.rows, b.1.rows);
    assert_eq!(
        a.0.summary.elastic_start,
        b.0.summary.elastic_start.map(|e| {
            mca_core::ElasticStart {
                static_wall_s: a.0.summary.elastic_start.unwrap().static_wall_s,
                ..e
            }
        })
    );
}

/// A start strain inside the velocity ramp cannot be reached by the steady loading the start
/// assumes: the run starts from rest instead.
#[test]
fn a_start_within_the_velocity_ramp_runs_from_rest() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(4.0, 6.0, 0.0, 1);
    let scene = CompressionScene {
        // the ramp alone strains the brick by ½ v t_r / h = 4 %, beyond the first break
        ramp_time_s: Some(2.0 * 0.04 * 5e-6 / 0.5),
        max_strain: 0.2,
        max_steps: 50,
        static_start: start(0.9),
        ..CompressionScene::default()
    };
    let r = CompressionRun::new(&sample, &material, &EngineParams::default(), &scene)
        .unwrap()
        .run(&mut mca_core::NoObserver);
    assert!(r.summary.elastic_start.is_none());
    assert_eq!(r.summary.steps, 50);
}

/// The start fraction is checked with the scene key in the message.
#[test]
fn a_start_fraction_outside_zero_one_is_refused_by_name() {
    for fraction in [0.0, 1.0, -0.5, f64::NAN] {
        let scene = CompressionScene {
            static_start: start(fraction),
            ..CompressionScene::default()
        };
        let e = scene.validate().unwrap_err();
        assert!(
            e.to_string().contains("loading.static_start_fraction"),
            "{e}"
        );
    }
}
