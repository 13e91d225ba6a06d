//! The compression scene: validation errors, loading diagram shape, porous vs solid.

use mca_core::compression::CompressionRun;
use mca_core::{
    CompressionScene, CoreError, EngineParams, Material, NoObserver, Numerics, Recorder,
    StopReason, run_compression,
};

use crate::helpers::fcc;

#[test]
fn bad_values_are_typed_errors_naming_the_key() {
    let sample = fcc(3.0, 4.0, 0.0, 1);
    let mut m = Material::zro2(2e9);
    m.young_modulus_pa = -1.0;
    let e = run_compression(
        &sample,
        &m,
        &EngineParams::default(),
        &CompressionScene::default(),
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("material.young_modulus_pa = -1 is out of range: must be in [1e3, 1e13]"),
        "{e}"
    );
    assert_eq!(e.kind(), mca_core::ErrorKind::Input);
    let e = run_compression(
        &sample,
        &Material::zro2(2e9),
        &EngineParams {
            numerics: Numerics {
                dt_factor: 3.0,
                ..Numerics::default()
            },
            ..EngineParams::default()
        },
        &CompressionScene::default(),
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(matches!(e, CoreError::TimeStepTooLarge { .. }), "{e}");
    let e = run_compression(
        &sample,
        &Material::zro2(2e9),
        &EngineParams::default(),
        &CompressionScene {
            velocity_m_s: f64::NAN,
            ..CompressionScene::default()
        },
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(
        e.to_string().starts_with("loading.velocity_m_s = NaN"),
        "{e}"
    );
    let e = run_compression(
        &sample,
        &Material::zro2(2e9),
        &EngineParams {
            numerics: Numerics {
                threads: 0,
                ..Numerics::default()
            },
            ..EngineParams::default()
        },
        &CompressionScene::default(),
        &mut NoObserver,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("engine.threads = 0"), "{e}");
}

/// A run that goes non-finite stops at once with the step and automaton, is marked incomplete,
/// and has delivered its rows so far.
#[test]
fn non_finite_state_stops_with_step_and_automaton() {
    let sample = fcc(3.0, 4.0, 0.0, 1);
    let scene = CompressionScene {
        row_every_steps: 1,
        ..CompressionScene::default()
    };
    let mut run = CompressionRun::new(
        &sample,
        &Material::zro2(2e9),
        &EngineParams::default(),
        &scene,
    )
    .unwrap();
    // poison one automaton's spin: the next step's gather sees a non-finite torque there
    run.simulation_mut().state_mut().automata.angular_velocity[7] = [f64::NAN, 0.0, 0.0];
    let mut rec = Recorder::default();
    let r = run.run(&mut rec);
    assert_eq!(r.stop, StopReason::NonFinite);
    assert!(!r.complete);
    let e = r.error.expect("an error");
    assert!(matches!(e, CoreError::NonFinite { step: 1, .. }), "{e}");
    assert!(e.to_string().contains("at step 1 (automaton"), "{e}");
    assert!(rec.rows.is_empty());
}

/// The loading diagram rises linearly to the first break and then peaks; the porous brick
/// (C = 0.3) drops after its peak; it is softer and weaker than the solid brick of the same size
/// (S0 Fig. 8, 10). The pore-free ordered brick keeps a plateau near 0.9 of its peak instead of
/// dropping (docs/model.md, "Broken pairs and the post-peak branch"), so the drop is asserted on the
/// porous one.
#[test]
fn diagram_rises_peaks_drops_and_pores_weaken() {
    let material = Material::zro2(2.0e9);
    let scene = CompressionScene {
        velocity_m_s: 2.0,
        max_strain: 0.08,
        row_every_steps: 10,
        // the whole post-peak branch: this test asserts the drop
        stop_strain_past_peak: f64::INFINITY,
        ..CompressionScene::default()
    };
    let mut runs = Vec::new();
    for porosity in [0.0, 0.3] {
        let sample = fcc(5.0, 7.5, porosity, 3);
        let mut rec = Recorder::default();
        let r = run_compression(
            &sample,
            &material,
            &EngineParams::default(),
            &scene,
            &mut rec,
        )
        .unwrap();
        assert!(r.complete && r.error.is_none(), "{:?}", r.error);
        runs.push((r, rec));
    }
    let (solid, porous) = (&runs[0], &runs[1]);
    for (r, rec) in [solid, porous] {
        let s = &r.summary;
        assert!(s.broken_pairs > 0);
        // linear up to the first break: half the strain gives half the stress (±10 %)
        let at = |e: f64| {
            rec.rows
                .iter()
                .find(|row| row.strain >= e)
                .unwrap()
                .stress_pa
        };
        let ratio = at(0.5 * s.strain_at_first_break) / at(s.strain_at_first_break);
        assert!((ratio - 0.5).abs() < 0.05, "not linear: {ratio}");
        assert!(s.strength_pa >= at(s.strain_at_first_break));
    }
    let last = porous.1.rows.last().unwrap();
    assert!(
        last.stress_pa < 0.7 * porous.0.summary.strength_pa,
        "porous: no drop ({:?})",
        porous.0.stop
    );
    assert!(
        porous.0.summary.e_eff_pa < 0.5 * solid.0.summary.e_eff_pa,
        "E {} vs {}",
        porous.0.summary.e_eff_pa,
        solid.0.summary.e_eff_pa
    );
    assert!(porous.0.summary.strength_pa < 0.5 * solid.0.summary.strength_pa);
}

/// A strength run stops soon after the peak (model only what a scene needs): the
/// default `stop_strain_past_peak` ends it 1 % strain past the peak, with the same strength and
/// peak strain as the run that goes on to the maximum strain, in fewer steps. At the default
/// 0.5 m/s this held for all of seeds 1–5 of this brick; at 2 m/s two of them (seeds 3, 5) show a
/// later, higher transient peak (+12 %, +3 %) that the early stop misses (configs/README.md).
#[test]
fn strength_runs_stop_soon_after_the_peak_with_the_same_strength() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(5.0, 7.5, 0.3, 3);
    let run = |scene: CompressionScene| {
        let r = run_compression(
            &sample,
            &material,
            &EngineParams::default(),
            &scene,
            &mut Recorder::default(),
        )
        .unwrap();
        assert!(r.complete && r.error.is_none(), "{:?}", r.error);
        r
    };
    let base = CompressionScene {
        max_strain: 0.08,
        ..CompressionScene::default()
    };
    let early = run(base);
    let full = run(CompressionScene {
        stop_strain_past_peak: f64::INFINITY,
        stop_drop_fraction: 0.0,
        ..base
    });
    assert_eq!(full.stop, StopReason::MaxStrain);
    assert!(
        matches!(early.stop, StopReason::PastPeak | StopReason::StressDrop),
        "{:?}",
        early.stop
    );
    // the same trajectory up to the stop: bit-identical peak
    assert_eq!(early.summary.strength_pa, full.summary.strength_pa);
    assert_eq!(early.summary.strain_at_peak, full.summary.strain_at_peak);
    assert!(early.summary.final_strain <= early.summary.strain_at_peak + 0.01 + 1e-3);
    // stopping 1 % strain past the peak instead of at 8 % saves over a quarter of the steps
    // (measured: 10 716 against 19 315)
    assert!(
        early.summary.steps * 4 < full.summary.steps * 3,
        "{} vs {} steps",
        early.summary.steps,
        full.summary.steps
    );
}

/// A run cut by `max_strain` on its rising branch reports its last stress as the "strength",
/// which is only a lower bound: `peak_passed` says so. The same brick loaded on to fracture
/// and past the peak has `peak_passed` and a higher strength.
#[test]
fn a_run_cut_before_its_peak_is_flagged() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(5.0, 7.5, 0.1, 2);
    let run = |max_strain: f64| {
        let scene = CompressionScene {
            velocity_m_s: 2.0,
            max_strain,
            ..CompressionScene::default()
        };
        let r = run_compression(
            &sample,
            &material,
            &EngineParams::default(),
            &scene,
            &mut NoObserver,
        )
        .unwrap();
        assert!(r.complete && r.error.is_none(), "{:?}", r.error);
        r
    };
    // 0.5 % strain is far below the first break of this brick (about 2 %)
    let cut = run(0.005);
    assert_eq!(cut.stop, StopReason::MaxStrain);
    assert!(!cut.summary.peak_passed);
    let full = run(0.08);
    assert!(
        matches!(full.stop, StopReason::PastPeak | StopReason::StressDrop),
        "{:?}",
        full.stop
    );
    assert!(full.summary.peak_passed);
    assert!(full.summary.strength_pa > 2.0 * cut.summary.strength_pa);
}

