//! The quasi-static elastic path: E_eff and ν_eff of a sample from one small
//! prescribed top displacement solved to static equilibrium, without time integration.
//!
//! Owns: the MCA interaction linearised about the unloaded, stress-free state
//! ([`StaticOperator`], matrix-free, rotations included), its solvers ([`StaticMethod`]: a
//! preconditioned conjugate-gradient method, the default, and a dynamic-relaxation baseline that
//! runs the real explicit engine with kinetic damping) and the summary ([`StaticReport`]).
//! Must not know about: files, scenes, the command line, fracture (the path is elastic: no pair
//! breaks), time stepping beyond driving [`Simulation`] for the baseline.
//!
//! Boundary conditions and measurement are those of the explicit uniaxial scene
//! ([`crate::boundary::uniaxial`], [`crate::compression`]): bottom layer fixed in z, top layer
//! displaced by −ε·h in z, x/y and rotations free everywhere; stress = reaction force on the top
//! layer / `Sample::nominal_area_m2`, strain = top displacement / `Sample::loaded_length_m`,
//! ν_eff from the same middle-third lateral gauge as the explicit summary.
//!
//! # The linearisation (docs/model.md "Quasi-static path")
//! Unknowns per automaton: u_i and θ_i. For pair p = (i, j) with unit vector n (from i to j),
//! length r and area S_p = a_p S_0 (the surface rule's area factor):
//! - elongation b_p = n·(u_j − u_i);
//! - normal specific force s_p = (G/R) b_p + ½ D (σm_i + σm_j) (the normal law; at the fixed
//!   point Δσm is the consistent mean stress, i.e. the limit of the engine's predictor passes);
//! - mean stress σm_i = (R/(3 V_i)) Σ_p S_p s_p (the trace of the automaton tensor with arms
//!   q = R, V_i the surface rule's volume ∝ c_i);
//! - shear τ_p = (2G/r) (I − nn)[(u_j − u_i) − (r/2)(θ_i + θ_j) × n] (the shear increment with
//!   q_ij = q_ji = r/2; the objective rotation of τ is of second order about a stress-free state);
//! - moment μ_p = f_rot (G/2)(r/2)(θ_j − θ_i);
//! - force on i: S_p (s_p n + τ_p), on j the opposite; torque on i (r/2) n × F + S_p μ_p, on j
//!   (r/2) n × F − S_p μ_p.
//!
//! Eliminating σm: with the unsigned incidence P (automata × pairs), A = diag(a_p) and
//! H = diag(3V_i/(R S_0)), σm solves (H − ½ D P A Pᵀ) σm = (G/R) P A b, and the normal stiffness is
//! (G/R) S_0 Bᵀ (A⁻¹ − (D/2) Pᵀ H⁻¹ P)⁻¹ B: symmetric, and positive definite for every D < 1
//! (for D ≤ 0, ν ≤ 0, unconditionally; the bound D → 1 is ν → ½). Shear and moment derive from
//! the energy ½ S (2G/r)|δ_t|² + ½ S k_r |θ_j − θ_i|², δ the relative displacement of the contact
//! points. So the whole operator K on (u, θ) is symmetric positive semidefinite. Its null space
//! in the free degrees of freedom is the rigid x and y translations and the rotation about z
//! (frictionless platens); the right-hand side is orthogonal to it, and the CG projects it out of
//! every preconditioned residual (so the iterates stay orthogonal to it).
//!
//! # Why CG
//! The operator is symmetric positive (semi)definite, so CG is optimal among Krylov methods and
//! needs only operator applications, which are gathers over the same CSR pair lists as the
//! engine (bit-identical for any thread count). Each application solves the mean-stress system
//! H' σm = rhs by an inner Jacobi-preconditioned CG, converged to 1e-13 relative in
//! [`StaticOperator::apply`] (linear and symmetric to round-off) and to 1e-2 × the outer
//! tolerance inside the solve (measured: the same outer iterations and E_eff as 1e-3 and
//! 1e-1); H' is well conditioned for moderate ν (κ ≈ 1/(1 − D): 3.3 at ν = 0.3), so the inner
//! solve takes 10–20 cheap scalar iterations.
//!
//! # The preconditioner: two levels
//! CG starts from the Galerkin-best combination of two affine fields (uniform axial strain with
//! the prescribed top displacement, uniform lateral expansion; two operator applications), and
//! is preconditioned additively by
//! - the 6×6 block Jacobi of the local (D = 0) stiffness, which removes the scale of one
//!   automaton (the stiff rotations), plus
//! - a coarse correction Φ K̃c⁻¹ Φᵀ on an aggregation coarse space: the automata are grouped
//!   into cubes of [`StaticParams::aggregate_d`] diameters (default 5: ≈ 180 automata in a solid
//!   cube), each with its six rigid-body modes (masked on the fixed degrees of freedom). The
//!   coarse matrix is assembled pair by pair from the local stiffness plus the mean-stress
//!   coupling ½D S₀ (G/R) (P A B)ᵀ H′⁻¹ (P A B) with H′ lumped to its row sums (exact on affine
//!   fields, which is what the rigid modes of neighbouring aggregates build), three coarse dofs
//!   pinned against the global rigid modes, and factored once by faer's sparse Cholesky (AMD,
//!   sequential: deterministic), a few tenths of a second at 10⁵ automata.
//!
//! Block Jacobi alone leaves the long-wavelength error, which CG resolves in iterations ∝ the
//! sample height (and more through a pore network: 590 at C = 0.3, base 30, 45 d high); the
//! coarse space removes it down to the aggregate scale, so the iterations depend on the
//! aggregate size rather than on the sample (measured at tolerance 1e-7: 38 / 66 / 35 against
//! 98 / 379 / 178 for block Jacobi on solid base 20, C = 0.3 base 30, solid base 40, and
//! 146 / 591 / 292 for the former zero-start block-Jacobi CG at 1e-8; see docs/performance.md
//! "Quasi-static solver"). Smaller aggregates converge in fewer iterations
//! but factor a larger coarse matrix (3 d: 48 iterations, 0.9 s setup on the porous brick; 5 d:
//! 66, 0.2 s; the wall time is lowest at 4–5 d). An assembled sparse Cholesky of the whole
//! operator would need the σm coupling in the matrix: eliminated,
//! (A⁻¹ − (D/2)PᵀH⁻¹P)⁻¹ is dense; kept, the system in (u, θ, σm) is quasi-definite
//! (indefinite) and needs an LDLᵀ with 3D fill-in. Dynamic relaxation runs the real engine and
//! converges like a damped wave (iterations ∝ the sample height in units of d).
//!
//! Determinism: every sum per automaton runs over its own pair list in ascending order and the
//! dot products are summed over fixed chunks in a fixed order, so results are bit-identical for
//! any `EngineParams::threads`.

