//! The vector kernels of the static solvers: a dot product, y += a x, p = z + β p and the mask
//! of the fixed degrees of freedom. Each runs over fixed chunks of [`CHUNK`] entries, and the
//! dot product adds its per-chunk partial sums in order, so the results are bit-identical for
//! any thread count.

use rayon::prelude::*;

use super::CHUNK;

/// Deterministic parallel dot product: partial sums over fixed chunks, added in order.
pub(super) fn pdot(a: &[f64], b: &[f64]) -> f64 {
    a.par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// y += a x.
pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(yc, xc)| {
            for (yi, xi) in yc.iter_mut().zip(xc) {
                *yi += a * xi;
            }
        });
}

/// p = z + β p.
pub(super) fn xpby(z: &[f64], beta: f64, p: &mut [f64]) {
    p.par_chunks_mut(CHUNK)
        .zip(z.par_chunks(CHUNK))
        .for_each(|(pc, zc)| {
            for (pi, zi) in pc.iter_mut().zip(zc) {
                *pi = zi + beta * *pi;
            }
        });
}

/// Zeroes the entries of `v` at the fixed degrees of freedom (`fixed[dof]`).
pub(super) fn mask(fixed: &[bool], v: &mut [f64]) {
    v.par_chunks_mut(6 * CHUNK)
        .zip(fixed.par_chunks(6 * CHUNK))
        .for_each(|(vc, fc)| {
            for (vi, &f) in vc.iter_mut().zip(fc) {
                if f {
                    *vi = 0.0;
                }
            }
        });
}
