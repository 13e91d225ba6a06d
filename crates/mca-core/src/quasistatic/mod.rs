//! The quasi-static elastic path: E_eff and ν_eff of a sample from one small
//! prescribed top displacement solved to static equilibrium, without time integration
//! (docs/model.md, section "Quasi-static path").
//!
//! Owns: the solver choice ([`StaticMethod`]), its knobs ([`StaticParams`]), the summary
//! ([`StaticReport`]) and the driver [`solve_modulus`] (thread pool, boundary conditions,
//! measurement). The pieces live in the submodules:
//! - `operator`: the MCA interaction linearised about the unloaded, stress-free state
//!   ([`StaticOperator`], matrix-free, rotations included) and its assembled form;
//! - `mean_stress`: the inner solve for the consistent mean stresses inside each application;
//! - `precond`: the 6×6 block-Jacobi preconditioner and the global rigid modes;
//! - `coarse`: the aggregation coarse space of the two-level preconditioner;
//! - `cg`: the affine initial guess and the preconditioned conjugate-gradient solve;
//! - `relax`: the dynamic-relaxation baseline (the real explicit engine with kinetic damping);
//! - `blas`: the deterministic parallel vector kernels they share.
//!
//! Must not know about: files, scenes, the command line, fracture (the path is elastic: no pair
//! breaks), time stepping beyond driving [`Simulation`](crate::Simulation) for the baseline.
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
//! - moment μ_p = f_rot k (r/2)(θ_j − θ_i), k the specific stiffness of the rotation law;
//! - force on i: S_p (s_p n + τ_p), on j the opposite; torque on i (r/2) n × F + S_p μ_p, on j
//!   (r/2) n × F − S_p μ_p.
//!
//! The law constants (G/R, ½ D, 2G, k) come from the laws themselves
//! ([`crate::law::normal::linear_stiffness`], [`crate::law::shear::linear_stiffness`],
//! [`crate::law::RotationLaw::stiffness`]), the same definitions the explicit step uses.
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
//! tolerance inside the solve (loose enough to be cheap, tight enough that the outer iterations
//! and E_eff do not change); H' is well conditioned for moderate ν (κ ≈ 1/(1 − D)), so the inner
//! solve takes few cheap scalar iterations.
//!
//! # The preconditioner: two levels
//! CG starts from the Galerkin-best combination of two affine fields (uniform axial strain with
//! the prescribed top displacement, uniform lateral expansion; two operator applications), and
//! is preconditioned additively by
//! - the 6×6 block Jacobi of the local (D = 0) stiffness, which removes the scale of one
//!   automaton (the stiff rotations), plus
//! - a coarse correction Φ K̃c⁻¹ Φᵀ on an aggregation coarse space: the automata are grouped
//!   into cubes of [`StaticParams::aggregate_d`] diameters (default 5), each with its six
//!   rigid-body modes (masked on the fixed degrees of freedom). The coarse matrix is assembled
//!   pair by pair from the local stiffness plus the mean-stress coupling
//!   ½D S₀ (G/R) (P A B)ᵀ H′⁻¹ (P A B) with H′ lumped to its row sums (exact on affine fields,
//!   which is what the rigid modes of neighbouring aggregates build), three coarse dofs pinned
//!   against the global rigid modes, and factored once by faer's sparse Cholesky (AMD,
//!   sequential: deterministic).
//!
//! Block Jacobi alone leaves the long-wavelength error, which CG resolves in iterations ∝ the
//! sample height (and more through a pore network); the coarse space removes it down to the
//! aggregate scale, so the iterations depend on the aggregate size rather than on the sample
//! (iteration counts and timings: docs/performance.md "Quasi-static solver"). Smaller
//! aggregates converge in fewer iterations but factor a larger coarse matrix; the default edge
//! balances the two. An assembled sparse Cholesky of the whole operator would need the σm
//! coupling in the matrix: eliminated, (A⁻¹ − (D/2)PᵀH⁻¹P)⁻¹ is dense; kept, the system in
//! (u, θ, σm) is quasi-definite (indefinite) and needs an LDLᵀ with 3D fill-in. Dynamic
//! relaxation runs the real engine and converges like a damped wave (iterations ∝ the sample
//! height in units of d).
//!
//! Determinism: every sum per automaton runs over its own pair list in ascending order and the
//! dot products are summed over fixed chunks in a fixed order, so results are bit-identical for
//! any `Numerics::threads`.