use std::time::Instant;

use std::collections::BTreeMap;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use mca_lattice::Sample;
use nalgebra::Matrix6;
use rayon::prelude::*;

use crate::boundary::uniaxial::{BOTTOM, TOP};
use crate::boundary::{BoundaryCondition, Prescribed};
use crate::compression::LateralGauge;
use crate::error::{CoreError, check};
use crate::material::Material;
use crate::simulation::{EngineParams, Simulation};
use crate::state::{State, add, cross, dot, scale, sub};

/// Automata (or pairs) per parallel work item and per partial sum of a dot product.
const CHUNK: usize = 512;
/// Relative tolerance of the inner mean-stress solve in [`StaticOperator::apply`] (keeps the
/// operator linear and symmetric to round-off).
const INNER_TOLERANCE: f64 = 1e-13;
/// The CG solve converges the inner solve to this factor × its own tolerance, within
/// [`INNER_TOLERANCE_SOLVE`]: the operator is then linear and symmetric to a hundredth of the
/// outer residual. Measured (C = 0.3 brick, base 30, outer 1e-5 … 1e-10): factors 1e-3, 1e-2
/// and 1e-1 give the same outer iterations and E_eff to 2e-8 relative (1e-1 at outer 1e-5:
/// 1.6e-7); 1e-2 keeps a decade of margin.
const INNER_TOLERANCE_FACTOR: f64 = 1e-2;
const INNER_TOLERANCE_SOLVE: [f64; 2] = [1e-13, 1e-8];
/// Iteration cap of the inner mean-stress solve.
const INNER_MAX_ITERATIONS: usize = 20_000;

/// The outer CG gives up as [`CoreError::Stalled`] when its residual has not halved in this many
/// iterations. Converging solves halve it every few iterations (the slowest measured, block-Jacobi
/// CG on a 138 k brick, gains 1e7 in 591); a singular operator (free rotations with
/// rotation_stiffness_factor = 0) plateaus at 1e-2–1e-3 for ever, and the default
/// max_iterations of 100 000 then took 9 minutes at base 20 to say so.
const STALL_WINDOW: usize = 2_000;

