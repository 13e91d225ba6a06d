//! Two automata against the closed forms of docs/model.md (normal, shear and rotation laws).

use mca_core::{
    EngineParams, InteractionModel, Material, RotationLawKind, Simulation, SurfaceRule,
};

use crate::helpers::custom;

const D: f64 = 1e-6;

fn pair_sim(material: &Material, n: [f64; 3]) -> Simulation {
    let s = custom(vec![[0.0; 3], [D * n[0], D * n[1], D * n[2]]], &[(0, 1)]);
    let params = EngineParams {
        model: InteractionModel {
            surface_rule: SurfaceRule::Plain,
            ..InteractionModel::default()
        },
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

/// The two materials the rotation-law tests use: ZrO2 and a stiffer, less compressible one, so
/// that the law's coefficient is checked at two shear moduli.
fn two_materials() -> [Material; 2] {
    [
        Material::zro2(f64::INFINITY),
        Material {
            young_modulus_pa: 210e9,
            poisson_ratio: 0.22,
            density_kg_m3: 3200.0,
            strength_pa: f64::INFINITY,
        },
    ]
}

/// The specific stiffness of each law for one material, written from the formulas of
/// docs/model.md (not from the engine): Eq. 14 read as G_i + G_j = 2G, the reference code's
/// harmonic mean G_iG_j/(G_i + G_j) = G/2.
fn expected_rotation_stiffness(kind: RotationLawKind, g: f64) -> f64 {
    match kind {
        RotationLawKind::PaperEq14 => g + g,
        RotationLawKind::HarmonicMean => g * g / (g + g),
    }
}

fn pair_sim_with(material: &Material, n: [f64; 3], kind: RotationLawKind) -> Simulation {
    let s = custom(vec![[0.0; 3], [D * n[0], D * n[1], D * n[2]]], &[(0, 1)]);
    let params = EngineParams {
        model: InteractionModel {
            surface_rule: SurfaceRule::Plain,
            rotation_law: kind,
            ..InteractionModel::default()
        },
        ..EngineParams::default()
    };
    Simulation::new(&s, material, &params).unwrap()
}

/// Twisting j about n by Δθ: no shear, a moment μ = k q̄ Δθ (q̄ = r/2) acting on i, −μ on j,
/// with k = 2G (Eq. 14) or G/2 (harmonic mean), for two materials.
#[test]
fn torsion_moment_matches_closed_form() {
    for kind in RotationLawKind::ALL {
        for m in two_materials() {
            let mut sim = pair_sim_with(&m, [0.0, 0.0, 1.0], kind);
            let dt = sim.dt_s();
            let dtheta = 1e-6;
            sim.state_mut().automata.angular_velocity[1] = [0.0, 0.0, dtheta / dt];
            sim.step().unwrap();
            let st = sim.state();
            let g = m.shear_modulus();
            let mu = st.pairs.moment[0];
            let expect = expected_rotation_stiffness(kind, g) * 0.5 * D * dtheta;
            // tolerance: Δθ = ω dt is exact up to the rounding of dtheta/dt·dt (1e-16)
            assert!(
                (mu[2] - expect).abs() < 1e-9 * expect,
                "{}: μ = {mu:?} vs {expect}",
                kind.name()
            );
            assert!(helpers_norm(st.pairs.shear_stress[0]) < 1e-9 * g * dtheta);
            let s0 = st.contact_area0;
            assert!((st.automata.torque[0][2] - s0 * expect).abs() < 1e-9 * s0 * expect);
            assert!((st.automata.torque[1][2] + s0 * expect).abs() < 1e-9 * s0 * expect);
        }
    }
}

/// Eq. 14's law is four times the harmonic mean's for one material, whatever G: the factor the
/// porous moduli respond to (docs/model.md).
#[test]
fn paper_rotation_law_is_four_times_the_harmonic_mean() {
    for m in two_materials() {
        let mut moments = Vec::new();
        for kind in [RotationLawKind::PaperEq14, RotationLawKind::HarmonicMean] {
            let mut sim = pair_sim_with(&m, [0.6, 0.8, 0.0], kind);
            let dt = sim.dt_s();
            sim.state_mut().automata.angular_velocity[0] = [0.0, 0.0, -1e-6 / dt];
            sim.step().unwrap();
            moments.push(sim.state().pairs.moment[0][2]);
        }
        assert!(
            (moments[0] - 4.0 * moments[1]).abs() < 1e-9 * moments[0].abs(),
            "{moments:?}"
        );
    }
}

/// The law's coefficient between two different materials: G_i + G_j and G_iG_j/(G_i + G_j).
#[test]
fn rotation_stiffness_of_two_different_materials() {
    let [a, b] = two_materials();
    let (g_i, g_j) = (a.shear_modulus(), b.shear_modulus());
    let sum = RotationLawKind::PaperEq14.pair_stiffness(g_i, g_j);
    let harmonic = RotationLawKind::HarmonicMean.pair_stiffness(g_i, g_j);
    assert!((sum - (g_i + g_j)).abs() < 1e-12 * sum);
    // 1/k = 1/G_i + 1/G_j: two rotational springs in series
    assert!((1.0 / harmonic - (1.0 / g_i + 1.0 / g_j)).abs() < 1e-12 / harmonic);
    // symmetric in i and j
    assert_eq!(sum, RotationLawKind::PaperEq14.pair_stiffness(g_j, g_i));
    assert_eq!(
        harmonic,
        RotationLawKind::HarmonicMean.pair_stiffness(g_j, g_i)
    );
}

/// Bending j about an axis ⊥ n: the contact point of j moves, τ = 2G (−q_ji Δθ × n)/r, and the
/// moment is the law's k q̄ Δθ.
#[test]
fn bending_rotation_shears_the_contact() {
    for kind in RotationLawKind::ALL {
        let m = Material::zro2(f64::INFINITY);
        let mut sim = pair_sim_with(&m, [1.0, 0.0, 0.0], kind);
        let dt = sim.dt_s();
        let dtheta = 1e-6;
        sim.state_mut().automata.angular_velocity[1] = [0.0, 0.0, dtheta / dt];
        sim.step().unwrap();
        let st = sim.state();
        let g = m.shear_modulus();
        // −q Δθ e_z × e_x = −q Δθ e_y; τ = 2G/r · that, q = r/2 → −G Δθ e_y (no law dependence)
        let tau = st.pairs.shear_stress[0];
        assert!(
            (tau[1] + g * dtheta).abs() < 1e-9 * g * dtheta,
            "τ = {tau:?}"
        );
        let mu = st.pairs.moment[0];
        let expect = expected_rotation_stiffness(kind, g) * 0.5 * D * dtheta;
        assert!(
            (mu[2] - expect).abs() < 1e-9 * expect,
            "{}: μ = {mu:?}",
            kind.name()
        );
    }
}

fn helpers_norm(v: [f64; 3]) -> f64 {
    crate::helpers::norm(v)
}
