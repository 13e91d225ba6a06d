//! The inner solve of each operator application: the consistent mean stresses σm from
//! H′ σm = (G/R) P A b, H′ = diag(h) − ½ D P A Pᵀ (docs/model.md, section "Quasi-static
//! path"), by a Jacobi-preconditioned CG from zero, and the tolerances it runs to.
//!
//! Owns: the product with H′ and the inner CG. The operator ([`StaticOperator`]) calls it
//! between its elongation and pair-force passes when D ≠ 0.

use rayon::prelude::*;

use super::CHUNK;
use super::blas::{pdot, xpby};
use super::operator::{StaticOperator, Workspace};

/// Relative tolerance of the inner mean-stress solve in [`StaticOperator::apply`] (keeps the
/// operator linear and symmetric to round-off).
pub(super) const INNER_TOLERANCE: f64 = 1e-13;
/// The CG solve converges the inner solve to this factor × its own tolerance, within
/// [`INNER_TOLERANCE_SOLVE`]: the operator is then linear and symmetric to a hundredth of the
/// outer residual. Factors a decade looser or tighter give the same outer iterations and E_eff
/// (docs/performance.md "Quasi-static solver"); 1e-2 keeps a decade of margin.
pub(super) const INNER_TOLERANCE_FACTOR: f64 = 1e-2;
pub(super) const INNER_TOLERANCE_SOLVE: [f64; 2] = [1e-13, 1e-8];
/// Iteration cap of the inner mean-stress solve.
const INNER_MAX_ITERATIONS: usize = 20_000;

impl StaticOperator {
    /// out = H' y, H' = diag(h) − ½ D P A Pᵀ; returns p·out (`p` = `y`), summed over fixed
    /// chunks in order.
    fn apply_inner(&self, y: &[f64], out: &mut [f64]) -> f64 {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, o)| {
                let mut yq = 0.0;
                for (m, oi) in o.iter_mut().enumerate() {
                    let i = c * CHUNK + m;
                    let std::ops::Range { start: lo, end: hi } = self.adjacency.slots(i);
                    let mut s = 0.0;
                    for (&w, &j) in self.neighbour_weight[lo..hi]
                        .iter()
                        .zip(&self.neighbour[lo..hi])
                    {
                        s += w * (y[i] + y[j as usize]);
                    }
                    *oi = self.h[i] * y[i] - self.half_d * s;
                    yq += y[i] * *oi;
                }
                yq
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum()
    }

    /// Jacobi-preconditioned CG for H' σm = rhs, from zero; three fused passes per iteration.
    pub(super) fn solve_mean_stress(&self, ws: &mut Workspace) {
        let ws_tolerance = ws.inner_tolerance;
        let Workspace {
            mean_stress: x,
            rhs,
            r,
            z,
            p,
            q,
            ..
        } = ws;
        x.fill(0.0);
        r.copy_from_slice(rhs);
        let bnorm = pdot(rhs, rhs).sqrt();
        if bnorm == 0.0 {
            return;
        }
        let diag = &self.inner_diag;
        z.iter_mut()
            .zip(r.iter().zip(diag))
            .for_each(|(zi, (ri, di))| *zi = ri / di);
        p.copy_from_slice(z);
        let mut rz = pdot(r, z);
        let mut iterations = 0;
        for _ in 0..INNER_MAX_ITERATIONS {
            iterations += 1;
            let alpha = rz / self.apply_inner(p, q);
            // x += α p, r −= α q, z = r / diag, with r·r and r·z
            let (p_, q_) = (&*p, &*q);
            let sums: Vec<[f64; 2]> = (
                x.par_chunks_mut(CHUNK),
                r.par_chunks_mut(CHUNK),
                z.par_chunks_mut(CHUNK),
            )
                .into_par_iter()
                .enumerate()
                .map(|(c, (xc, rc, zc))| {
                    let mut acc = [0.0; 2];
                    for m in 0..xc.len() {
                        let i = c * CHUNK + m;
                        xc[m] += alpha * p_[i];
                        rc[m] -= alpha * q_[i];
                        zc[m] = rc[m] / diag[i];
                        acc[0] += rc[m] * rc[m];
                        acc[1] += rc[m] * zc[m];
                    }
                    acc
                })
                .collect();
            let (rr, rz_new) = sums
                .iter()
                .fold((0.0, 0.0), |(a, b), s| (a + s[0], b + s[1]));
            if rr.sqrt() <= ws_tolerance * bnorm {
                break;
            }
            let beta = rz_new / rz;
            rz = rz_new;
            xpby(z, beta, p);
        }
        ws.inner_iterations += iterations;
    }
}