/// How the static equilibrium is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum StaticMethod {
    /// Matrix-free conjugate gradients on the linearised operator with the two-level
    /// preconditioner: 6×6 block Jacobi plus an aggregation coarse space (the default).
    #[default]
    Cg,
    /// The same CG with the 6×6 block-Jacobi preconditioner alone (no coarse space): the
    /// reference for the two-level preconditioner.
    CgBlockJacobi,
    /// The explicit engine ([`Simulation`]) with the top layer moved to the prescribed
    /// displacement and kinetic damping (all velocities zeroed at every kinetic-energy peak)
    /// until the residual force is below the tolerance. The baseline.
    DynamicRelaxation,
}

impl StaticMethod {
    pub fn name(self) -> &'static str {
        match self {
            StaticMethod::Cg => "cg",
            StaticMethod::CgBlockJacobi => "cg-block-jacobi",
            StaticMethod::DynamicRelaxation => "dynamic-relaxation",
        }
    }

    pub fn from_name(name: &str) -> Option<StaticMethod> {
        [
            StaticMethod::Cg,
            StaticMethod::CgBlockJacobi,
            StaticMethod::DynamicRelaxation,
        ]
        .into_iter()
        .find(|m| m.name() == name)
    }
}

/// Knobs of a static solve. Defaults: [`StaticParams::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticParams {
    /// Applied nominal compressive strain (top displacement / loaded length). Default 1e-4.
    /// The CG result is linear (independent of it); dynamic relaxation runs the nonlinear engine.
    pub strain: f64,
    /// Relative residual ‖r‖/‖b‖ at which the solve stops (forces and torques/R of the free
    /// degrees of freedom, b the out-of-balance force of the prescribed displacement alone).
    /// Default 1e-7: measured against 1e-11 (C = 0.3 base 30, solid base 20 and 40), E_eff is
    /// within 1e-7 relative at 1e-7, within 6e-6 at 1e-6 and off by up to 6e-5 at 1e-5; 1e-6
    /// meets the 1e-5 target with only 1.6× margin at base 40 (the error grows with the size),
    /// so the default keeps a decade more.
    pub tolerance: f64,
    /// Iteration cap (CG iterations, or engine steps for dynamic relaxation). Default 100 000.
    pub max_iterations: usize,
    /// Default [`StaticMethod::Cg`].
    pub method: StaticMethod,
    /// Edge of the cubic aggregates of the CG coarse space, in automaton diameters. Default 5.
    pub aggregate_d: f64,
}

impl Default for StaticParams {
    fn default() -> Self {
        StaticParams {
            strain: 1e-4,
            tolerance: 1e-7,
            max_iterations: 100_000,
            method: StaticMethod::Cg,
            aggregate_d: 5.0,
        }
    }
}

impl StaticParams {
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            "static.strain",
            self.strain,
            self.strain > 0.0 && self.strain <= 1e-2,
            "must be in (0, 0.01] (a small elastic strain)",
        )?;
        check(
            "static.tolerance",
            self.tolerance,
            self.tolerance >= 1e-14 && self.tolerance < 1.0,
            "must be in [1e-14, 1)",
        )?;
        check(
            "static.aggregate_d",
            self.aggregate_d,
            self.aggregate_d >= 1.0 && self.aggregate_d.is_finite(),
            "must be >= 1 (automaton diameters)",
        )?;
        check(
            "static.max_iterations",
            self.max_iterations as f64,
            self.max_iterations >= 1,
            "must be >= 1",
        )?;
        Ok(())
    }
}

/// The result of a static solve.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticReport {
    /// Effective Young's modulus, Pa: (reaction on the top layer / stress area) / strain.
    pub e_eff_pa: f64,
    /// Effective Poisson's ratio: middle-third lateral strain / strain.
    pub nu_eff: f64,
    /// CG iterations, or engine steps of dynamic relaxation.
    pub iterations: usize,
    /// The final relative residual ‖r‖/‖b‖ (recomputed from the solution, not the recurrence).
    pub relative_residual: f64,
    /// Always true in a returned report (a solve that does not converge is an error).
    pub converged: bool,
    pub wall_s: f64,
    pub method: &'static str,
    pub n_automata: usize,
    pub n_pairs: usize,
    /// Degrees of freedom (6 per automaton; the fixed z of the loading layers included).
    pub n_dof: usize,
    pub porosity: f64,
    pub seed: u64,
    pub stress_area_m2: f64,
    pub loaded_length_m: f64,
    pub surface_rule: &'static str,
    pub rotation_law: &'static str,
    pub threads: usize,
}

