//! The one-level parts of the CG preconditioner (docs/model.md, section "Quasi-static path"):
//! the 6×6 block Jacobi of the local (D = 0) stiffness, which removes the scale of one automaton
//! (the stiff rotations), and the global rigid modes (x, y translation, rotation about z) that
//! span the operator's null space in the free degrees of freedom, with the projection that
//! removes them from a preconditioned residual. The coarse level is in `coarse`.

use mca_lattice::Sample;
use nalgebra::Matrix6;
use rayon::prelude::*;

use super::blas::{axpy, pdot};
use super::operator::StaticOperator;
use crate::state::{add, cross, dot, scale, sub};

impl StaticOperator {
    /// The 6×6 block-Jacobi preconditioner of the local (D = 0) stiffness, with the fixed
    /// degrees of freedom (`fixed[dof]`) decoupled, as row-major inverses.
    pub(super) fn block_jacobi(&self, fixed: &[bool]) -> Vec<[f64; 36]> {
        (0..self.n)
            .into_par_iter()
            .map(|i| {
                let mut k = Matrix6::<f64>::zeros();
                for col in 0..6 {
                    let mut e = [0.0; 6];
                    e[col] = 1.0;
                    let ui = [e[0], e[1], e[2]];
                    let wi = [e[3], e[4], e[5]];
                    let mut f = [0.0; 3];
                    let mut t = [0.0; 3];
                    for q in self.adjacency.pairs_of(i) {
                        let n = self.normal[q];
                        let is_first = self.first[q] as usize == i;
                        // only automaton i is displaced
                        let du = if is_first { scale(ui, -1.0) } else { ui };
                        let s = self.g_over_r * dot(n, du);
                        let (w_first, w_second) = if is_first {
                            (wi, [0.0; 3])
                        } else {
                            ([0.0; 3], wi)
                        };
                        let pf = self.pair_force(q, s, du, w_first, w_second);
                        let fp = [pf[0], pf[1], pf[2]];
                        let sm = [pf[3], pf[4], pf[5]];
                        if is_first {
                            f = add(f, fp);
                            t = add(t, sm);
                        } else {
                            f = sub(f, fp);
                            t = sub(t, sm);
                        }
                        t = add(t, scale(cross(n, fp), self.half_r[q]));
                    }
                    for r in 0..3 {
                        k[(r, col)] = -f[r];
                        k[(3 + r, col)] = -t[r] / self.radius;
                    }
                }
                for d in 0..6 {
                    if fixed[6 * i + d] {
                        for o in 0..6 {
                            k[(d, o)] = 0.0;
                            k[(o, d)] = 0.0;
                        }
                        k[(d, d)] = 1.0;
                    }
                }
                let k = 0.5 * (k + k.transpose());
                let inv = k.try_inverse().unwrap_or_else(|| {
                    // an isolated automaton (no pairs): identity
                    Matrix6::identity()
                });
                let mut out = [0.0; 36];
                for r in 0..6 {
                    for c in 0..6 {
                        out[6 * r + c] = inv[(r, c)];
                    }
                }
                out
            })
            .collect()
    }
}

/// The orthonormal rigid modes of the free degrees of freedom: x, y translation, rotation about z.
pub(super) fn rigid_modes(sample: &Sample, radius: f64) -> Vec<Vec<f64>> {
    let n = sample.len();
    let c = [0, 1].map(|k| sample.positions.iter().map(|p| p[k]).sum::<f64>() / n as f64);
    let mut modes = vec![vec![0.0; 6 * n]; 3];
    for i in 0..n {
        let x = sample.positions[i];
        modes[0][6 * i] = 1.0;
        modes[1][6 * i + 1] = 1.0;
        modes[2][6 * i] = -(x[1] - c[1]);
        modes[2][6 * i + 1] = x[0] - c[0];
        modes[2][6 * i + 5] = radius;
    }
    for k in 0..3 {
        for l in 0..k {
            let d = pdot(&modes[k], &modes[l]);
            let (head, tail) = modes.split_at_mut(k);
            axpy(-d, &head[l], &mut tail[0]);
        }
        let norm = pdot(&modes[k], &modes[k]).sqrt();
        modes[k].iter_mut().for_each(|v| *v /= norm);
    }
    modes
}

/// Removes from `z` its components along the orthonormal `modes`.
pub(super) fn project(modes: &[Vec<f64>], z: &mut [f64]) {
    for m in modes {
        let d = pdot(m, z);
        axpy(-d, m, z);
    }
}
