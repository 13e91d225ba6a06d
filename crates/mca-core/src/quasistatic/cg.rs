//! The preconditioned conjugate-gradient solve of the static equilibrium (docs/model.md,
//! section "Quasi-static path"): the Galerkin-best affine start, the CG iteration with the
//! block-Jacobi (`precond`) and coarse (`coarse`) preconditioners, the rigid-mode projection,
//! the restarts from the true residual, and the stall and convergence checks.

use faer::dyn_stack::{MemBuffer, StackReq};
use faer::{Mat, Par};
use mca_lattice::Sample;
use rayon::prelude::*;

use super::blas::{axpy, mask, pdot, xpby};
use super::coarse::Coarse;
use super::mean_stress::{INNER_TOLERANCE_FACTOR, INNER_TOLERANCE_SOLVE};
use super::operator::{StaticOperator, Workspace};
use super::precond::{project, rigid_modes};
use super::{CHUNK, Solution, StaticMethod, StaticParams};
use crate::error::CoreError;

/// The outer CG gives up as [`CoreError::Stalled`] when its residual has not halved in this many
/// iterations. Converging solves halve it every few iterations, even block-Jacobi CG on large
/// porous bricks; a singular operator (free rotations with rotation_stiffness_factor = 0)
/// plateaus for ever, and would otherwise run the whole `max_iterations` before saying so
/// (docs/model.md "Quasi-static path", paragraph "Singular stiffness").
const STALL_WINDOW: usize = 2_000;

/// The Galerkin-best combination of two affine fields (uniform axial strain with the prescribed
/// top displacement, uniform lateral expansion) as the CG start: (x₀, r₀ = b − K x₀).
fn initial_guess(
    op: &StaticOperator,
    sample: &Sample,
    fixed: &[bool],
    x_p: &[f64],
    b: &[f64],
    ws: &mut Workspace,
) -> (Vec<f64>, Vec<f64>) {
    let nd = op.n_dof();
    let delta = -x_p.iter().fold(0.0f64, |a, &v| a.min(v));
    let h = sample.loaded_length_m;
    let z0 = sample
        .bottom
        .iter()
        .map(|&a| sample.positions[a as usize][2])
        .fold(f64::INFINITY, f64::min);
    let n = op.n;
    let c = [0, 1].map(|k| sample.positions.iter().map(|p| p[k]).sum::<f64>() / n as f64);
    let mut v = [vec![0.0; nd], vec![0.0; nd]];
    for (i, p) in sample.positions.iter().enumerate() {
        v[0][6 * i + 2] = -delta * (p[2] - z0) / h;
        v[1][6 * i] = delta * (p[0] - c[0]) / h;
        v[1][6 * i + 1] = delta * (p[1] - c[1]) / h;
    }
    for vk in v.iter_mut() {
        mask(fixed, vk);
    }
    let mut kv = [vec![0.0; nd], vec![0.0; nd]];
    for k in 0..2 {
        op.apply_with(&v[k], &mut kv[k], ws);
        mask(fixed, &mut kv[k]);
    }
    let m = [
        [pdot(&v[0], &kv[0]), pdot(&v[0], &kv[1])],
        [pdot(&v[1], &kv[0]), pdot(&v[1], &kv[1])],
    ];
    let m01 = 0.5 * (m[0][1] + m[1][0]);
    let f = [pdot(&v[0], b), pdot(&v[1], b)];
    let det = m[0][0] * m[1][1] - m01 * m01;
    let mut x = vec![0.0; nd];
    let mut r = b.to_vec();
    if delta > 0.0 && det > 0.0 && det.is_finite() {
        let alpha = [
            (f[0] * m[1][1] - m01 * f[1]) / det,
            (m[0][0] * f[1] - m01 * f[0]) / det,
        ];
        for k in 0..2 {
            axpy(alpha[k], &v[k], &mut x);
            axpy(-alpha[k], &kv[k], &mut r);
        }
    }
    (x, r)
}

