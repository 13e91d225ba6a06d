//! Two automata against the closed forms of mca-model.md §2–4.

use mca_core::{EngineParams, Material, Simulation, SurfaceRule};

use crate::helpers::custom;

const D: f64 = 1e-6;

fn pair_sim(material: &Material, n: [f64; 3]) -> Simulation {
    let s = custom(vec![[0.0; 3], [D * n[0], D * n[1], D * n[2]]], &[(0, 1)]);
    let params = EngineParams {
        surface_rule: SurfaceRule::Plain,
        ..EngineParams::default()
    };
    Simulation::new(&s, material, &params).unwrap()
}

/// Stretch by δ along n: the strains split equally (ε_ij = ε_ji = δ/(2R), §2) and the pair
/// stress is the equilibrium of σ = G δ/R + D σm with σm = σ/12 (one of 12 slots filled, plain
/// rule): σ = (G δ/R)/(1 − D/12). The predictor's two passes reproduce this to O(D² δ/R).
#[test]
fn normal_stretch_matches_closed_form() {
    let m = Material::zro2(f64::INFINITY);
    let n = [0.6, 0.0, 0.8];
    let mut sim = pair_sim(&m, n);
    let delta = 1e-6 * D;
    {
        let x = &mut sim.state_mut().automata.position;
        for k in 0..3 {
            x[1][k] += delta * n[k];
        }
    }
    sim.step().unwrap();
    let st = sim.state();
    let r = 0.5 * D;
    let g = m.shear_modulus();
    let dm = m.many_body_coefficient();
    let expect = (g * delta / r) / (1.0 - dm / 12.0);
    let sigma = st.pairs.normal_stress[0];
    // tolerance: the passes differ from the equilibrium by D²/144 · δ/(2R) relative (~3e-9)
    assert!(
        (sigma - expect).abs() < 1e-7 * expect,
        "σ = {sigma}, closed form {expect}"
    );
    assert!((st.pairs.strain_first[0] - delta / (2.0 * r)).abs() < 1e-8 * delta / r);
    assert!((st.pairs.strain_second[0] - delta / (2.0 * r)).abs() < 1e-8 * delta / r);
    // force on 0 pulls it towards 1 with S σ; force on 1 is opposite
    let f0 = st.automata.force[0];
    let s0 = st.contact_area0;
    for k in 0..3 {
        assert!((f0[k] - s0 * sigma * n[k]).abs() < 1e-9 * s0 * sigma);
        assert!((st.automata.force[1][k] + f0[k]).abs() < 1e-20);
    }
}

/// ν = 0 makes D = 0: the pair is a plain spring, σ = G δ/R = E δ/d exactly.
#[test]
fn normal_without_many_body_term_is_a_spring() {
    let m = Material {
        young_modulus_pa: 100e9,
        poisson_ratio: 0.0,
        density_kg_m3: 5000.0,
        strength_pa: f64::INFINITY,
    };
    let mut sim = pair_sim(&m, [1.0, 0.0, 0.0]);
    let delta = -2e-6 * D;
    sim.state_mut().automata.position[1][0] += delta;
    sim.step().unwrap();
    let sigma = sim.state().pairs.normal_stress[0];
    let expect = 100e9 * delta / D;
    assert!(
        (sigma - expect).abs() < 1e-9 * expect.abs(),
        "{sigma} vs {expect}"
    );
}

/// A tangential displacement δ of j: τ on i = 2G δ/r along δ (§3, S0 Eq. 13 with γ = Δl/r), and
/// the contact force gives the torque q n × F on both automata.
#[test]
fn shear_matches_closed_form() {
    let m = Material::zro2(f64::INFINITY);
    let mut sim = pair_sim(&m, [1.0, 0.0, 0.0]);
    let delta = 1e-6 * D;
    sim.state_mut().automata.position[1][1] += delta;
    sim.step().unwrap();
    let st = sim.state();
    let g = m.shear_modulus();
    let tau = st.pairs.shear_stress[0];
    let expect = 2.0 * g * delta / D;
    // second-order terms: δ/r = 1e-6
    assert!(
        (tau[1] - expect).abs() < 1e-5 * expect,
        "τ = {tau:?}, closed form {expect}"
    );
    assert!(tau[0].abs() < 1e-5 * expect && tau[2].abs() < 1e-12 * expect);
    // torque on 0: q n × F with q = r/2, F = S τ e_y → + (r/2) S τ e_z; the same on 1
    let s0 = st.contact_area0;
    let tz = 0.5 * D * s0 * expect;
    for a in 0..2 {
        assert!(
            (st.automata.torque[a][2] - tz).abs() < 1e-5 * tz,
            "torque {a}: {:?}",
            st.automata.torque[a]
        );
    }
}

/// Twisting j about n by Δθ: no shear, a moment μ = (G/2) q_ji Δθ (§4) acting on i, −μ on j.
#[test]
fn torsion_moment_matches_closed_form() {
    let m = Material::zro2(f64::INFINITY);
    let mut sim = pair_sim(&m, [0.0, 0.0, 1.0]);
    let dt = sim.dt_s();
    let dtheta = 1e-6;
    sim.state_mut().automata.angular_velocity[1] = [0.0, 0.0, dtheta / dt];
    sim.step().unwrap();
    let st = sim.state();
    let g = m.shear_modulus();
    let mu = st.pairs.moment[0];
    let expect = 0.5 * g * 0.5 * D * dtheta;
    assert!(
        (mu[2] - expect).abs() < 1e-9 * expect,
        "μ = {mu:?} vs {expect}"
    );
    assert!(helpers_norm(st.pairs.shear_stress[0]) < 1e-9 * g * dtheta);
    let s0 = st.contact_area0;
    assert!((st.automata.torque[0][2] - s0 * expect).abs() < 1e-9 * s0 * expect);
    assert!((st.automata.torque[1][2] + s0 * expect).abs() < 1e-9 * s0 * expect);
}

/// Bending j about an axis ⊥ n: the contact point of j moves, τ = 2G (−q_ji Δθ × n)/r.
#[test]
fn bending_rotation_shears_the_contact() {
    let m = Material::zro2(f64::INFINITY);
    let mut sim = pair_sim(&m, [1.0, 0.0, 0.0]);
    let dt = sim.dt_s();
    let dtheta = 1e-6;
    sim.state_mut().automata.angular_velocity[1] = [0.0, 0.0, dtheta / dt];
    sim.step().unwrap();
    let st = sim.state();
    let g = m.shear_modulus();
    // −q Δθ e_z × e_x = −q Δθ e_y; τ = 2G/r · that, q = r/2 → −G Δθ e_y
    let tau = st.pairs.shear_stress[0];
    assert!(
        (tau[1] + g * dtheta).abs() < 1e-9 * g * dtheta,
        "τ = {tau:?}"
    );
    let mu = st.pairs.moment[0];
    assert!((mu[2] - 0.25 * g * D * dtheta).abs() < 1e-9 * g * D * dtheta);
}

fn helpers_norm(v: [f64; 3]) -> f64 {
    crate::helpers::norm(v)
}