/// Takes a checkpoint at each of `at` (steps) and keeps every row, like a CLI that stores
/// checkpoints would.
#[derive(Default)]
struct Checkpointer {
    at: Vec<u64>,
    taken: Vec<mca_core::RunCheckpoint>,
    rows: Vec<mca_core::DiagramRow>,
}

impl mca_core::Observer for Checkpointer {
    fn row(&mut self, row: &mca_core::DiagramRow) {
        self.rows.push(*row);
    }
    fn checkpoint_due(&mut self, step: u64) -> bool {
        self.at.contains(&step)
    }
    fn checkpoint(&mut self, checkpoint: &mca_core::RunCheckpoint) -> mca_core::Control {
        self.taken.push(checkpoint.clone());
        mca_core::Control::Continue
    }
}

/// The summary without what measures the machine (wall time and the rate from it), as its
/// `Debug` text: every number printed exactly (shortest round-trip form), and a NaN field
/// (e.g. the kinetic ratio of a run whose linear branch is static) equal to itself.
fn machine_free(s: &mca_core::Summary) -> String {
    let s = mca_core::Summary {
        wall_s: 0.0,
        automaton_steps_per_s: 0.0,
        elastic_start: s.elastic_start.map(|e| mca_core::ElasticStart {
            static_wall_s: 0.0,
            ..e
        }),
        ..s.clone()
    };
    format!("{s:?}")
}