mod blas;
mod cg;
mod coarse;
mod mean_stress;
mod operator;
mod precond;
mod relax;

use std::time::Instant;

use mca_lattice::Sample;

use crate::compression::LateralGauge;
use crate::error::{CoreError, check};
use crate::material::Material;
use crate::simulation::{EngineParams, thread_pool};

pub use operator::StaticOperator;

/// Automata (or pairs) per parallel work item and per partial sum of a dot product.
const CHUNK: usize = 512;

/// How the static equilibrium is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum StaticMethod {
    /// Matrix-free conjugate gradients on the linearised operator with the two-level
    /// preconditioner: 6×6 block Jacobi plus an aggregation coarse space (the default).
    #[default]
    Cg,
    /// The same CG with the 6×6 block-Jacobi preconditioner alone (no coarse space): the
    /// reference for the two-level preconditioner.
    CgBlockJacobi,
    /// The explicit engine ([`Simulation`](crate::Simulation)) with the top layer moved to the prescribed
    /// displacement and kinetic damping (all velocities zeroed at every kinetic-energy peak)
    /// until the residual force is below the tolerance. The baseline.
    DynamicRelaxation,
}

impl StaticMethod {
    pub const ALL: [StaticMethod; 3] = [
        StaticMethod::Cg,
        StaticMethod::CgBlockJacobi,
        StaticMethod::DynamicRelaxation,
    ];

    /// The name used in scene files (`static.method`; the scene reads it through serde).
    pub fn name(self) -> &'static str {
        match self {
            StaticMethod::Cg => "cg",
            StaticMethod::CgBlockJacobi => "cg-block-jacobi",
            StaticMethod::DynamicRelaxation => "dynamic-relaxation",
        }
    }
}

/// Knobs of a static solve. Defaults: [`StaticParams::default`]. With the `serde` feature this
/// is also the scene's `[static]` table (absent keys take the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct StaticParams {
    /// Applied nominal compressive strain (top displacement / loaded length). Default 1e-4.
    /// The CG result is linear (independent of it); dynamic relaxation runs the nonlinear engine.
    pub strain: f64,
    /// Relative residual ‖r‖/‖b‖ at which the solve stops (forces and torques/R of the free
    /// degrees of freedom, b the out-of-balance force of the prescribed displacement alone).
    /// Default 1e-7: the error of E_eff against a much tighter solve grows with the sample size,
    /// and 1e-6 meets a 1e-5 relative target on large samples with little margin, so the
    /// default keeps a decade more (measurements: docs/performance.md "Quasi-static solver").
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

/// The effective moduli of `sample` from a static solve (see the module documentation).
/// Errors: invalid inputs (named keys), a sample without loading layers, a non-finite engine
/// state (dynamic relaxation), or [`CoreError::NotConverged`].
pub fn solve_modulus(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
) -> Result<StaticReport, CoreError> {
    solve_field(sample, material, engine, params).map(|(report, _)| report)
}

/// [`solve_modulus`] that also returns the equilibrium field itself (the explicit run's
/// elastic start builds its state from it: [`crate::compression::StaticStart`]).
pub fn solve_field(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
) -> Result<(StaticReport, ElasticField), CoreError> {
    params.validate()?;
    material.validate()?;
    engine.validate()?;
    if sample.top.is_empty() || sample.bottom.is_empty() {
        return Err(CoreError::BadSample {
            reason: "the sample has no loading layers".into(),
        });
    }
    let pool = thread_pool(engine.numerics.threads)?;
    pool.install(|| solve_in_pool(sample, material, engine, params))
}

