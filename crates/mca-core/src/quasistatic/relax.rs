//! The dynamic-relaxation baseline of the static solve ([`StaticMethod::DynamicRelaxation`]):
//! the real explicit engine ([`Simulation`]) with the top layer moved to the prescribed
//! displacement by a smooth pulse ([`HoldTop`]), then kinetic damping (all velocities zeroed at
//! every kinetic-energy peak) until the residual force, measured against the same ‖b‖ as the
//! CG, is below the tolerance.

use mca_lattice::Sample;

use super::blas::{mask, pdot};
use super::operator::StaticOperator;
use super::{Solution, StaticMethod, StaticParams};
use crate::boundary::uniaxial::{BOTTOM, TOP};
use crate::boundary::{BoundaryCondition, Prescribed};
use crate::error::CoreError;
use crate::material::Material;
use crate::simulation::{EngineParams, InteractionModel, Simulation};

/// The top layer moves down by `delta` over `duration` with v(t) = (δ/T)(1 − cos 2πt/T) (smooth
/// at both ends), then stays; the bottom layer is fixed in z. With T a whole number of steps the
/// engine's midpoint sampling of v integrates to δ exactly (up to round-off).
#[derive(Debug, Clone, Copy)]
struct HoldTop {
    delta: f64,
    duration: f64,
}

impl BoundaryCondition for HoldTop {
    fn name(&self) -> &'static str {
        "static-hold-top"
    }

    fn prescribed(&self, t: f64) -> Prescribed {
        let v = if t < self.duration {
            self.delta / self.duration
                * (1.0 - (2.0 * std::f64::consts::PI * t / self.duration).cos())
        } else {
            0.0
        };
        let mut p = Prescribed::default();
        p.velocity[BOTTOM as usize][2] = Some(0.0);
        p.velocity[TOP as usize][2] = Some(-v);
        p
    }
}

/// The static equilibrium by dynamic relaxation of the explicit engine (see the module doc).
pub(super) fn solve_dynamic_relaxation(
    op: &StaticOperator,
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    fixed: &[bool],
    x_p: &[f64],
    params: &StaticParams,
) -> Result<Solution, CoreError> {
    // the same reference force norm ‖b‖ as the CG
    let mut y = vec![0.0; op.n_dof()];
    op.apply(x_p, &mut y);
    mask(fixed, &mut y);
    let bnorm = pdot(&y, &y).sqrt();
    let elastic = EngineParams {
        model: InteractionModel {
            fracture: crate::fracture::Fracture::None,
            ..engine.model
        },
        ..*engine
    };
    let mut sim = Simulation::new(sample, material, &elastic)?;
    let h = sample.loaded_length_m;
    let dt = sim.dt_s();
    let pulse_steps = ((2.0 * h / material.p_wave_speed()) / dt).ceil().max(1.0) as usize;
    let bc = HoldTop {
        delta: params.strain * h,
        duration: pulse_steps as f64 * dt,
    };
    sim.set_boundary(Box::new(bc), &[&sample.bottom, &sample.top])?;
    let inv_r = 1.0 / op.radius;
    let mut ke_prev = 0.0;
    let mut relative = f64::INFINITY;
    let mut steps = 0usize;
    while steps < params.max_iterations {
        sim.step()?;
        steps += 1;
        if steps <= pulse_steps {
            continue;
        }
        let ke = sim.energy().kinetic_j;
        if ke < ke_prev {
            let a = &mut sim.state_mut().automata;
            a.velocity.fill([0.0; 3]);
            a.angular_velocity.fill([0.0; 3]);
            ke_prev = 0.0;
        } else {
            ke_prev = ke;
        }
        let a = &sim.state().automata;
        let mut r2 = 0.0;
        for i in 0..op.n {
            for k in 0..3 {
                if !fixed[6 * i + k] {
                    r2 += a.force[i][k] * a.force[i][k];
                }
                let m = a.torque[i][k] * inv_r;
                r2 += m * m;
            }
        }
        relative = if bnorm > 0.0 { r2.sqrt() / bnorm } else { 0.0 };
        if relative <= params.tolerance {
            break;
        }
    }
    if relative.is_nan() || relative > params.tolerance {
        return Err(CoreError::NotConverged {
            method: StaticMethod::DynamicRelaxation.name(),
            iterations: steps,
            relative_residual: relative,
            tolerance: params.tolerance,
        });
    }
    let a = &sim.state().automata;
    let displacement = (0..op.n)
        .map(|i| {
            [
                a.position[i][0] - sample.positions[i][0],
                a.position[i][1] - sample.positions[i][1],
                a.position[i][2] - sample.positions[i][2],
            ]
        })
        .collect();
    Ok(Solution {
        top_force: sim.force_z_on(&sample.top),
        displacement,
        rotation: a.rotation.clone(),
        mean_stress: a.mean_stress.clone(),
        iterations: steps,
        relative_residual: relative,
    })
}
