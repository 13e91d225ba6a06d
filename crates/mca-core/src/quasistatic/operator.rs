//! The linearised MCA interaction as a matrix-free operator (docs/model.md, section
//! "Quasi-static path"): [`StaticOperator`], built once from the unloaded state, and its
//! application y = K x (elongations, the mean-stress solve of `mean_stress`, pair forces, a
//! gather per automaton), the element response of one pair shared with the preconditioners,
//! and the assembled augmented system for direct solvers.
//!
//! The law constants (G/R, ½ D, 2G and the rotation stiffness) are read from the laws in
//! [`crate::law`], the definitions the explicit step uses.

use mca_lattice::Sample;
use rayon::prelude::*;

use super::CHUNK;
use super::mean_stress::INNER_TOLERANCE;
use crate::error::CoreError;
use crate::law::{RotationLaw, normal, shear};
use crate::material::Material;
use crate::simulation::EngineParams;
use crate::state::{State, add, cross, dot, scale, sub};

/// The MCA interaction linearised about the unloaded state, as a matrix-free symmetric operator
/// on x = (u_i, R θ_i) per automaton (6 entries each, in metres): `apply` gives y = K x =
/// (−F_i, −M_i/R), the negated internal forces and torques / R.
#[derive(Debug, Clone)]
pub struct StaticOperator {
    pub(super) n: usize,
    pub(super) first: std::sync::Arc<[u32]>,
    pub(super) second: std::sync::Arc<[u32]>,
    /// The sample's pairs of each automaton (shared).
    pub(super) adjacency: mca_lattice::HalfAdjacency,
    pub(super) normal: Vec<[f64; 3]>,
    pub(super) half_r: Vec<f64>,
    /// S_p (m²) and a_p = S_p / S_0.
    area: Vec<f64>,
    pub(super) area_factor: Vec<f64>,
    /// h_i = 3 V_i / (R S_0) and the diagonal of H' = H − ½ D P A Pᵀ.
    pub(super) h: Vec<f64>,
    pub(super) inner_diag: Vec<f64>,
    /// Per automaton and pair, in the order of `adjacency.pairs_of` (automaton i's entries at
    /// `adjacency.slots(i)`): the other automaton and the pair's a_p (the inner solve streams
    /// these instead of looking the pairs up).
    pub(super) neighbour: Vec<u32>,
    pub(super) neighbour_weight: Vec<f64>,
    pub(super) radius: f64,
    pub(super) g_over_r: f64,
    two_g: f64,
    /// k_ij of the rotation law (times the sensitivity factor), Pa.
    rotation_stiffness: f64,
    pub(super) half_d: f64,
    /// S_0, m².
    pub(super) area0: f64,
}

/// Scratch arrays of one operator application.
#[derive(Debug, Clone, Default)]
pub(super) struct Workspace {
    pub(super) elongation: Vec<f64>,
    pub(super) mean_stress: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) r: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) p: Vec<f64>,
    pub(super) q: Vec<f64>,
    /// Per pair: the force on `first` (0..3) and S μ (3..6).
    pub(super) pair: Vec<[f64; 6]>,
    pub(super) inner_iterations: usize,
    pub(super) inner_tolerance: f64,
}

impl StaticOperator {
    /// The operator of `sample` with the engine's surface rule and rotation stiffness factor.
    pub fn new(
        sample: &Sample,
        material: &Material,
        engine: &EngineParams,
    ) -> Result<StaticOperator, CoreError> {
        material.validate()?;
        engine.validate()?;
        let state = State::new(sample, material, engine.model.surface_rule)?;
        Ok(StaticOperator::from_state(&state, material, engine))
    }