/// What a method hands back: the top reaction (N), the field (displacements, rotations and the
/// consistent mean stresses), iterations, residual.
struct Solution {
    top_force: f64,
    displacement: Vec<[f64; 3]>,
    rotation: Vec<[f64; 3]>,
    mean_stress: Vec<f64>,
    iterations: usize,
    relative_residual: f64,
}

/// The static equilibrium of a sample under the prescribed top displacement of
/// [`StaticParams::strain`]: what [`solve_field`] returns besides the report. Linear in the
/// strain for the CG methods (scale every array by ε/strain for another strain ε).
#[derive(Debug, Clone, PartialEq)]
pub struct ElasticField {
    /// The applied nominal strain.
    pub strain: f64,
    /// Displacement u_i of every automaton from its unloaded position, m.
    pub displacement: Vec<[f64; 3]>,
    /// Rotation θ_i of every automaton, rad.
    pub rotation: Vec<[f64; 3]>,
    /// The consistent mean stress σm_i of every automaton (the fixed point of the normal law's
    /// mean-stress coupling), Pa, tension-positive.
    pub mean_stress: Vec<f64>,
}

fn solve_in_pool(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
) -> Result<(StaticReport, ElasticField), CoreError> {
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
            cg::solve_cg(&op, sample, &fixed, &x_p, None, params)?
        }
        StaticMethod::DynamicRelaxation => {
            relax::solve_dynamic_relaxation(&op, sample, material, engine, &fixed, &x_p, params)?
        }
    };
    let area = sample.nominal_area_m2();
    let stress = solution.top_force / area;
    let gauge = LateralGauge::middle_third(sample);
    let lateral = gauge.strain_of_displacement(|a| {
        let u = solution.displacement[a as usize];
        [u[0], u[1]]
    });
    let report = StaticReport {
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
        surface_rule: engine.model.surface_rule.name(),
        rotation_law: engine.model.rotation_law.name(),
        threads: engine.numerics.threads,
    };
    let field = ElasticField {
        strain: params.strain,
        displacement: solution.displacement,
        rotation: solution.rotation,
        mean_stress: solution.mean_stress,
    };
    Ok((report, field))
}

/// The relative residual of [`solve_correction`]: the correction is itself of the order of the
/// strain times the field, so six digits of it leave far less than the field's own error.
const CORRECTION_TOLERANCE: f64 = 1e-6;

/// The correction δ = K⁻¹ F of a state near equilibrium whose internal forces and torques are
/// `force` and `torque` (the loading layers' z fixed, as in [`solve_modulus`]): one Newton step
/// with the linearised stiffness, F(u + δ) ≈ F(u) − K δ = 0. Always by the two-level CG
/// (`params.method` aside). Returns δu, δθ and the consistent δσm as a field; its `strain` is 0.
pub(crate) fn solve_correction(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    params: &StaticParams,
    force: &[[f64; 3]],
    torque: &[[f64; 3]],
) -> Result<ElasticField, CoreError> {
    let pool = thread_pool(engine.numerics.threads)?;
    pool.install(|| {
        let op = StaticOperator::new(sample, material, engine)?;
        let mut fixed = vec![false; op.n_dof()];
        for &a in sample.bottom.iter().chain(&sample.top) {
            fixed[6 * a as usize + 2] = true;
        }
        let inv_r = 1.0 / op.radius;
        let mut load = vec![0.0; op.n_dof()];
        for i in 0..op.n_automata() {
            for k in 0..3 {
                load[6 * i + k] = force[i][k];
                load[6 * i + 3 + k] = torque[i][k] * inv_r;
            }
        }
        let x_p = vec![0.0; op.n_dof()];
        // a correction needs fewer digits than the field it corrects
        let cg_params = StaticParams {
            method: StaticMethod::Cg,
            tolerance: params.tolerance.max(CORRECTION_TOLERANCE),
            ..*params
        };
        let s = cg::solve_cg(&op, sample, &fixed, &x_p, Some(&load), &cg_params)?;
        Ok(ElasticField {
            strain: 0.0,
            displacement: s.displacement,
            rotation: s.rotation,
            mean_stress: s.mean_stress,
        })
    })
}
