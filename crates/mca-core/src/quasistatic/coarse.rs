//! The coarse level of the two-level CG preconditioner (docs/model.md, section "Quasi-static
//! path"): cubic aggregates of automata with six rigid-body modes each, the coarse matrix
//! assembled pair by pair from the element responses of [`StaticOperator`] plus the lumped
//! mean-stress coupling, its sparse Cholesky factor, and the correction z += Φ K̃c⁻¹ Φᵀ r.
//!
//! The coarse space removes the long-wavelength error down to the aggregate scale, which block
//! Jacobi alone leaves to CG iterations ∝ the sample height.

use std::collections::BTreeMap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use rayon::prelude::*;

use super::CHUNK;
use super::operator::StaticOperator;
use crate::state::{add, cross, scale, sub};

/// The coarse space of the two-level preconditioner: cubic aggregates of automata, six rigid-body
/// modes each (x, y, z translation; rotation about x, y, z about the aggregate's centroid, scaled
/// by 1/edge), masked on the fixed degrees of freedom; the coarse matrix Φᵀ K̃ Φ (K̃: the local
/// stiffness plus the mean-stress coupling with H′ lumped, exact on affine fields), plus a
/// penalty on the three global rigid modes, factored by a sparse Cholesky (faer, sequential).
pub(super) struct Coarse {
    /// Aggregate of each automaton.
    agg: Vec<u32>,
    centre: Vec<[f64; 3]>,
    /// 1 / the aggregate edge, 1/m.
    inv_edge: f64,
    radius: f64,
    /// 6 × aggregates.
    pub(super) dim: usize,
    /// The coarse dofs pinned to remove the global rigid modes (x, y translation and z
    /// rotation of aggregate 0).
    pinned: [usize; 3],
    /// The sparse Cholesky factor of the coarse matrix (AMD ordering, faer, sequential).
    /// Always set in a constructed `Coarse`.
    pub(super) symbolic: Option<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

impl Coarse {
    /// The six masked modes at automaton i, as phi[dof][mode].
    #[inline(always)]
    fn phi(&self, i: usize, x: [f64; 3], fixed: &[bool]) -> [[f64; 6]; 6] {
        let c = self.centre[self.agg[i] as usize];
        let rel = scale(sub(x, c), self.inv_edge);
        let mut phi = [[0.0; 6]; 6];
        for k in 0..3 {
            phi[k][k] = 1.0;
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let u = cross(e, rel);
            for d in 0..3 {
                phi[d][3 + k] = u[d];
            }
            phi[3 + k][3 + k] = self.radius * self.inv_edge;
        }
        for (d, row) in phi.iter_mut().enumerate() {
            if fixed[6 * i + d] {
                *row = [0.0; 6];
            }
        }
        phi
    }

