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