    fn from_state(state: &State, material: &Material, engine: &EngineParams) -> StaticOperator {
        let p = &state.pairs;
        let n = state.n_automata();
        let s0 = state.contact_area0;
        let radius = state.radius;
        let normal_k = normal::linear_stiffness(material, radius);
        let area_factor: Vec<f64> = p.area.iter().map(|s| s / s0).collect();
        // built from a fresh state of the sample: no appended pairs, so the half adjacency
        // lists every pair
        debug_assert!(p.appended_pairs.is_empty());
        let h: Vec<f64> = state
            .automata
            .volume
            .iter()
            .map(|v| 3.0 * v / (radius * s0))
            .collect();
        let inner_diag = (0..n)
            .map(|i| {
                let sum_a: f64 = p.pairs_of(i).map(|q| area_factor[q]).sum();
                h[i] - normal_k.half_d * sum_a
            })
            .collect();
        // every pair twice, automaton by automaton in the order of `pairs_of`
        let mut neighbour = Vec::with_capacity(2 * p.first.len());
        let mut neighbour_weight = Vec::with_capacity(2 * p.first.len());
        for i in 0..n {
            for q in p.pairs_of(i) {
                neighbour.push(p.first[q] + p.second[q] - i as u32);
                neighbour_weight.push(area_factor[q]);
            }
        }
        StaticOperator {
            n,
            first: p.first.clone(),
            second: p.second.clone(),
            adjacency: p.adjacency.clone(),
            normal: (0..p.first.len())
                .map(|q| state.pair_direction(q))
                .collect(),
            half_r: p.distance.iter().map(|r| 0.5 * r).collect(),
            area: p.area.iter().collect(),
            area_factor,
            h,
            inner_diag,
            neighbour,
            neighbour_weight,
            radius,
            g_over_r: normal_k.g_over_r,
            two_g: shear::linear_stiffness(material),
            rotation_stiffness: RotationLaw::of(
                material,
                engine.model.rotation_law,
                engine.model.rotation_stiffness_factor,
            )
            .stiffness(),
            half_d: normal_k.half_d,
            area0: s0,
        }
    }

    pub fn n_automata(&self) -> usize {
        self.n
    }

    pub fn n_pairs(&self) -> usize {
        self.first.len()
    }

    /// 6 per automaton.
    pub fn n_dof(&self) -> usize {
        6 * self.n
    }