/// A run continued from a checkpoint ends exactly as the run that was not stopped: the same
/// rows (the checkpoint's and the new ones) and the same summary, bit for bit, whether the
/// checkpoint was taken in the elastic part, after the first break or past the peak. Exact
/// equality is the requirement: a restart may not change a result at all.
#[test]
fn a_resumed_run_is_bit_identical_to_the_uninterrupted_one() {
    let material = Material::zro2(2.0e9);
    let sample = fcc(4.0, 6.0, 0.3, 2);
    // from rest, and with the elastic start (whose record is part of the checkpoint)
    for static_start in [
        None,
        Some(mca_core::StaticStart {
            fraction: 0.9,
            params: mca_core::StaticParams::default(),
        }),
    ] {
        let scene = CompressionScene {
            velocity_m_s: 2.0,
            max_strain: 0.08,
            row_every_steps: 7,
            progress_every_steps: 50,
            static_start,
            ..CompressionScene::default()
        };
        let engine = EngineParams::default();
        let new_run = || CompressionRun::new(&sample, &material, &engine, &scene).unwrap();
        let mut plain = Recorder::default();
        let reference = new_run().run(&mut plain);
        assert!(reference.complete, "{:?}", reference.error);
        let steps = reference.summary.steps;
        let first_break_step = plain
            .rows
            .iter()
            .find(|r| r.broken_pairs > 0)
            .expect("the run fractures")
            .step;
        // an odd step between rows, one just after the first break, one late
        let at = vec![steps / 5 + 3, first_break_step + 1, steps - 2];
        let mut taker = Checkpointer {
            at: at.clone(),
            ..Checkpointer::default()
        };
        let with_checkpoints = new_run().run(&mut taker);
        assert_eq!(taker.rows, plain.rows, "taking checkpoints changed the run");
        assert_eq!(taker.taken.len(), at.len());
        for checkpoint in taker.taken {
            assert!(at.contains(&checkpoint.steps()));
            let mut rows = checkpoint.rows().to_vec();
            let mut rest = Recorder::default();
            let resumed = new_run().resume(checkpoint, &mut rest).unwrap();
            rows.extend(rest.rows);
            assert_eq!(rows, plain.rows);
            assert_eq!(resumed.stop, reference.stop);
            assert_eq!(
                machine_free(&resumed.summary),
                machine_free(&reference.summary)
            );
        }
        assert_eq!(
            machine_free(&with_checkpoints.summary),
            machine_free(&reference.summary)
        );
        assert_eq!(
            reference.summary.elastic_start.is_some(),
            static_start.is_some()
        );
    }
}

/// A checkpoint is continued only by a run of the same sample and time step.
#[test]
fn a_checkpoint_of_another_run_is_refused() {
    let material = Material::zro2(2.0e9);
    let scene = CompressionScene::default();
    let engine = EngineParams::default();
    let sample = fcc(3.0, 4.0, 0.2, 1);
    let mut taker = Checkpointer {
        at: vec![5],
        ..Checkpointer::default()
    };
    let mut short = scene;
    short.max_steps = 6;
    CompressionRun::new(&sample, &material, &engine, &short)
        .unwrap()
        .run(&mut taker);
    let checkpoint = taker.taken.pop().expect("a checkpoint at step 5");
    let other_seed = fcc(3.0, 4.0, 0.2, 2);
    let e = CompressionRun::new(&other_seed, &material, &engine, &scene)
        .unwrap()
        .resume(checkpoint.clone(), &mut NoObserver)
        .unwrap_err();
    assert!(matches!(e, CoreError::CheckpointMismatch { .. }), "{e}");
    assert_eq!(e.kind(), mca_core::ErrorKind::Input);
    let finer = EngineParams {
        numerics: Numerics {
            dt_factor: 0.4,
            ..Numerics::default()
        },
        ..engine
    };
    let e = CompressionRun::new(&sample, &material, &finer, &scene)
        .unwrap()
        .resume(checkpoint, &mut NoObserver)
        .unwrap_err();
    assert!(e.to_string().contains("time step"), "{e}");
}
