//! The compression scene: validation errors, loading diagram shape, porous vs solid.

use mca_core::compression::CompressionRun;
use mca_core::{
    CompressionScene, CoreError, EngineParams, Material, NoObserver, Recorder, StopReason,
    run_compression,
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
    assert_eq!(
        e.to_string(),
        "material.young_modulus_pa = -1 is out of range: must be > 0"
    );
    let e = run_compression(
        &sample,
        &Material::zro2(2e9),
        &EngineParams {
            dt_factor: 3.0,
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
            threads: 0,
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
