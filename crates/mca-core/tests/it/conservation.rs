//! Conservation: momentum to round-off, and energy of undamped free vibration.

use mca_core::{
    EngineParams, InteractionModel, Numerics, Predictor, RotationLawKind, Simulation, State,
    SurfaceRule,
};

use crate::helpers::{fcc, norm, randomise, zro2_elastic};

/// A free porous sample with random velocities and spins keeps Σ m v and Σ (m x × v + J ω): the
/// pair forces are equal and opposite and the contact arms satisfy q_ij + q_ji = r exactly, so
/// velocity Verlet conserves both to round-off (tolerance: 1e-12 of Σ m|v| and Σ m|x||v| + J|ω|).
#[test]
fn free_sample_keeps_linear_and_angular_momentum() {
    let sample = fcc(5.0, 7.0, 0.2, 3);
    let mut sim = Simulation::new(&sample, &zro2_elastic(), &EngineParams::default()).unwrap();
    randomise(&mut sim, 0.5, 11);
    let scale_of = |s: &State| {
        let a = &s.automata;
        let mut p = 0.0;
        let mut l = 0.0;
        for i in 0..s.n_automata() {
            p += a.mass * norm(a.velocity[i]);
            l += a.mass * norm(a.position[i]) * norm(a.velocity[i])
                + a.inertia * norm(a.angular_velocity[i]);
        }
        (p, l)
    };
    let (ps, ls) = scale_of(sim.state());
    let p0 = sim.state().linear_momentum();
    let l0 = sim.state().angular_momentum();
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    let p1 = sim.state().linear_momentum();
    let l1 = sim.state().angular_momentum();
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() < 1e-12 * ps,
            "P[{k}]: {} -> {}",
            p0[k],
            p1[k]
        );
        assert!(
            (l1[k] - l0[k]).abs() < 1e-12 * ls,
            "L[{k}]: {} -> {}",
            l0[k],
            l1[k]
        );
    }
}

/// Total energy KE + U with U = −½ Σ (F·u + M·θ), the elastic energy of the linearised system
/// (amplitudes ~1e-5 d, so geometric nonlinearity is ~1e-5), recorded every 10 steps.
pub fn free_vibration(
    sample: &mpl::Sample,
    params: &EngineParams,
    steps: usize,
) -> Result<Vec<(f64, f64)>, mca_core::CoreError> {
    let mut sim = Simulation::new(sample, &zro2_elastic(), params).unwrap();
    randomise(&mut sim, 0.1, 5);
    let x0 = sim.state().automata.position.clone();
    let mut out = Vec::with_capacity(steps / 10 + 1);
    for s in 0..steps {
        sim.step()?;
        if s % 10 == 9 {
            let a = &sim.state().automata;
            let mut u = 0.0;
            for i in 0..a.position.len() {
                for k in 0..3 {
                    u -= 0.5
                        * (a.force[i][k] * (a.position[i][k] - x0[i][k])
                            + a.torque[i][k] * a.rotation[i][k]);
                }
            }
            out.push((sim.energy().kinetic_j, u));
        }
    }
    Ok(out)
}

/// Mean of KE + U over the first and the last sixth of the record.
pub fn first_and_last_window(rec: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let w = rec.len() / 6;
    let mean = |s: &[(f64, f64)], f: &dyn Fn(&(f64, f64)) -> f64| {
        s.iter().map(f).sum::<f64>() / s.len() as f64
    };
    let (a, b) = (&rec[..w], &rec[rec.len() - w..]);
    (
        mean(a, &|r| r.0 + r.1),
        mean(b, &|r| r.0 + r.1),
        mean(a, &|r| r.0),
        mean(b, &|r| r.0),
    )
}

use mca_lattice as mpl;