/// The MCA interaction linearised about the unloaded state, as a matrix-free symmetric operator
/// on x = (u_i, R θ_i) per automaton (6 entries each, in metres): `apply` gives y = K x =
/// (−F_i, −M_i/R), the negated internal forces and torques / R.
#[derive(Debug, Clone)]
pub struct StaticOperator {
    n: usize,
    first: Vec<u32>,
    second: Vec<u32>,
    offsets: Vec<u32>,
    site_pairs: Vec<u32>,
    normal: Vec<[f64; 3]>,
    half_r: Vec<f64>,
    /// S_p (m²) and a_p = S_p / S_0.
    area: Vec<f64>,
    area_factor: Vec<f64>,
    /// h_i = 3 V_i / (R S_0) and the diagonal of H' = H − ½ D P A Pᵀ.
    h: Vec<f64>,
    inner_diag: Vec<f64>,
    /// Aligned with `site_pairs`: the other automaton of each pair and its a_p (the inner
    /// solve streams these instead of looking the pairs up).
    neighbour: Vec<u32>,
    neighbour_weight: Vec<f64>,
    radius: f64,
    g_over_r: f64,
    two_g: f64,
    /// k_ij of the rotation law (times the sensitivity factor), Pa.
    rotation_stiffness: f64,
    half_d: f64,
    /// S_0, m².
    area0: f64,
}

