//! The quasi-static path: the linear operator against the engine, its symmetry, the static
//! moduli against the explicit compression, the surface rules, determinism and the ν extremes.

use mca_core::{
    CompressionScene, CoreError, EngineParams, InteractionModel, Material, NoObserver, Numerics,
    Predictor, Simulation, StaticMethod, StaticOperator, StaticParams, SurfaceRule,
    run_compression, solve_modulus,
};
use mca_lattice::Sample;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::helpers::{fcc, zro2_elastic};

fn with_nu(nu: f64) -> Material {
    Material {
        poisson_ratio: nu,
        ..zro2_elastic()
    }
}

/// A displacement field: homogeneous strain `strain` (dimensionless) about the sample centre
/// plus a random part of amplitude `noise` · d, and random rotations of amplitude `noise` rad.
fn field(
    sample: &Sample,
    strain: [[f64; 3]; 3],
    noise: f64,
    seed: u64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let d = sample.brick.diameter_m;
    let n = sample.len();
    let c = [0, 1, 2].map(|k| sample.positions.iter().map(|p| p[k]).sum::<f64>() / n as f64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = vec![[0.0; 3]; n];
    let mut th = vec![[0.0; 3]; n];
    for i in 0..n {
        let x = sample.positions[i];
        for a in 0..3 {
            u[i][a] = (0..3).map(|b| strain[a][b] * (x[b] - c[b])).sum::<f64>()
                + noise * d * rng.random_range(-1.0..1.0);
            th[i][a] = noise * rng.random_range(-1.0..1.0);
        }
    }
    (u, th)
}

/// One engine step from the unloaded state that moves every automaton by u and rotates it by θ
/// (imposed through the half-step velocities); returns the engine's F and M.
fn engine_forces(
    sample: &Sample,
    material: &Material,
    engine: &EngineParams,
    u: &[[f64; 3]],
    th: &[[f64; 3]],
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut sim = Simulation::new(sample, material, engine).unwrap();
    let dt = sim.dt_s();
    let a = &mut sim.state_mut().automata;
    for i in 0..u.len() {
        for k in 0..3 {
            a.velocity[i][k] = u[i][k] / dt;
            a.angular_velocity[i][k] = th[i][k] / dt;
        }
    }
    sim.step().unwrap();
    let a = &sim.state().automata;
    (a.force.clone(), a.torque.clone())
}

/// ‖(F1 − F2, (M1 − M2)/R)‖ / ‖(F2, M2/R)‖.
fn relative_difference(
    a: &(Vec<[f64; 3]>, Vec<[f64; 3]>),
    b: &(Vec<[f64; 3]>, Vec<[f64; 3]>),
    radius: f64,
) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..a.0.len() {
        for k in 0..3 {
            num += (a.0[i][k] - b.0[i][k]).powi(2) + ((a.1[i][k] - b.1[i][k]) / radius).powi(2);
            den += b.0[i][k].powi(2) + (b.1[i][k] / radius).powi(2);
        }
    }
    (num / den).sqrt()
}

const STRAIN: [[f64; 3]; 3] = [[2e-7, 1e-7, 0.0], [1e-7, -1e-7, 3e-7], [0.0, 3e-7, -4e-7]];

/// ν = 0 (D = 0, no mean-stress coupling): the engine's step is local, and the operator must be
/// its exact linearisation. With displacements ~1e-7 d the quadratic terms are ~1e-7 relative.
#[test]
fn operator_is_the_engines_linearisation_without_coupling() {
    let sample = fcc(4.0, 6.0, 0.0, 1);
    let material = with_nu(0.0);
    for rule in [SurfaceRule::Plain, SurfaceRule::FaceArea] {
        let engine = EngineParams {
            model: InteractionModel {
                surface_rule: rule,
                ..InteractionModel::default()
            },
            ..EngineParams::default()
        };
        let op = StaticOperator::new(&sample, &material, &engine).unwrap();
        for (strain, noise, seed) in [(STRAIN, 1e-7, 1), ([[0.0; 3]; 3], 1e-7, 2)] {
            let (u, th) = field(&sample, strain, noise, seed);
            let lin = op.internal_forces(&u, &th);
            let eng = engine_forces(&sample, &material, &engine, &u, &th);
            let rel = relative_difference(&eng, &lin, 0.5e-6);
            eprintln!("{rule:?} seed {seed}: relative difference {rel:e}");
            assert!(
                rel < 1e-6,
                "{rule:?} seed {seed}: relative difference {rel:e}"
            );
        }
    }
}