/// The CG solve of [`StaticMethod::Cg`] and [`StaticMethod::CgBlockJacobi`].
///
/// Solves K x = b on the free degrees of freedom for b = `load` − K `x_p` (`load`: given
/// generalised forces (F, M/R) per automaton, None for none), x = `x_p` on the fixed ones.
pub(super) fn solve_cg(
    op: &StaticOperator,
    sample: &Sample,
    fixed: &[bool],
    x_p: &[f64],
    load: Option<&[f64]>,
    params: &StaticParams,
) -> Result<Solution, CoreError> {
    let nd = op.n_dof();
    let mut ws = op.workspace();
    ws.inner_tolerance = (INNER_TOLERANCE_FACTOR * params.tolerance)
        .clamp(INNER_TOLERANCE_SOLVE[0], INNER_TOLERANCE_SOLVE[1]);

    let modes = rigid_modes(sample, op.radius);
    let blocks = op.block_jacobi(fixed);
    // a given load keeps only its part orthogonal to the rigid modes, which the stiffness cannot
    // balance (the internal forces of a deformed state balance about its deformed shape, so
    // their rotation component about the reference shape is of the order of the strain)
    let load = load.map(|l| {
        let mut l = l.to_vec();
        mask(fixed, &mut l);
        project(&modes, &mut l);
        mask(fixed, &mut l);
        l
    });
    let load = load.as_deref();

    let positions = &sample.positions;
    let coarse = match params.method {
        StaticMethod::Cg => Coarse::new(
            op,
            positions,
            fixed,
            params.aggregate_d * sample.brick.diameter_m,
        ),
        _ => None,
    };
    let mut g = Mat::<f64>::zeros(coarse.as_ref().map_or(0, |c| c.dim), 1);
    let mut buf = MemBuffer::new(coarse.as_ref().map_or(StackReq::EMPTY, |c| {
        c.symbolic.as_ref().map_or(StackReq::EMPTY, |s| {
            s.solve_in_place_scratch::<f64>(1, Par::Seq)
        })
    }));

    let mut precondition = |r: &[f64], z: &mut [f64]| {
        z.par_chunks_mut(6 * CHUNK).enumerate().for_each(|(c, zc)| {
            for (m, zi) in zc.chunks_mut(6).enumerate() {
                let i = c * CHUNK + m;
                let b = &blocks[i];
                for row in 0..6 {
                    let mut s = 0.0;
                    for col in 0..6 {
                        s += b[6 * row + col] * r[6 * i + col];
                    }
                    zi[row] = s;
                }
            }
        });
        if let Some(coarse) = &coarse {
            coarse.correct(positions, fixed, r, z, &mut g, &mut buf);
        }
        mask(fixed, z);
        project(&modes, z);
        mask(fixed, z);
    };
    // b = −K x_p on the free dofs
    let mut y = vec![0.0; nd];
    op.apply_with(x_p, &mut y, &mut ws);
    let mut b: Vec<f64> = y.iter().map(|v| -v).collect();
    if let Some(load) = load {
        axpy(1.0, load, &mut b);
    }
    mask(fixed, &mut b);
    let bnorm = pdot(&b, &b).sqrt();
    let (mut x, mut r) = initial_guess(op, sample, fixed, x_p, &b, &mut ws);
    let (mut z, mut p, mut q) = (vec![0.0; nd], vec![0.0; nd], vec![0.0; nd]);
    let mut iterations = 0usize;
    let mut relative = 1.0;
    // stagnation: the best recurrence residual so far and the iteration that halved it
    let (mut best_residual, mut best_at, mut stalled) = (f64::INFINITY, 0usize, false);
    if bnorm > 0.0 {
        // restarted from the true residual when the recurrence converged but the truth did not
        'outer: loop {
            precondition(&r, &mut z);
            p.copy_from_slice(&z);
            let mut rz = pdot(&r, &z);
            loop {
                if iterations >= params.max_iterations {
                    break 'outer;
                }
                iterations += 1;
                op.apply_with(&p, &mut q, &mut ws);
                mask(fixed, &mut q);
                let pq = pdot(&p, &q);
                if pq <= 0.0 || !pq.is_finite() {
                    break 'outer;
                }
                let alpha = rz / pq;
                axpy(alpha, &p, &mut x);
                axpy(-alpha, &q, &mut r);
                let residual = pdot(&r, &r).sqrt();
                if residual <= params.tolerance * bnorm {
                    break;
                }
                if residual < 0.5 * best_residual {
                    (best_residual, best_at) = (residual, iterations);
                } else if iterations - best_at >= STALL_WINDOW {
                    stalled = true;
                    break 'outer;
                }
                precondition(&r, &mut z);
                let rz_new = pdot(&r, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                xpby(&z, beta, &mut p);
            }
            // the true residual
            let full: Vec<f64> = x.iter().zip(x_p).map(|(a, b)| a + b).collect();
            op.apply_with(&full, &mut y, &mut ws);
            r.iter_mut().zip(&y).for_each(|(ri, yi)| *ri = -yi);
            if let Some(load) = load {
                axpy(1.0, load, &mut r);
            }
            mask(fixed, &mut r);
            relative = pdot(&r, &r).sqrt() / bnorm;
            if relative <= params.tolerance {
                break;
            }
        }
    } else {
        relative = 0.0;
    }
    let full: Vec<f64> = x.iter().zip(x_p).map(|(a, b)| a + b).collect();
    op.apply_with(&full, &mut y, &mut ws);
    if bnorm > 0.0 {
        let mut rr: Vec<f64> = y.iter().map(|v| -v).collect();
        if let Some(load) = load {
            axpy(1.0, load, &mut rr);
        }
        mask(fixed, &mut rr);
        relative = pdot(&rr, &rr).sqrt() / bnorm;
    }
    if stalled && (relative.is_nan() || relative > params.tolerance) {
        return Err(CoreError::Stalled {
            method: params.method.name(),
            iterations,
            window: STALL_WINDOW,
            relative_residual: relative,
            tolerance: params.tolerance,
        });
    }
    if relative.is_nan() || relative > params.tolerance {
        return Err(CoreError::NotConverged {
            method: params.method.name(),
            iterations,
            relative_residual: relative,
            tolerance: params.tolerance,
        });
    }
    let top_force = sample.top.iter().map(|&a| -y[6 * a as usize + 2]).sum();
    let inv_r = 1.0 / op.radius;
    let displacement = (0..op.n)
        .map(|i| [full[6 * i], full[6 * i + 1], full[6 * i + 2]])
        .collect();
    let rotation = (0..op.n)
        .map(|i| {
            [
                full[6 * i + 3] * inv_r,
                full[6 * i + 4] * inv_r,
                full[6 * i + 5] * inv_r,
            ]
        })
        .collect();
    // the mean stresses of the last application, the one at the solution
    let mean_stress = if op.half_d != 0.0 {
        ws.mean_stress.clone()
    } else {
        vec![0.0; op.n]
    };
    Ok(Solution {
        top_force,
        displacement,
        rotation,
        mean_stress,
        iterations,
        relative_residual: relative,
    })
}