/// Scratch arrays of one operator application.
#[derive(Debug, Clone, Default)]
struct Workspace {
    elongation: Vec<f64>,
    mean_stress: Vec<f64>,
    rhs: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    /// Per pair: the force on `first` (0..3) and S μ (3..6).
    pair: Vec<[f64; 6]>,
    inner_iterations: usize,
    inner_tolerance: f64,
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
        let state = State::new(sample, material, engine.surface_rule)?;
        Ok(StaticOperator::from_state(&state, material, engine))
    }

    fn from_state(state: &State, material: &Material, engine: &EngineParams) -> StaticOperator {
        let p = &state.pairs;
        let n = state.n_automata();
        let s0 = state.contact_area0;
        let radius = state.radius;
        let d = material.many_body_coefficient();
        let area_factor: Vec<f64> = p.area.iter().map(|s| s / s0).collect();
        let h: Vec<f64> = state
            .automata
            .volume
            .iter()
            .map(|v| 3.0 * v / (radius * s0))
            .collect();
        let inner_diag = (0..n)
            .map(|i| {
                let sum_a: f64 = p.site_pairs[p.offsets[i] as usize..p.offsets[i + 1] as usize]
                    .iter()
                    .map(|&q| area_factor[q as usize])
                    .sum();
                h[i] - 0.5 * d * sum_a
            })
            .collect();
        let g = material.shear_modulus();
        let mut neighbour = vec![0u32; p.site_pairs.len()];
        let mut neighbour_weight = vec![0.0; p.site_pairs.len()];
        for i in 0..n {
            for k in p.offsets[i] as usize..p.offsets[i + 1] as usize {
                let q = p.site_pairs[k] as usize;
                neighbour[k] = p.first[q] + p.second[q] - i as u32;
                neighbour_weight[k] = area_factor[q];
            }
        }
        StaticOperator {
            n,
            first: p.first.clone(),
            second: p.second.clone(),
            offsets: p.offsets.clone(),
            site_pairs: p.site_pairs.clone(),
            normal: p.direction.clone(),
            half_r: p.distance.iter().map(|r| 0.5 * r).collect(),
            area: p.area.clone(),
            area_factor,
            h,
            inner_diag,
            neighbour,
            neighbour_weight,
            radius,
            g_over_r: g / radius,
            two_g: 2.0 * g,
            rotation_stiffness: crate::law::RotationLaw::of(
                material,
                engine.rotation_law,
                engine.rotation_stiffness_factor,
            )
            .stiffness(),
            half_d: 0.5 * d,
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

    fn workspace(&self) -> Workspace {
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

    #[inline(always)]
    fn pair_range(&self, i: usize) -> &[u32] {
        &self.site_pairs[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// The local element response of pair `q` with D = 0: for end dofs x = (u_i, w_i, u_j, w_j)
    /// (w = R θ), the 12 generalised forces (−F, −T_i/R, F, −T_j/R) with the torques of the
    /// contact force at the contact point (q n × F) added to ±S μ. One column of the element
    /// matrix K₀ for a unit x; shared by [`StaticOperator::assembled`] and the coarse space.
    fn pair_response(&self, q: usize, x: &[f64; 12]) -> [f64; 12] {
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
    fn pair_force(&self, q: usize, s: f64, du: [f64; 3], w_i: [f64; 3], w_j: [f64; 3]) -> [f64; 6] {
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

    fn apply_with(&self, x: &[f64], y: &mut [f64], ws: &mut Workspace) {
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
                        for &q in self.pair_range(i) {
                            s += self.area_factor[q as usize] * b[q as usize];
                        }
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
                    for &q in self.pair_range(i) {
                        let q = q as usize;
                        let fp = [pair[q][0], pair[q][1], pair[q][2]];
                        let sm = [pair[q][3], pair[q][4], pair[q][5]];
                        if self.first[q] as usize == i {
                            f = add(f, fp);
                            t = add(t, sm);
                        } else {
                            f = sub(f, fp);
                            t = sub(t, sm);
                        }
                        t = add(t, scale(cross(self.normal[q], fp), self.half_r[q]));
                    }
                    for k in 0..3 {
                        yi[k] = -f[k];
                        yi[3 + k] = -t[k] * inv_r;
                    }
                }
            });
    }

    /// out = H' y, H' = diag(h) − ½ D P A Pᵀ; returns p·out (`p` = `y`), summed over fixed
    /// chunks in order.
    fn apply_inner(&self, y: &[f64], out: &mut [f64]) -> f64 {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, o)| {
                let mut yq = 0.0;
                for (m, oi) in o.iter_mut().enumerate() {
                    let i = c * CHUNK + m;
                    let (lo, hi) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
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
    fn solve_mean_stress(&self, ws: &mut Workspace) {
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

    /// The 6×6 block-Jacobi preconditioner of the local (D = 0) stiffness, with the fixed
    /// degrees of freedom (`fixed[dof]`) decoupled, as row-major inverses.
    fn block_jacobi(&self, fixed: &[bool]) -> Vec<[f64; 36]> {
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
                    for &q in self.pair_range(i) {
                        let q = q as usize;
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

/// Deterministic parallel dot product: partial sums over fixed chunks, added in order.
fn pdot(a: &[f64], b: &[f64]) -> f64 {
    a.par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// y += a x.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(yc, xc)| {
            for (yi, xi) in yc.iter_mut().zip(xc) {
                *yi += a * xi;
            }
        });
}

/// p = z + β p.
fn xpby(z: &[f64], beta: f64, p: &mut [f64]) {
    p.par_chunks_mut(CHUNK)
        .zip(z.par_chunks(CHUNK))
        .for_each(|(pc, zc)| {
            for (pi, zi) in pc.iter_mut().zip(zc) {
                *pi = zi + beta * *pi;
            }
        });
}

/// The effective moduli of `sample` from a static solve (see the module documentation).
/// Errors: invalid inputs (named keys), a sample without loading layers, a non-finite engine
/// state (dynamic relaxation), or [`CoreError::NotConverged`].
pub fn solve_modulus(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
) -> Result<StaticReport, CoreError> {
    params.validate()?;
    material.validate()?;
    engine.validate()?;
    if sample.top.is_empty() || sample.bottom.is_empty() {
        return Err(CoreError::BadSample {
            reason: "the sample has no loading layers".into(),
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(engine.threads)
        .build()
        .map_err(|e| CoreError::ThreadPool {
            threads: engine.threads,
            reason: e.to_string(),
        })?;
    pool.install(|| solve_in_pool(sample, material, engine, params))
}

/// What a method hands back: the top reaction (N), the (u_x, u_y) field, iterations, residual.
struct Solution {
    top_force: f64,
    lateral: Vec<[f64; 2]>,
    iterations: usize,
    relative_residual: f64,
}

fn solve_in_pool(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
) -> Result<StaticReport, CoreError> {
    let start = Instant::now();
    let op = StaticOperator::new(sample, material, engine)?;
    let n = op.n_automata();
    let h = sample.loaded_length_m;
    let delta = params.strain * h;
    let mut fixed = vec![false; op.n_dof()];
    let mut x_p = vec![0.0; op.n_dof()];
    for &a in &sample.bottom {
        fixed[6 * a as usize + 2] = true;
    }
    for &a in &sample.top {
        fixed[6 * a as usize + 2] = true;
        x_p[6 * a as usize + 2] = -delta;
    }
    let solution = match params.method {
        StaticMethod::Cg | StaticMethod::CgBlockJacobi => {
            solve_cg(&op, sample, &fixed, &x_p, params)?
        }
        StaticMethod::DynamicRelaxation => {
            solve_dynamic_relaxation(&op, sample, material, engine, &fixed, &x_p, params)?
        }
    };
    let area = sample.nominal_area_m2();
    let stress = solution.top_force / area;
    let gauge = LateralGauge::middle_third(sample);
    let lateral = gauge.strain_of_displacement(|a| solution.lateral[a as usize]);
    Ok(StaticReport {
        e_eff_pa: stress / params.strain,
        nu_eff: lateral / params.strain,
        iterations: solution.iterations,
        relative_residual: solution.relative_residual,
        converged: true,
        wall_s: start.elapsed().as_secs_f64(),
        method: params.method.name(),
        n_automata: n,
        n_pairs: op.n_pairs(),
        n_dof: op.n_dof(),
        porosity: sample.report.porosity,
        seed: sample.pores.seed,
        stress_area_m2: area,
        loaded_length_m: h,
        surface_rule: engine.surface_rule.name(),
        rotation_law: engine.rotation_law.name(),
        threads: engine.threads,
    })
}

/// The orthonormal rigid modes of the free degrees of freedom: x, y translation, rotation about z.
fn rigid_modes(sample: &Sample, radius: f64) -> Vec<Vec<f64>> {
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

fn project(modes: &[Vec<f64>], z: &mut [f64]) {
    for m in modes {
        let d = pdot(m, z);
        axpy(-d, m, z);
    }
}

fn mask(fixed: &[bool], v: &mut [f64]) {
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

/// The coarse space of the two-level preconditioner: cubic aggregates of automata, six rigid-body
/// modes each (x, y, z translation; rotation about x, y, z about the aggregate's centroid, scaled
/// by 1/edge), masked on the fixed degrees of freedom; the coarse matrix Φᵀ K̃ Φ (K̃: the local
/// stiffness plus the mean-stress coupling with H′ lumped, exact on affine fields), plus a
/// penalty on the three global rigid modes, factored densely (faer, sequential).
struct Coarse {
    /// Aggregate of each automaton.
    agg: Vec<u32>,
    centre: Vec<[f64; 3]>,
    /// 1 / the aggregate edge, 1/m.
    inv_edge: f64,
    radius: f64,
    /// 6 × aggregates.
    dim: usize,
    /// The coarse dofs pinned to remove the global rigid modes (x, y translation and z
    /// rotation of aggregate 0).
    pinned: [usize; 3],
    /// The sparse Cholesky factor of the coarse matrix (AMD ordering, faer, sequential).
    /// Always set in a constructed `Coarse`.
    symbolic: Option<SymbolicCholesky<usize>>,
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

    fn new(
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
                for kk in op.offsets[i] as usize..op.offsets[i + 1] as usize {
                    let q = op.site_pairs[kk] as usize;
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
    fn correct(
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

fn solve_cg(
    op: &StaticOperator,
    sample: &Sample,
    fixed: &[bool],
    x_p: &[f64],
    params: &StaticParams,
) -> Result<Solution, CoreError> {
    let nd = op.n_dof();
    let mut ws = op.workspace();
    ws.inner_tolerance = (INNER_TOLERANCE_FACTOR * params.tolerance)
        .clamp(INNER_TOLERANCE_SOLVE[0], INNER_TOLERANCE_SOLVE[1]);

    let modes = rigid_modes(sample, op.radius);
    let blocks = op.block_jacobi(fixed);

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
    let lateral = (0..op.n).map(|i| [full[6 * i], full[6 * i + 1]]).collect();
    Ok(Solution {
        top_force,
        lateral,
        iterations,
        relative_residual: relative,
    })
}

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

fn solve_dynamic_relaxation(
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
        fracture: crate::fracture::Fracture::None,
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
    let lateral = (0..op.n)
        .map(|i| {
            [
                a.position[i][0] - sample.positions[i][0],
                a.position[i][1] - sample.positions[i][1],
            ]
        })
        .collect();
    Ok(Solution {
        top_force: sim.force_z_on(&sample.top),
        lateral,
        iterations: steps,
        relative_residual: relative,
    })
}
