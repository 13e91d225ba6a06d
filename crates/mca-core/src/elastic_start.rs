//! The elastic start of a loading run (docs/model.md "Elastic start"): the explicit state of a
//! sample standing on its quasi-static elastic path, built from the static equilibrium field
//! ([`ElasticField`]) instead of being integrated to from rest.
//!
//! Owns: the map from a field (u, θ, σm) scaled to a strain to every evolving array of the
//! state: positions, rotations, the pair histories (σ_p, ε_ij, ε_ji, τ_p, μ_p, r, n) and the
//! velocities of steady loading. The histories are the laws' own accumulations along the linear
//! path (docs/model.md "Laws"), to first order in the strain: σ_p = (G/R)(r − r⁰) +
//! ½D(σm_i + σm_j), ε_ij = (r − r⁰)/(2R) + D(σm_j − σm_i)/(4G), ε_ji = (r − r⁰)/R − ε_ij,
//! τ_p = (2G/r⁰)[(u_j − u_i) − (r⁰/2)(θ_i + θ_j) × n⁰]⊥n, μ_p = k (r⁰/2)(θ_j − θ_i). Under a
//! steady strain rate the static field grows in proportion to the strain, so the velocities are
//! the field per unit strain times the strain rate: the motion of a sample loaded infinitely
//! slowly, with no free vibration.
//!
//! Knows nothing about the loop that runs the loading or about the solver that found the field.

use crate::law::RotationLaw;
use crate::material::Material;
use crate::quasistatic::ElasticField;
use crate::simulation::EngineParams;
use crate::state::{PairState, State, add, cross, dot, norm, scale, sub};

/// Sets `state` to the point of the elastic path where the field is `field` (at the strain
/// `field.strain`), moving with the velocities `strain_rate_per_field` × the field (the strain
/// rate divided by `field.strain`: under steady loading the field grows in proportion). `x0`
/// are the unloaded positions. Forces, torques and stresses are not touched:
/// [`crate::Simulation::refresh_forces`] recomputes them from the histories.
pub(crate) fn impose(
    state: &mut State,
    x0: &[[f64; 3]],
    field: &ElasticField,
    strain_rate_per_field: f64,
    material: &Material,
    engine: &EngineParams,
) {
    let g = material.shear_modulus();
    let d = material.many_body_coefficient();
    let radius = state.radius;
    let rotation_stiffness = RotationLaw::of(
        material,
        engine.model.rotation_law,
        engine.model.rotation_stiffness_factor,
    )
    .stiffness();
    let a = &mut state.automata;
    for i in 0..x0.len() {
        let (u, th) = (field.displacement[i], field.rotation[i]);
        a.position[i] = add(x0[i], u);
        a.reference_position[i] = a.position[i];
        a.rotation[i] = th;
        a.velocity[i] = scale(u, strain_rate_per_field);
        a.angular_velocity[i] = scale(th, strain_rate_per_field);
    }
    let (x, theta) = (&a.position, &a.rotation);
    let sm = |i: usize| field.mean_stress[i];
    let p = &mut state.pairs;
    for q in 0..p.first.len() {
        let (i, j) = (p.first[q] as usize, p.second[q] as usize);
        let rv0 = sub(x0[j], x0[i]);
        let r0 = norm(rv0);
        let n0 = scale(rv0, 1.0 / r0);
        let rv = sub(x[j], x[i]);
        let r = norm(rv);
        let n = scale(rv, 1.0 / r);
        let dr = r - r0;
        let (sm_i, sm_j) = (sm(i), sm(j));
        p.state[q] = PairState::Bonded;
        p.contact_distance[q] = f64::INFINITY;
        p.distance[q] = r;
        p.normal_stress[q] = g / radius * dr + 0.5 * d * (sm_i + sm_j);
        let e_ij = dr / (2.0 * radius) + d / (4.0 * g) * (sm_j - sm_i);
        p.strain_first[q] = e_ij;
        p.strain_second[q] = dr / radius - e_ij;
        // relative displacement of the contact points, tangential to the current direction
        let du = sub(sub(x[j], x0[j]), sub(x[i], x0[i]));
        let delta = sub(du, scale(cross(add(theta[i], theta[j]), n0), 0.5 * r0));
        let delta_t = sub(delta, scale(n, dot(delta, n)));
        p.shear_stress[q] = scale(delta_t, 2.0 * g / r0);
        p.moment[q] = scale(sub(theta[j], theta[i]), rotation_stiffness * 0.5 * r0);
    }
}
