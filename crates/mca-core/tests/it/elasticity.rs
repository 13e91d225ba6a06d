//! Dense elasticity and objectivity.

use mca_core::{EngineParams, InteractionModel, Simulation, State, SurfaceRule};

use crate::helpers::{fcc, zro2_elastic};

fn interior(state: &State, sample: &mca_lattice::Sample, depth: i32) -> Vec<usize> {
    let e = sample.extent;
    (0..state.n_automata())
        .filter(|&a| {
            let l = sample.lattice_coordinates(a);
            (0..3).all(|k| l[k] >= depth && l[k] <= e[k] - 1 - depth)
        })
        .collect()
}

fn hooke(m: &mca_core::Material, eps: [[f64; 3]; 3]) -> [f64; 6] {
    let (g, l) = (m.shear_modulus(), m.lame_lambda());
    let tr = eps[0][0] + eps[1][1] + eps[2][2];
    [
        2.0 * g * eps[0][0] + l * tr,
        2.0 * g * eps[1][1] + l * tr,
        2.0 * g * eps[2][2] + l * tr,
        2.0 * g * eps[1][2],
        2.0 * g * eps[0][2],
        2.0 * g * eps[0][1],
    ]
}

/// A homogeneous strain imposed on a solid fcc block returns σ = 2Gε + λ tr(ε) I in every
/// automaton at least three lattice units from the faces (the two-pass predictor is exact for a
/// homogeneous strain of a full neighbourhood, and the final increment of an automaton reads its
/// neighbours' trial means, which read their neighbours' pass-1 estimates: three shells). Tolerance 1e-5 of |σ|: the response is
/// linearised, so the error is O(|ε|) = 1e-6.
#[test]
fn homogeneous_strain_gives_isotropic_hooke() {
    let m = zro2_elastic();
    let sample = fcc(8.0, 8.0, 0.0, 1);
    let eps = [
        [0.7e-6, 0.3e-6, -0.2e-6],
        [0.3e-6, -0.5e-6, 0.4e-6],
        [-0.2e-6, 0.4e-6, 0.9e-6],
    ];
    for rule in [SurfaceRule::Plain, SurfaceRule::FaceArea] {
        let mut sim = Simulation::new(
            &sample,
            &m,
            &EngineParams {
                model: InteractionModel {
                    surface_rule: rule,
                    ..InteractionModel::default()
                },
                ..EngineParams::default()
            },
        )
        .unwrap();
        for x in sim.state_mut().automata.position.iter_mut() {
            let x0 = *x;
            for a in 0..3 {
                x[a] = x0[a] + (0..3).map(|b| eps[a][b] * x0[b]).sum::<f64>();
            }
        }
        sim.step().unwrap();
        let expect = hooke(&m, eps);
        let scale = expect.iter().map(|s| s.abs()).fold(0.0, f64::max);
        let inner = interior(sim.state(), &sample, 3);
        assert!(inner.len() > 50, "{}", inner.len());
        for &a in &inner {
            let s = sim.state().automata.stress[a];
            for k in 0..6 {
                assert!(
                    (s[k] - expect[k]).abs() < 1e-5 * scale,
                    "{rule:?} automaton {a} component {k}: {} vs {}",
                    s[k],
                    expect[k]
                );
            }
        }
    }
}

fn rot(axis: [f64; 3], ang: f64) -> [[f64; 3]; 3] {
    let (c, s) = (ang.cos(), ang.sin());
    let [x, y, z] = axis;
    [
        [
            c + x * x * (1.0 - c),
            x * y * (1.0 - c) - z * s,
            x * z * (1.0 - c) + y * s,
        ],
        [
            y * x * (1.0 - c) + z * s,
            c + y * y * (1.0 - c),
            y * z * (1.0 - c) - x * s,
        ],
        [
            z * x * (1.0 - c) - y * s,
            z * y * (1.0 - c) + x * s,
            c + z * z * (1.0 - c),
        ],
    ]
}

fn full(s: [f64; 6]) -> [[f64; 3]; 3] {
    [[s[0], s[5], s[4]], [s[5], s[1], s[3]], [s[4], s[3], s[2]]]
}

/// A pre-stressed block rotated rigidly by 0.5 rad (in 2000 steps, the automata spinning with
/// it) keeps every automaton's stress as Q σ Q^T: the shear and moment histories rotate with the
/// pair. Tolerance 2e-3 of max |σ|: the pair rotation uses n^n × n^(n+1) = sin of the step angle,
/// a second-order error of (2.5e-4 rad)² per step accumulated over 2000 steps plus the
/// linearisation, ~1e-4 relative.
#[test]
fn rigid_rotation_keeps_stress_objective() {
    let m = zro2_elastic();
    let sample = fcc(4.0, 5.0, 0.0, 1);
    let mut sim = Simulation::new(&sample, &m, &EngineParams::default()).unwrap();
    let n = sim.state().n_automata();
    // kinematic driving: huge mass and inertia keep the imposed positions and spins
    sim.state_mut().automata.mass = 1e30;
    sim.state_mut().automata.inertia = 1e30;
    let x0 = sample.positions.clone();
    let eps = [[1e-4, 2e-5, 0.0], [2e-5, -5e-5, 3e-5], [0.0, 3e-5, 2e-4]];
    let strained: Vec<[f64; 3]> = x0
        .iter()
        .map(|x| [0, 1, 2].map(|a| x[a] + (0..3).map(|b| eps[a][b] * x[b]).sum::<f64>()))
        .collect();
    let ramp = 20;
    for k in 1..=ramp {
        let f = k as f64 / ramp as f64;
        for i in 0..n {
            sim.state_mut().automata.position[i] =
                [0, 1, 2].map(|a| x0[i][a] + f * (strained[i][a] - x0[i][a]));
        }
        sim.step().unwrap();
    }
    // a few more steps at rest so that the state settles (no motion: all stresses constant)
    for _ in 0..5 {
        sim.step().unwrap();
    }
    let before: Vec<[f64; 6]> = sim.state().automata.stress.clone();
    let axis = [0.36, 0.48, 0.8];
    let angle = 0.5;
    let steps = 2000;
    let dt = sim.dt_s();
    for i in 0..n {
        sim.state_mut().automata.angular_velocity[i] =
            axis.map(|c| c * angle / (steps as f64 * dt));
    }
    let centre = [0, 1, 2].map(|a| strained.iter().map(|x| x[a]).sum::<f64>() / n as f64);
    for k in 1..=steps {
        let q = rot(axis, angle * k as f64 / steps as f64);
        for i in 0..n {
            let y = [0, 1, 2].map(|a| strained[i][a] - centre[a]);
            sim.state_mut().automata.position[i] =
                [0, 1, 2].map(|a| centre[a] + (0..3).map(|b| q[a][b] * y[b]).sum::<f64>());
        }
        sim.step().unwrap();
    }
    let q = rot(axis, angle);
    let scale = before
        .iter()
        .flat_map(|s| s.iter())
        .map(|v| v.abs())
        .fold(0.0, f64::max);
    for i in 0..n {
        let s = full(before[i]);
        let after = full(sim.state().automata.stress[i]);
        for a in 0..3 {
            for b in 0..3 {
                let mut e = 0.0;
                for c in 0..3 {
                    for d in 0..3 {
                        e += q[a][c] * s[c][d] * q[b][d];
                    }
                }
                assert!(
                    (after[a][b] - e).abs() < 2e-3 * scale,
                    "automaton {i} ({a},{b}): {} vs {e}",
                    after[a][b]
                );
            }
        }
    }
}