    /// y = K x (see the type). Uses the current rayon pool.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let mut ws = self.workspace();
        self.apply_with(x, y, &mut ws);
    }

    /// y = K x, returning the iterations of the inner mean-stress solve (0 when D = 0): a
    /// diagnostic of the cost split between the outer operator and the inner solve.
    pub fn apply_counting(&self, x: &[f64], y: &mut [f64]) -> usize {
        let mut ws = self.workspace();
        self.apply_with(x, y, &mut ws);
        ws.inner_iterations
    }

    /// The linearised internal forces and torques of displacements `u` and rotations `theta`
    /// (what the engine computes for them from the unloaded state, to first order).
    pub fn internal_forces(
        &self,
        u: &[[f64; 3]],
        theta: &[[f64; 3]],
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut x = vec![0.0; self.n_dof()];
        for i in 0..self.n {
            for k in 0..3 {
                x[6 * i + k] = u[i][k];
                x[6 * i + 3 + k] = self.radius * theta[i][k];
            }
        }
        let mut y = vec![0.0; self.n_dof()];
        self.apply(&x, &mut y);
        let f = (0..self.n)
            .map(|i| [-y[6 * i], -y[6 * i + 1], -y[6 * i + 2]])
            .collect();
        let m = (0..self.n)
            .map(|i| {
                [
                    -y[6 * i + 3] * self.radius,
                    -y[6 * i + 4] * self.radius,
                    -y[6 * i + 5] * self.radius,
                ]
            })
            .collect();
        (f, m)
    }

    pub(super) fn workspace(&self) -> Workspace {
        let (n, np) = (self.n, self.first.len());
        Workspace {
            elongation: vec![0.0; np],
            mean_stress: vec![0.0; n],
            rhs: vec![0.0; n],
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
            pair: vec![[0.0; 6]; np],
            inner_iterations: 0,
            inner_tolerance: INNER_TOLERANCE,
        }
    }

    /// The local element response of pair `q` with D = 0: for end dofs x = (u_i, w_i, u_j, w_j)
    /// (w = R θ), the 12 generalised forces (−F, −T_i/R, F, −T_j/R) with the torques of the
    /// contact force at the contact point (q n × F) added to ±S μ. One column of the element
    /// matrix K₀ for a unit x; shared by [`StaticOperator::assembled`] and the coarse space.
    pub(super) fn pair_response(&self, q: usize, x: &[f64; 12]) -> [f64; 12] {
        let n = self.normal[q];
        let (ui, wi) = ([x[0], x[1], x[2]], [x[3], x[4], x[5]]);
        let (uj, wj) = ([x[6], x[7], x[8]], [x[9], x[10], x[11]]);
        let du = sub(uj, ui);
        let pf = self.pair_force(q, self.g_over_r * dot(n, du), du, wi, wj);
        let fp = [pf[0], pf[1], pf[2]];
        let sm = [pf[3], pf[4], pf[5]];
        let arm = scale(cross(n, fp), self.half_r[q]);
        let ti = add(sm, arm);
        let tj = add(scale(sm, -1.0), arm);
        let inv_r = 1.0 / self.radius;
        let mut out = [0.0; 12];
        for r in 0..3 {
            out[r] = -fp[r];
            out[3 + r] = -ti[r] * inv_r;
            out[6 + r] = fp[r];
            out[9 + r] = -tj[r] * inv_r;
        }
        out
    }

    /// The pair's force on `first` and S μ, for a normal specific force `s`, the relative
    /// displacement `du` = u_j − u_i and the scaled rotations w = R θ.
    #[inline(always)]
    pub(super) fn pair_force(
        &self,
        q: usize,
        s: f64,
        du: [f64; 3],
        w_i: [f64; 3],
        w_j: [f64; 3],
    ) -> [f64; 6] {
        let n = self.normal[q];
        let hr = self.half_r[q];
        let inv_r = 1.0 / self.radius;
        // δ = (u_j − u_i) − (r/2)(θ_i + θ_j) × n, tangential part
        let th_sum = scale(add(w_i, w_j), inv_r);
        let delta = sub(du, scale(cross(th_sum, n), hr));
        let delta_t = sub(delta, scale(n, dot(delta, n)));
        let tau = scale(delta_t, self.two_g / (2.0 * hr));
        let sa = self.area[q];
        let f = scale(add(scale(n, s), tau), sa);
        let mu = scale(sub(w_j, w_i), inv_r * self.rotation_stiffness * hr * sa);
        [f[0], f[1], f[2], mu[0], mu[1], mu[2]]
    }

    pub(super) fn apply_with(&self, x: &[f64], y: &mut [f64], ws: &mut Workspace) {
        let u = |i: usize| [x[6 * i], x[6 * i + 1], x[6 * i + 2]];
        let w = |i: usize| [x[6 * i + 3], x[6 * i + 4], x[6 * i + 5]];
        // elongations
        ws.elongation
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (m, b) in out.iter_mut().enumerate() {
                    let q = c * CHUNK + m;
                    let (i, j) = (self.first[q] as usize, self.second[q] as usize);
                    *b = dot(self.normal[q], sub(u(j), u(i)));
                }
            });
        // mean stresses
        if self.half_d != 0.0 {
            let b = &ws.elongation;
            ws.rhs
                .par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(c, out)| {
                    for (m, r) in out.iter_mut().enumerate() {
                        let i = c * CHUNK + m;
                        let mut s = 0.0;
                        self.adjacency
                            .for_pairs_of(i, |q, _| s += self.area_factor[q] * b[q]);
                        *r = self.g_over_r * s;
                    }
                });
            self.solve_mean_stress(ws);
        }
        // pair forces
        {
            let (b, sm) = (&ws.elongation, &ws.mean_stress);
            let coupled = self.half_d != 0.0;
            ws.pair
                .par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(c, out)| {
                    for (m, o) in out.iter_mut().enumerate() {
                        let q = c * CHUNK + m;
                        let (i, j) = (self.first[q] as usize, self.second[q] as usize);
                        let mut s = self.g_over_r * b[q];
                        if coupled {
                            s += self.half_d * (sm[i] + sm[j]);
                        }
                        *o = self.pair_force(q, s, sub(u(j), u(i)), w(i), w(j));
                    }
                });
        }
        // gather, y = (−F, −M/R)
        let pair = &ws.pair;
        let inv_r = 1.0 / self.radius;
        y.par_chunks_mut(6 * CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (m, yi) in out.chunks_mut(6).enumerate() {
                    let i = c * CHUNK + m;
                    let mut f = [0.0; 3];
                    let mut t = [0.0; 3];
                    self.adjacency.for_pairs_of(i, |q, is_first| {
                        let fp = [pair[q][0], pair[q][1], pair[q][2]];
                        let sm = [pair[q][3], pair[q][4], pair[q][5]];
                        if is_first {
                            f = add(f, fp);
                            t = add(t, sm);
                        } else {
                            f = sub(f, fp);
                            t = sub(t, sm);
                        }
                        t = add(t, scale(cross(self.normal[q], fp), self.half_r[q]));
                    });
                    for k in 0..3 {
                        yi[k] = -f[k];
                        yi[3 + k] = -t[k] * inv_r;
                    }
                }
            });
    }

    /// The assembled operator as (dimension, triplets (row, column, value)), for direct solvers.
    ///
    /// Unknowns: x (6 per automaton, as [`StaticOperator::apply`]) and, when the mean-stress
    /// coupling is on (D ≠ 0), the scaled mean stresses σ̂_i = σm_i / (G/R) (metres, so that the
    /// blocks have comparable magnitudes). The matrix is the symmetric augmented system
    /// [[K₀, k C], [k Cᵀ, −½D S₀ k H′]] (k = G/R, K₀ the local stiffness with D = 0, C the force of
    /// a unit mean stress); its Schur complement on x is `apply`. It is quasi-definite for
    /// 0 < D < 1 (indefinite: a Cholesky factorisation fails; LDLᵀ exists for any ordering).
    /// Boundary conditions are not applied. Duplicates are summed by the consumer.
    pub fn assembled(&self) -> (usize, Vec<(usize, usize, f64)>) {
        let coupled = self.half_d != 0.0;
        let dim = if coupled { 7 * self.n } else { 6 * self.n };
        let mut t = Vec::with_capacity(self.first.len() * (144 + 16) + 2 * self.n);
        let k = self.g_over_r;
        for q in 0..self.first.len() {
            let (i, j) = (self.first[q] as usize, self.second[q] as usize);
            let n = self.normal[q];
            let dofs = |e: usize| if e < 6 { 6 * i + e } else { 6 * j + e - 6 };
            for col in 0..12 {
                let mut e = [0.0; 12];
                e[col] = 1.0;
                let response = self.pair_response(q, &e);
                for r in 0..3 {
                    for d in [r, 3 + r, 6 + r, 9 + r] {
                        if response[d] != 0.0 {
                            t.push((dofs(d), dofs(col), response[d]));
                        }
                    }
                }
            }
            if coupled {
                // a unit σm at either end: s = ½D, force S s n on first, −S s n on second
                let c = self.area[q] * self.half_d * k;
                for e in [i, j] {
                    let col = 6 * self.n + e;
                    for r in 0..3 {
                        for (row, v) in [(6 * i + r, -c * n[r]), (6 * j + r, c * n[r])] {
                            t.push((row, col, v));
                            t.push((col, row, v));
                        }
                    }
                }
                // −½D S₀ k H′, H′ = diag(h) − ½D P A Pᵀ
                let w = self.half_d * (self.area[q] / self.area_factor[q]) * k;
                let a = self.area_factor[q];
                let (ri, rj) = (6 * self.n + i, 6 * self.n + j);
                for (row, col) in [(ri, ri), (rj, rj), (ri, rj), (rj, ri)] {
                    t.push((row, col, w * self.half_d * a));
                }
            }
        }
        if coupled {
            let s0 = self.area.first().zip(self.area_factor.first());
            let s0 = s0.map_or(0.0, |(s, a)| s / a);
            for i in 0..self.n {
                t.push((
                    6 * self.n + i,
                    6 * self.n + i,
                    -self.half_d * s0 * k * self.h[i],
                ));
            }
        }
        (dim, t)
    }
}