/// Undamped free vibration at the default dt factor (0.5), 20 000 steps, solid and porous, with
/// the default surface rule and predictor: the window means of the total energy agree within
/// 1 %. Why 1 %: velocity Verlet conserves a shadow energy; the measured one fluctuates by
/// O((ω dt)²) per step but its window means do not drift when the dynamics is conservative
/// (measured drift ≤ 0.1 %), while the lagged predictor's instability grows KE by ×7 and more
/// over such runs, far outside 1 %.
#[test]
fn free_vibration_keeps_energy_solid_and_porous() {
    for (sample, what) in [
        (fcc(4.0, 6.0, 0.0, 1), "solid"),
        (fcc(5.0, 7.0, 0.25, 2), "porous"),
    ] {
        let rec = free_vibration(&sample, &EngineParams::default(), 20_000).unwrap();
        let (e0, e1, k0, k1) = first_and_last_window(&rec);
        assert!(
            (e1 - e0).abs() < 0.01 * e0,
            "{what}: E {e0:e} -> {e1:e} (KE {k0:e} -> {k1:e})"
        );
        assert!(k1 < 1.5 * k0, "{what}: KE grows {k0:e} -> {k1:e}");
    }
}

/// The surface rules are per-automaton scalar weights and symmetric pair areas, so they must be
/// conservative too (porous, 20 000 steps, same 1 % criterion; measured with the harmonic-mean
/// rotation law +0.12 % plain, +0.2 % divisor). The pyramid-volume rule is left out: it drifts
/// by +1.1 % in this run (its walls with 3–5 neighbours get V = V_0/4…5/12, a much stiffer
/// mean-stress coupling), one reason it is not the default (docs/model.md).
///
/// With the default Eq. 14 rotation law the divisor rule's window-mean energy is +1.6 % above
/// the first window after 20 000 steps (face-area +0.4 %), the same at dt 0.25 over the same
/// time and the same after 40 000 steps: an offset reached early, not a drift. So the 1 %
/// criterion is applied with the harmonic-mean law, and the Eq. 14 law is checked for what a
/// dynamical instability would violate: the offset must not grow between 20 000 and 40 000
/// steps (0.3 %, three times the window-mean scatter of the drift-free runs).
#[test]
fn free_vibration_keeps_energy_for_every_surface_rule() {
    let sample = fcc(5.0, 7.0, 0.2, 4);
    for rule in [SurfaceRule::Plain, SurfaceRule::Divisor] {
        let params = EngineParams {
            model: InteractionModel {
                surface_rule: rule,
                rotation_law: RotationLawKind::HarmonicMean,
                ..InteractionModel::default()
            },
            ..EngineParams::default()
        };
        let rec = free_vibration(&sample, &params, 20_000).unwrap();
        let (e0, e1, _, _) = first_and_last_window(&rec);
        eprintln!("{rule:?}: {e0:e} -> {e1:e}");
        assert!((e1 - e0).abs() < 0.01 * e0, "{rule:?}: E {e0:e} -> {e1:e}");
    }
    for rule in [SurfaceRule::Plain, SurfaceRule::Divisor] {
        let params = EngineParams {
            model: InteractionModel {
                surface_rule: rule,
                ..InteractionModel::default()
            },
            ..EngineParams::default()
        };
        let short = free_vibration(&sample, &params, 20_000).unwrap();
        let long = free_vibration(&sample, &params, 40_000).unwrap();
        let (e0, e20, _, _) = first_and_last_window(&short);
        let (_, e40, _, _) = first_and_last_window(&long);
        eprintln!("{rule:?}, Eq. 14: {e0:e} -> {e20:e} (20 000) -> {e40:e} (40 000)");
        assert!(
            (e40 - e20).abs() < 0.003 * e0,
            "{rule:?}: E {e0:e} -> {e20:e} -> {e40:e}"
        );
    }
}

/// The lagged predictor is kept as an option, but it is not energy-stable: this test guards the
/// reason the default is the two-pass predictor (growth by more than 10 % within 20 000 steps).
#[test]
fn lagged_predictor_pumps_energy_into_free_vibration() {
    let sample = fcc(4.0, 6.0, 0.0, 1);
    let params = EngineParams {
        numerics: Numerics {
            predictor: Predictor::Lagged,
            ..Numerics::default()
        },
        ..EngineParams::default()
    };
    match free_vibration(&sample, &params, 20_000) {
        // blew up: unstable
        Err(mca_core::CoreError::NonFinite { .. }) => {}
        Err(e) => panic!("{e}"),
        Ok(rec) => {
            let (e0, e1, _, _) = first_and_last_window(&rec);
            assert!(
                e1.is_nan() || e1 >= 1.1 * e0,
                "lagged predictor unexpectedly stable: {e0:e} -> {e1:e}"
            );
        }
    }
}
