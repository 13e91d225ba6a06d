//! Samples and set-ups shared by the tests.

use mca_core::{Material, Simulation};
use mca_lattice::{BrickSpec, Packing, PairList, PoreSpec, Sample};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn fcc(base: f64, height: f64, porosity: f64, seed: u64) -> Sample {
    try_fcc(base, height, porosity, seed).unwrap()
}

/// [`fcc`] without the unwrap: sample building refuses, e.g., a porous brick without a solid
/// path between its loading layers (`LatticeError::NoLoadPath`).
pub fn try_fcc(
    base: f64,
    height: f64,
    porosity: f64,
    seed: u64,
) -> Result<Sample, mca_lattice::LatticeError> {
    let brick = BrickSpec {
        packing: Packing::Fcc,
        diameter_m: 1e-6,
        base,
        height,
    };
    Sample::build(
        brick,
        PoreSpec {
            porosity,
            seed,
            ..PoreSpec::default()
        },
    )
}

/// A sample of arbitrary automata and pairs (for the two-automata closed forms): built from a
/// real brick, then overwritten.
pub fn custom(positions: Vec<[f64; 3]>, edges: &[(u32, u32)]) -> Sample {
    let mut s = fcc(2.0, 2.0, 0.0, 1);
    s.pairs = PairList::from_sorted_edges(positions.len(), edges).expect("sorted edges");
    s.positions = positions;
    s.bottom.clear();
    s.top.clear();
    s
}

pub fn zro2_elastic() -> Material {
    Material::zro2(f64::INFINITY)
}

/// Random velocities (rms `v_rms` per component) and angular velocities with zero net linear momentum.
pub fn randomise(sim: &mut Simulation, v_rms: f64, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = &mut sim.state_mut().automata;
    let n = a.position.len();
    let mut mean = [0.0; 3];
    for i in 0..n {
        for k in 0..3 {
            let x: f64 = rng.random_range(-1.0..1.0) * v_rms * 3f64.sqrt();
            a.velocity[i][k] = x;
            mean[k] += x / n as f64;
            a.angular_velocity[i][k] = rng.random_range(-1.0..1.0) * v_rms * 3f64.sqrt() / 0.5e-6;
        }
    }
    for i in 0..n {
        for k in 0..3 {
            a.velocity[i][k] -= mean[k];
        }
    }
}

pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