    /// The coarse space of `op` with aggregates of edge `edge` (m), factored; `None` without
    /// automata or when the factorisation fails.
    pub(super) fn new(
        op: &StaticOperator,
        positions: &[[f64; 3]],
        fixed: &[bool],
        edge: f64,
    ) -> Option<Coarse> {
        let n = op.n;
        if n == 0 {
            return None;
        }
        let mut lo = positions[0];
        for p in positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
            }
        }
        let cell =
            |p: [f64; 3]| [0, 1, 2].map(|k| ((p[k] - lo[k]) / edge + 1e-9).floor().max(0.0) as u64);
        let key = |c: [u64; 3]| (c[2] << 42) | (c[1] << 21) | c[0];
        let mut keys: Vec<u64> = positions.iter().map(|&p| key(cell(p))).collect();
        let agg_key = keys.clone();
        keys.sort_unstable();
        keys.dedup();
        let agg: Vec<u32> = agg_key
            .iter()
            .map(|k| keys.binary_search(k).unwrap() as u32)
            .collect();
        let na = keys.len();
        let mut centre = vec![[0.0; 3]; na];
        let mut count = vec![0usize; na];
        for i in 0..n {
            let a = agg[i] as usize;
            centre[a] = add(centre[a], positions[i]);
            count[a] += 1;
        }
        for a in 0..na {
            centre[a] = scale(centre[a], 1.0 / count[a] as f64);
        }
        let mut coarse = Coarse {
            agg,
            centre,
            inv_edge: 1.0 / edge,
            radius: op.radius,
            dim: 6 * na,
            pinned: [0; 3],
            symbolic: None,
            values: Vec::new(),
        };
        let dim = 6 * na;
        // 6×6 blocks (row aggregate, column aggregate), summed in a fixed order
        let mut kc: BTreeMap<(u32, u32), [[f64; 6]; 6]> = BTreeMap::new();
        let phis: Vec<[[f64; 6]; 6]> = (0..n).map(|i| coarse.phi(i, positions[i], fixed)).collect();
        // Φᵀ K₀ Φ, pair by pair (element responses from `pair_response`)
        let k = op.g_over_r;
        for q in 0..op.first.len() {
            let (i, j) = (op.first[q] as usize, op.second[q] as usize);
            let (ai, aj) = (coarse.agg[i] as usize, coarse.agg[j] as usize);
            let ncol = if ai == aj { 6 } else { 12 };
            // column c: mode c % 6 of aggregate ai (c < 6) or aj
            let column = |c: usize, at: usize, a_at: usize| {
                let a = if c < 6 { ai } else { aj };
                [0, 1, 2, 3, 4, 5].map(|d| if a == a_at { phis[at][d][c % 6] } else { 0.0 })
            };
            // K_e Φ_e: 12 rows (dofs of i, j) × the columns
            let mut kphi = [[0.0; 12]; 12];
            for col in 0..ncol {
                let (pi, pj) = (column(col, i, ai), column(col, j, aj));
                let mut x = [0.0; 12];
                x[..6].copy_from_slice(&pi);
                x[6..].copy_from_slice(&pj);
                let response = op.pair_response(q, &x);
                for (d, v) in response.into_iter().enumerate() {
                    kphi[d][col] = v;
                }
            }
            let mut local = [[0.0; 12]; 12];
            for (row, out) in local.iter_mut().enumerate().take(ncol) {
                let (pi, pj) = (column(row, i, ai), column(row, j, aj));
                for (col, o) in out.iter_mut().enumerate().take(ncol) {
                    let mut s = 0.0;
                    for d in 0..6 {
                        s += pi[d] * kphi[d][col] + pj[d] * kphi[6 + d][col];
                    }
                    *o = s;
                }
            }
            let aggs = [ai, aj];
            for (rb, &ra) in aggs.iter().enumerate().take(ncol / 6) {
                for (cb, &ca) in aggs.iter().enumerate().take(ncol / 6) {
                    let block = kc.entry((ra as u32, ca as u32)).or_insert([[0.0; 6]; 6]);
                    for m in 0..6 {
                        for l in 0..6 {
                            block[m][l] += local[6 * rb + m][6 * cb + l];
                        }
                    }
                }
            }
        }
        // the mean-stress coupling, H′ lumped: ½D S₀ k Σ_i (PAB Φ)_iᵀ (PAB Φ)_i / rowsum(H′)_i
        if op.half_d != 0.0 {
            let mut w: Vec<(usize, [f64; 6])> = Vec::new();
            for i in 0..n {
                w.clear();
                let mut sum_a = 0.0;
                for q in op.adjacency.pairs_of(i) {
                    let a_p = op.area_factor[q];
                    sum_a += a_p;
                    // b_p = n·(u_second − u_first), n from first to second
                    let (f, s) = (op.first[q] as usize, op.second[q] as usize);
                    let n_q = op.normal[q];
                    for (auto, sign) in [(s, 1.0), (f, -1.0)] {
                        let mut v = [0.0; 6];
                        for (m, vm) in v.iter_mut().enumerate() {
                            *vm = sign
                                * a_p
                                * (n_q[0] * phis[auto][0][m]
                                    + n_q[1] * phis[auto][1][m]
                                    + n_q[2] * phis[auto][2][m]);
                        }
                        let a = coarse.agg[auto] as usize;
                        match w.iter_mut().find(|(b, _)| *b == a) {
                            Some((_, acc)) => {
                                for m in 0..6 {
                                    acc[m] += v[m];
                                }
                            }
                            None => w.push((a, v)),
                        }
                    }
                }
                let rowsum = op.h[i] - 2.0 * op.half_d * sum_a;
                let h_ii = if rowsum > 0.05 * op.inner_diag[i] {
                    rowsum
                } else {
                    op.inner_diag[i]
                };
                let c = op.half_d * op.area0 * k / h_ii;
                for &(a, va) in &w {
                    for &(b, vb) in &w {
                        let block = kc.entry((a as u32, b as u32)).or_insert([[0.0; 6]; 6]);
                        for m in 0..6 {
                            for l in 0..6 {
                                block[m][l] += c * va[m] * vb[l];
                            }
                        }
                    }
                }
            }
        }
        // the global rigid modes (x, y translation, rotation about z) span the null space;
        // the coarse residual is orthogonal to them, so pinning three coarse dofs on which they
        // are independent (x, y translation and z rotation of aggregate 0) gives a solution up
        // to a rigid mode, which the CG projects out afterwards
        coarse.pinned = [0, 1, 5];
        let pinned = coarse.pinned;
        let mut triplets = Vec::with_capacity(36 * kc.len() + dim);
        let mut diag = vec![0.0; dim];
        for (&(a, b), block) in &kc {
            for (m, row) in block.iter().enumerate() {
                for (l, &v) in row.iter().enumerate() {
                    let (r, c) = (6 * a as usize + m, 6 * b as usize + l);
                    if r == c {
                        diag[r] = v;
                    }
                    if v != 0.0 && r >= c && !pinned.contains(&r) && !pinned.contains(&c) {
                        triplets.push(Triplet::new(r, c, v));
                    }
                }
            }
        }
        // pinned dofs, and modes that vanish entirely under the mask (a z translation of a
        // loading-layer aggregate): decoupled
        for (d, &v) in diag.iter().enumerate() {
            if pinned.contains(&d) || v == 0.0 {
                triplets.push(Triplet::new(d, d, 1.0));
            }
        }
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &triplets).ok()?;
        let symbolic = factorize_symbolic_cholesky(
            matrix.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .ok()?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut buf = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                matrix.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .ok()?;

        coarse.symbolic = Some(symbolic);
        coarse.values = values;
        Some(coarse)
    }

    /// z += Φ K̃c⁻¹ Φᵀ r.
    pub(super) fn correct(
        &self,
        positions: &[[f64; 3]],
        fixed: &[bool],
        r: &[f64],
        z: &mut [f64],
        g: &mut Mat<f64>,
        buf: &mut MemBuffer,
    ) {
        g.fill(0.0);
        for (i, &p) in positions.iter().enumerate() {
            let phi = self.phi(i, p, fixed);
            let a = 6 * self.agg[i] as usize;
            for m in 0..6 {
                let mut s = 0.0;
                for d in 0..6 {
                    s += phi[d][m] * r[6 * i + d];
                }
                g[(a + m, 0)] += s;
            }
        }
        for &d in &self.pinned {
            g[(d, 0)] = 0.0;
        }
        if let Some(symbolic) = &self.symbolic {
            LltRef::new(symbolic, &self.values).solve_in_place_with_conj(
                Conj::No,
                g.as_mut(),
                Par::Seq,
                MemStack::new(buf),
            );
        }
        let g = &*g;
        z.par_chunks_mut(6 * CHUNK).enumerate().for_each(|(c, zc)| {
            for (m, zi) in zc.chunks_mut(6).enumerate() {
                let i = c * CHUNK + m;
                let phi = self.phi(i, positions[i], fixed);
                let a = 6 * self.agg[i] as usize;
                for d in 0..6 {
                    let mut s = 0.0;
                    for k in 0..6 {
                        s += phi[d][k] * g[(a + k, 0)];
                    }
                    zi[d] += s;
                }
            }
        });
    }
}
