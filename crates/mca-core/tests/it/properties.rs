//! Property tests: Newton's third law, the pair stress equality, no NaN under random porosity.

use mca_core::law::NormalLaw;
use mca_core::{CompressionScene, EngineParams, Material, NoObserver, Simulation, run_compression};
use proptest::prelude::*;

use crate::helpers::{randomise, try_fcc};

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The normal law keeps σ_ij = σ_ji after every update: side i's stress 2G Δε_ij + D Δσm_i
    /// equals side j's 2G Δε_ji + D Δσm_j, and R Δε_ij + R Δε_ji = Δr (docs/model.md, "Laws").
    #[test]
    fn pair_stress_equality(nu in -0.9f64..0.49, dr in -1e-8f64..1e-8, dsm_i in -1e8f64..1e8, dsm_j in -1e8f64..1e8) {
        let m = Material { young_modulus_pa: 80e9, poisson_ratio: nu, density_kg_m3: 6000.0, strength_pa: 1e9 };
        let r = 0.5e-6;
        let law = NormalLaw::new(&m, r);
        let (de_ij, de_ji, dsig) = law.increment(dr, dsm_i, dsm_j);
        let (g, d) = (m.shear_modulus(), m.many_body_coefficient());
        let side_i = 2.0 * g * de_ij + d * dsm_i;
        let side_j = 2.0 * g * de_ji + d * dsm_j;
        let scale = dsig.abs() + g * dr.abs() / r + dsm_i.abs() + dsm_j.abs();
        prop_assert!((side_i - dsig).abs() <= 1e-12 * scale);
        prop_assert!((side_j - dsig).abs() <= 1e-12 * scale);
        prop_assert!((r * de_ij + r * de_ji - dr).abs() <= 1e-12 * dr.abs().max(1e-30) + 1e-28);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// Newton's third law per pair: the sum of all internal forces of a free sample vanishes to
    /// round-off after every step (each pair adds +F to one automaton and −F to the other).
    #[test]
    fn newtons_third_law(porosity in 0.0f64..0.4, seed in 0u64..1000) {
        // a refused draw is not a sample (NoLoadPath: 1 of 300 seeds at C = 0.4 on this brick)
        let built = try_fcc(4.0, 5.0, porosity, seed);
        prop_assume!(!matches!(built, Err(mca_lattice::LatticeError::NoLoadPath { .. })));
        let sample = built.unwrap();
        let mut sim = Simulation::new(&sample, &Material::zro2(1.5e9), &EngineParams::default()).unwrap();
        randomise(&mut sim, 2.0, seed);
        for _ in 0..50 {
            sim.step().unwrap();
            let f = &sim.state().automata.force;
            let mut sum = [0.0; 3];
            let mut scale = 0.0;
            for v in f {
                for k in 0..3 { sum[k] += v[k]; scale += v[k].abs(); }
            }
            for k in 0..3 { prop_assert!(sum[k].abs() <= 1e-13 * scale.max(1e-300)); }
        }
    }

    /// Random porosity (0–0.5) and seeds, compressed fast to fracture at the default time step:
    /// never non-finite in 1000 steps. A draw that sample building refuses (a base-4 brick at
    /// C ≈ 0.45 can lose every solid path between its loading layers: `NoLoadPath`, as for
    /// C = 0.4549, seed 9741) is not a sample and is skipped.
    #[test]
    fn random_porosity_never_goes_nan(porosity in 0.0f64..0.5, seed in 0u64..10_000) {
        let built = try_fcc(4.0, 6.0, porosity, seed);
        prop_assume!(!matches!(built, Err(mca_lattice::LatticeError::NoLoadPath { .. })));
        let sample = built.unwrap();
        let scene = CompressionScene { velocity_m_s: 20.0, max_strain: 0.4, max_steps: 1000, ramp_time_s: Some(2e-9), ..CompressionScene::default() };
        let r = run_compression(&sample, &Material::zro2(1.0e9), &EngineParams::default(), &scene, &mut NoObserver).unwrap();
        prop_assert!(r.error.is_none(), "{:?}", r.error);
        prop_assert!(r.summary.strength_pa.is_finite());
    }
}