/// ν = 0.3: the engine's predictor approximates the consistent mean stress, which the operator
/// solves exactly. Pass 1 is exact for a homogeneous strain of a full neighbourhood, so for a
/// homogeneous field only the surface automata carry a predictor error, and each further pass
/// contracts it by about D = 0.69 (two more passes: ≈ D² = 0.48 or better). Measured (4 × 6 brick,
/// relative force difference): homogeneous field two-pass 1.66e-2, four-pass 5.4e-3 (ratio 0.32);
/// homogeneous + random field two-pass 1.16e-2, four-pass 2.9e-3 (ratio 0.25). The test checks
/// four-pass < 1e-2 and that it is closer to the operator than two-pass (the operator is the
/// limit of the passes); the ν = 0 test above checks everything else to 1e-6.
#[test]
fn operator_is_the_limit_of_the_mean_stress_predictor() {
    let sample = fcc(4.0, 6.0, 0.0, 1);
    let material = with_nu(0.3);
    let engine = EngineParams::default();
    let op = StaticOperator::new(&sample, &material, &engine).unwrap();
    for (strain, noise, seed, limit) in [(STRAIN, 0.0, 1, 1e-2), (STRAIN, 2e-7, 3, 1e-2)] {
        let (u, th) = field(&sample, strain, noise, seed);
        let lin = op.internal_forces(&u, &th);
        let mut errors = Vec::new();
        for predictor in [Predictor::TwoPass, Predictor::FourPass] {
            let e = EngineParams {
                numerics: Numerics {
                    predictor,
                    ..engine.numerics
                },
                ..engine
            };
            let eng = engine_forces(&sample, &material, &e, &u, &th);
            errors.push(relative_difference(&eng, &lin, 0.5e-6));
        }
        eprintln!(
            "seed {seed}: two-pass {:e}, four-pass {:e}",
            errors[0], errors[1]
        );
        assert!(errors[1] < errors[0], "{errors:?}");
        assert!(errors[1] < limit, "{errors:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// vᵀ K w = wᵀ K v: the inner mean-stress solve is converged to 1e-13, so the asymmetry is
    /// round-off of that order relative to ‖v‖_K ‖w‖_K.
    #[test]
    fn operator_is_symmetric(seed in 0u64..1_000_000, nu in prop_oneof![Just(0.0), Just(0.3), Just(0.49), Just(-0.5)]) {
        let sample = fcc(3.0, 4.0, 0.0, 1);
        let op = StaticOperator::new(&sample, &with_nu(nu), &EngineParams::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let v: Vec<f64> = (0..op.n_dof()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let w: Vec<f64> = (0..op.n_dof()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (mut kv, mut kw) = (vec![0.0; op.n_dof()], vec![0.0; op.n_dof()]);
        op.apply(&v, &mut kv);
        op.apply(&w, &mut kw);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (vkw, wkv) = (dot(&v, &kw), dot(&w, &kv));
        let scale = (dot(&v, &kv) * dot(&w, &kw)).sqrt();
        prop_assert!(dot(&v, &kv) > 0.0 && dot(&w, &kw) > 0.0);
        prop_assert!((vkw - wkv).abs() <= 1e-11 * scale, "{vkw:e} vs {wkv:e} (scale {scale:e})");
    }
}

fn explicit(sample: &Sample, engine: &EngineParams) -> (f64, f64) {
    let scene = CompressionScene {
        max_strain: 2e-3,
        ..CompressionScene::default()
    };
    let r = run_compression(sample, &zro2_elastic(), engine, &scene, &mut NoObserver).unwrap();
    (r.summary.e_eff_pa, r.summary.nu_eff)
}

/// Static E_eff and ν_eff against the explicit compression (0.2 % strain, v = 0.5 m/s, the
/// default predictor) on the same solid bricks: acceptance 1 %. Measured: base 5 E 7.4151e10 vs
/// 7.4315e10 (−0.22 %), ν 0.29309 vs 0.29382 (−0.25 %); base 10 E 7.8273e10 vs 7.8341e10
/// (−0.09 %), ν 0.29883 vs 0.29903 (−0.07 %); C = 0.3 base 10 (seed 1) E 2.3754e10 vs 2.3824e10
/// (−0.30 %), ν 0.21744 vs 0.21750 (−0.03 %). The difference is the explicit two-pass
/// predictor's residual (with the four-pass predictor, dynamic relaxation of the engine comes
/// within 0.1 % of the static E).
#[test]
fn static_moduli_agree_with_the_explicit_compression() {
    for (base, height, porosity) in [(5.0, 7.5, 0.0), (10.0, 15.0, 0.0), (10.0, 15.0, 0.3)] {
        let sample = fcc(base, height, porosity, 1);
        let engine = EngineParams::default();
        let (e_x, nu_x) = explicit(&sample, &engine);
        let r = solve_modulus(&sample, &zro2_elastic(), &engine, &StaticParams::default()).unwrap();
        eprintln!(
            "base {base} C {porosity}: explicit E {e_x:e} ν {nu_x}, static E {:e} ν {} ({} iterations)",
            r.e_eff_pa, r.nu_eff, r.iterations
        );
        assert!(r.converged && r.relative_residual <= StaticParams::default().tolerance);
        assert!(
            (r.e_eff_pa / e_x - 1.0).abs() < 0.01,
            "base {base} C {porosity}"
        );
        assert!(
            (r.nu_eff / nu_x - 1.0).abs() < 0.01,
            "base {base} C {porosity}"
        );
        assert_eq!(r.n_automata, sample.len());
        assert_eq!(r.n_dof, 6 * sample.len());
        assert_eq!(r.stress_area_m2, sample.nominal_area_m2());
        assert_eq!(r.loaded_length_m, sample.loaded_length_m);
    }
}

/// Dynamic relaxation (the real engine) lands on the same moduli as CG.
#[test]
fn dynamic_relaxation_agrees_with_cg() {
    let sample = fcc(5.0, 7.5, 0.0, 1);
    let engine = EngineParams {
        numerics: Numerics {
            predictor: Predictor::FourPass,
            ..Numerics::default()
        },
        ..EngineParams::default()
    };
    let cg = solve_modulus(&sample, &zro2_elastic(), &engine, &StaticParams::default()).unwrap();
    let dr = solve_modulus(
        &sample,
        &zro2_elastic(),
        &engine,
        &StaticParams {
            method: StaticMethod::DynamicRelaxation,
            tolerance: 1e-7,
            ..StaticParams::default()
        },
    )
    .unwrap();
    assert_eq!(dr.method, "dynamic-relaxation");
    assert!(
        (dr.e_eff_pa / cg.e_eff_pa - 1.0).abs() < 2e-3,
        "{dr:?} {cg:?}"
    );
    assert!((dr.nu_eff / cg.nu_eff - 1.0).abs() < 2e-3, "{dr:?} {cg:?}");
}

/// The plain rule is the soft-skin result (E below E0: 0.821 explicit at base 5); face-area is closer.
#[test]
fn plain_rule_is_softer_and_face_area_closer_to_e0() {
    let sample = fcc(5.0, 7.5, 0.0, 1);
    let e0 = zro2_elastic().young_modulus_pa;
    let run = |rule| {
        solve_modulus(
            &sample,
            &zro2_elastic(),
            &EngineParams {
                model: InteractionModel {
                    surface_rule: rule,
                    ..InteractionModel::default()
                },
                ..EngineParams::default()
            },
            &StaticParams::default(),
        )
        .unwrap()
    };
    let plain = run(SurfaceRule::Plain);
    let face = run(SurfaceRule::FaceArea);
    assert_eq!(plain.surface_rule, "plain");
    assert!(plain.e_eff_pa < 0.85 * e0, "{}", plain.e_eff_pa / e0);
    assert!((face.e_eff_pa - e0).abs() < (plain.e_eff_pa - e0).abs());
    assert!(face.e_eff_pa < e0);
}

/// The two-level preconditioner (block Jacobi + aggregation coarse space) changes the path, not
/// the answer: on a porous brick it lands on the block-Jacobi CG's moduli to 1e-6, in fewer
/// iterations (measured: 2058-automaton C = 0.3 brick, tolerance 1e-10).
#[test]
fn two_level_cg_agrees_with_block_jacobi_cg() {
    let sample = fcc(10.0, 15.0, 0.3, 1);
    let run = |method| {
        solve_modulus(
            &sample,
            &zro2_elastic(),
            &EngineParams::default(),
            &StaticParams {
                method,
                tolerance: 1e-10,
                ..StaticParams::default()
            },
        )
        .unwrap()
    };
    let two = run(StaticMethod::Cg);
    let bj = run(StaticMethod::CgBlockJacobi);
    eprintln!(
        "two-level {} iterations E {:e} ν {}; block Jacobi {} iterations E {:e} ν {}",
        two.iterations, two.e_eff_pa, two.nu_eff, bj.iterations, bj.e_eff_pa, bj.nu_eff
    );
    assert_eq!((two.method, bj.method), ("cg", "cg-block-jacobi"));
    assert!((two.e_eff_pa / bj.e_eff_pa - 1.0).abs() < 1e-6);
    assert!((two.nu_eff / bj.nu_eff - 1.0).abs() < 1e-6);
    assert!(two.iterations < bj.iterations);
    // any aggregate size is a valid preconditioner
    for aggregate_d in [2.0, 20.0] {
        let r = solve_modulus(
            &sample,
            &zro2_elastic(),
            &EngineParams::default(),
            &StaticParams {
                tolerance: 1e-10,
                aggregate_d,
                ..StaticParams::default()
            },
        )
        .unwrap();
        assert!(
            (r.e_eff_pa / bj.e_eff_pa - 1.0).abs() < 1e-6,
            "{aggregate_d}"
        );
    }
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    // 2058 automata, 11 k pairs: several chunks of 512
    let sample = fcc(10.0, 15.0, 0.2, 3);
    for (method, tolerance) in [
        (StaticMethod::Cg, 1e-8),
        (StaticMethod::CgBlockJacobi, 1e-8),
        (StaticMethod::DynamicRelaxation, 1e-4),
    ] {
        let reports: Vec<_> = [1, 2]
            .map(|threads| {
                solve_modulus(
                    &sample,
                    &zro2_elastic(),
                    &EngineParams {
                        numerics: Numerics {
                            threads,
                            ..Numerics::default()
                        },
                        ..EngineParams::default()
                    },
                    &StaticParams {
                        method,
                        tolerance,
                        ..StaticParams::default()
                    },
                )
                .unwrap()
            })
            .into();
        let (a, b) = (&reports[0], &reports[1]);
        assert_eq!(a.e_eff_pa.to_bits(), b.e_eff_pa.to_bits(), "{method:?}");
        assert_eq!(a.nu_eff.to_bits(), b.nu_eff.to_bits(), "{method:?}");
        assert_eq!(a.iterations, b.iterations);
        assert_eq!(a.relative_residual.to_bits(), b.relative_residual.to_bits());
        assert_eq!((a.threads, b.threads), (1, 2));
    }
}

/// Near-incompressible and auxetic automata: the static operator stays positive definite for
/// every ν < ½ (the inner mean-stress system H − ½ D P A Pᵀ has κ ≈ 1/(1 − D)), so CG converges
/// and, the model being Hooke in the bulk, a solid brick gives ν_eff near ν. Measured at base 10:
/// ν 0.45 → 0.4464, 0.49 → 0.4859, 0.499 → 0.4947, −0.5 → −0.4993, E/E0 0.975–1.006.
#[test]
fn extreme_poisson_ratios_converge_to_hooke() {
    let sample = fcc(10.0, 15.0, 0.0, 1);
    for nu in [0.0, 0.45, 0.49, 0.499, -0.5] {
        let m = with_nu(nu);
        let r = solve_modulus(
            &sample,
            &m,
            &EngineParams::default(),
            &StaticParams::default(),
        )
        .unwrap();
        eprintln!(
            "ν {nu}: E/E0 {} ν_eff {} ({} it)",
            r.e_eff_pa / m.young_modulus_pa,
            r.nu_eff,
            r.iterations
        );
        assert!((r.nu_eff - nu).abs() < 0.01, "ν {nu}: ν_eff {}", r.nu_eff);
        let e = r.e_eff_pa / m.young_modulus_pa;
        assert!(e > 0.95 && e < 1.02, "ν {nu}: E/E0 {e}");
    }
}

/// A singular operator is reported as stalled within the stall window instead of running to
/// max_iterations: without a rotation stiffness, automata held by one bond rotate freely (C = 0.1,
/// base 8, seed 2: the residual plateaus at 1.7e-2), and before the stall test the solve ran
/// the default 100 000 iterations before giving up. The same sample with the default stiffness
/// converges (measured: 63 iterations at seed 1).
#[test]
fn a_singular_operator_is_reported_as_stalled_early() {
    let sample = fcc(8.0, 12.0, 0.1, 2);
    let m = zro2_elastic();
    let free_rotations = EngineParams {
        model: InteractionModel {
            rotation_stiffness_factor: 0.0,
            ..InteractionModel::default()
        },
        ..EngineParams::default()
    };
    let err = solve_modulus(&sample, &m, &free_rotations, &StaticParams::default()).unwrap_err();
    match &err {
        CoreError::Stalled {
            iterations, window, ..
        } => assert!(*iterations < 4 * window, "{iterations} iterations"),
        other => panic!("{other}"),
    }
    assert!(
        err.to_string().contains("rotation_stiffness_factor"),
        "{err}"
    );
    let ok = solve_modulus(
        &sample,
        &m,
        &EngineParams::default(),
        &StaticParams::default(),
    );
    assert!(ok.is_ok(), "{:?}", ok.err());
}

#[test]
fn errors_are_typed_and_name_their_key() {
    let sample = fcc(4.0, 6.0, 0.0, 1);
    let m = zro2_elastic();
    let e = EngineParams::default();
    let err = solve_modulus(
        &sample,
        &m,
        &e,
        &StaticParams {
            max_iterations: 3,
            ..StaticParams::default()
        },
    )
    .unwrap_err();
    match &err {
        CoreError::NotConverged {
            method,
            iterations,
            relative_residual,
            ..
        } => {
            assert_eq!(*method, "cg");
            assert_eq!(*iterations, 3);
            assert!(*relative_residual > StaticParams::default().tolerance);
        }
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("after 3 iterations"), "{err}");
    for (params, key) in [
        (
            StaticParams {
                strain: 0.0,
                ..StaticParams::default()
            },
            "static.strain",
        ),
        (
            StaticParams {
                tolerance: f64::NAN,
                ..StaticParams::default()
            },
            "static.tolerance",
        ),
        (
            StaticParams {
                max_iterations: 0,
                ..StaticParams::default()
            },
            "static.max_iterations",
        ),
        (
            StaticParams {
                aggregate_d: 0.5,
                ..StaticParams::default()
            },
            "static.aggregate_d",
        ),
    ] {
        let err = solve_modulus(&sample, &m, &e, &params).unwrap_err();
        assert!(err.to_string().starts_with(key), "{err}");
    }
}

/// The assembled augmented matrix (for direct solvers) is symmetric and its Schur complement on
/// (u, Rθ) is the matrix-free operator (dense check on a small brick, ν = 0.3 and ν = 0).
#[test]
fn assembled_system_matches_the_operator() {
    use nalgebra::{DMatrix, DVector};
    let sample = fcc(3.0, 4.0, 0.0, 1);
    for nu in [0.3, 0.0] {
        let op = StaticOperator::new(&sample, &with_nu(nu), &EngineParams::default()).unwrap();
        let (dim, trip) = op.assembled();
        let nx = op.n_dof();
        assert_eq!(dim, if nu == 0.0 { nx } else { nx + op.n_automata() });
        let mut a = DMatrix::<f64>::zeros(dim, dim);
        for (r, c, v) in trip {
            a[(r, c)] += v;
        }
        let asym = (&a - a.transpose()).amax();
        assert!(asym <= 1e-12 * a.amax(), "asymmetry {asym:e}");
        let s = if dim > nx {
            let axx = a.view((0, 0), (nx, nx));
            let axs = a.view((0, nx), (nx, dim - nx));
            let ass = a.view((nx, nx), (dim - nx, dim - nx)).clone_owned();
            let inv = ass.try_inverse().unwrap();
            axx - axs * inv * axs.transpose()
        } else {
            a.clone()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let v: Vec<f64> = (0..nx).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut kv = vec![0.0; nx];
        op.apply(&v, &mut kv);
        let dense = &s * DVector::from_vec(v);
        let kv = DVector::from_vec(kv);
        let rel = (&dense - &kv).norm() / kv.norm();
        assert!(rel < 1e-10, "ν {nu}: relative difference {rel:e}");
    }
}
