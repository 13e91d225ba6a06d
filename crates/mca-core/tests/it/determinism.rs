//! Bit-identical results for 1 and 2 threads (the gather sums in a fixed order).

use mca_core::{CompressionScene, EngineParams, Material, Numerics, Recorder, run_compression};

use crate::helpers::fcc;

#[test]
fn one_and_two_threads_are_bit_identical() {
    // > 1 work item per stage: 847 automata (2 chunks of 512), ~4600 pairs (5 chunks of 1024)
    let sample = fcc(8.0, 10.0, 0.2, 9);
    assert!(sample.len() > 600);
    let scene = CompressionScene {
        velocity_m_s: 10.0,
        max_strain: 0.4,
        max_steps: 1500,
        ramp_time_s: Some(5e-9),
        row_every_steps: 10,
        ..CompressionScene::default()
    };
    let material = Material::zro2(1.0e9);
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut rec = Recorder::default();
        let r = run_compression(
            &sample,
            &material,
            &EngineParams {
                numerics: Numerics {
                    threads,
                    ..Numerics::default()
                },
                ..EngineParams::default()
            },
            &scene,
            &mut rec,
        )
        .unwrap();
        runs.push((r, rec));
    }
    let (a, b) = (&runs[0], &runs[1]);
    assert!(
        a.0.summary.broken_pairs > 0,
        "the test should exercise fracture"
    );
    assert_eq!(a.1.rows.len(), b.1.rows.len());
    for (x, y) in a.1.rows.iter().zip(&b.1.rows) {
        assert_eq!(
            x.stress_pa.to_bits(),
            y.stress_pa.to_bits(),
            "step {}",
            x.step
        );
        assert_eq!(x.kinetic_energy_j.to_bits(), y.kinetic_energy_j.to_bits());
        assert_eq!(x.elastic_energy_j.to_bits(), y.elastic_energy_j.to_bits());
        assert_eq!(x.lateral_strain.to_bits(), y.lateral_strain.to_bits());
        assert_eq!(x.broken_pairs, y.broken_pairs);
    }
}

/// The lagged predictor is the only reader of σm^(n−1), which a simulation keeps only with that
/// predictor: a lagged run's snapshot continues bit for bit in a fresh lagged simulation, the
/// other predictors hold no such array, and a simulation of another predictor refuses the
/// snapshot (it would step without the array, or with a stale one).
#[test]
fn the_previous_mean_stress_is_kept_for_the_lagged_predictor_only() {
    use mca_core::{Predictor, Simulation};

    use crate::helpers::{randomise, zro2_elastic};
    let sample = fcc(4.0, 5.0, 0.0, 1);
    let with = |predictor| EngineParams {
        numerics: Numerics {
            predictor,
            threads: 1,
            ..Numerics::default()
        },
        ..EngineParams::default()
    };
    let n = sample.len();
    for predictor in [Predictor::TwoPass, Predictor::FourPass] {
        let sim = Simulation::new(&sample, &zro2_elastic(), &with(predictor)).unwrap();
        assert!(sim.state().automata.mean_stress_prev.is_empty());
    }
    let lagged = with(Predictor::Lagged);
    let mut a = Simulation::new(&sample, &zro2_elastic(), &lagged).unwrap();
    assert_eq!(a.state().automata.mean_stress_prev.len(), n);
    randomise(&mut a, 0.05, 3);
    for _ in 0..20 {
        a.step().unwrap();
    }
    let prev = &a.state().automata.mean_stress_prev;
    assert!(
        prev.iter().any(|&s| s != 0.0),
        "the array follows the mean stress"
    );
    let snap = a.snapshot();
    let mut b = Simulation::new(&sample, &zro2_elastic(), &lagged).unwrap();
    b.restore(snap.clone()).unwrap();
    for _ in 0..20 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state(), b.state());
    let mut c = Simulation::new(&sample, &zro2_elastic(), &with(Predictor::TwoPass)).unwrap();
    assert!(c.restore(snap).is_err());
}
