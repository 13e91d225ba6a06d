//! Times the quasi-static methods on ZrO2 fcc bricks (height 1.5 × base, d = 1 µm; solid unless
//! `--porosity`).
//!
//! `cargo run --release -p mca-core --example static_methods -- [--base 20,30,40]
//!  [--methods cg,cg-block-jacobi,dynamic-relaxation,direct] [--threads 1] [--tolerance 1e-7]
//!  [--max-iterations N] [--nu 0.3] [--rule face-area] [--predictor two-pass] [--profile-apply]
//!  [--porosity 0] [--seed 1] [--aggregate 5] [--explicit]`
//!
//! Prints one line per (base, method, aggregate, tolerance): n, iterations, wall s, E_eff,
//! E_eff/E0, ν_eff, residual. `--tolerance` and `--aggregate` (the `cg` coarse aggregate edge in
//! diameters) take lists. `--explicit` first runs the explicit elastic modulus run of
//! `cargo xtask solver-check` (0.5 m/s to 0.4 % strain, no fracture) on the same brick.
//! The method `direct` (example only, not a [`StaticMethod`]) assembles
//! [`StaticOperator::assembled`] and factors it with faer 0.24's sparse Cholesky (LLᵀ for ν = 0,
//! where there is no mean-stress coupling; LDLᵀ of the quasi-definite augmented system in
//! (u, θ, σm) otherwise), AMD ordering, sequential; it prints the factor size too.

use std::time::Instant;

use mca_core::{
    EngineParams, InteractionModel, Material, Numerics, StaticMethod, StaticOperator, StaticParams,
    SurfaceRule, solve_modulus,
};
use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let bases: Vec<f64> = get("--base")
        .unwrap_or_else(|| "20,30,40".into())
        .split(',')
        .map(|s| s.parse().expect("--base"))
        .collect();
    let names = get("--methods").unwrap_or_else(|| "cg,dynamic-relaxation".into());
    let with_direct = names.split(',').any(|s| s == "direct");
    let methods: Vec<StaticMethod> = names
        .split(',')
        .filter(|s| *s != "direct")
        .map(|s| by_name(&StaticMethod::ALL, StaticMethod::name, s, "--methods"))
        .collect();
    let threads: usize = get("--threads").map_or(1, |s| s.parse().expect("--threads"));
    let tolerances: Vec<f64> = get("--tolerance")
        .unwrap_or_else(|| "1e-7".into())
        .split(',')
        .map(|s| s.parse().expect("--tolerance"))
        .collect();
    let max_iterations: usize =
        get("--max-iterations").map_or(200_000, |s| s.parse().expect("--max-iterations"));
    let aggregates: Vec<f64> = get("--aggregate")
        .unwrap_or_else(|| "5".into())
        .split(',')
        .map(|s| s.parse().expect("--aggregate"))
        .collect();
    let porosity: f64 = get("--porosity").map_or(0.0, |s| s.parse().expect("--porosity"));
    let seed: u64 = get("--seed").map_or(1, |s| s.parse().expect("--seed"));
    let nu: f64 = get("--nu").map_or(0.3, |s| s.parse().expect("--nu"));
    let rule = get("--rule").map_or(SurfaceRule::FaceArea, |s| {
        by_name(&SurfaceRule::ALL, SurfaceRule::name, &s, "--rule")
    });
    let predictor = get("--predictor").map_or(mca_core::Predictor::TwoPass, |s| {
        by_name(
            &mca_core::Predictor::ALL,
            mca_core::Predictor::name,
            &s,
            "--predictor",
        )
    });
    let material = Material {
        poisson_ratio: nu,
        ..Material::zro2(f64::INFINITY)
    };
    println!(
        "method              base      n   iterations     wall_s        E_eff_Pa  E/E0     nu_eff   residual  threads"
    );
    for &base in &bases {
        let brick = BrickSpec {
            packing: Packing::Fcc,
            diameter_m: 1e-6,
            base,
            height: 1.5 * base,
        };
        let pores = PoreSpec {
            porosity,
            seed,
            ..PoreSpec::default()
        };
        let sample = Sample::build(brick, pores).expect("sample");
        if args.iter().any(|a| a == "--profile-apply") {
            let engine = EngineParams {
                numerics: Numerics {
                    threads,
                    ..Numerics::default()
                },
                model: InteractionModel {
                    surface_rule: rule,
                    ..InteractionModel::default()
                },
            };
            profile_apply(&sample, &material, &engine);
        }
        if args.iter().any(|a| a == "--explicit") {
            // the explicit elastic modulus run of `cargo xtask solver-check`: 0.5 m/s to 0.4 %
            let engine = EngineParams {
                numerics: Numerics {
                    threads,
                    predictor,
                    ..Numerics::default()
                },
                model: InteractionModel {
                    surface_rule: rule,
                    fracture: mca_core::Fracture::None,
                    ..InteractionModel::default()
                },
            };
            let scene = mca_core::CompressionScene {
                max_strain: 0.004,
                ..mca_core::CompressionScene::default()
            };
            let r = mca_core::run_compression(
                &sample,
                &material,
                &engine,
                &scene,
                &mut mca_core::NoObserver,
            )
            .expect("explicit run");
            println!(
                "{:<18} {:>5} {:>6} {:>12} {:>10.2} {:>15.8e} {:>6.4} {:>8.6} {:>10} {:>8}  steps",
                "explicit",
                base,
                sample.len(),
                r.summary.steps,
                r.summary.wall_s,
                r.summary.e_eff_pa,
                r.summary.e_eff_pa / material.young_modulus_pa,
                r.summary.nu_eff,
                "-",
                threads
            );
        }
        if with_direct {
            let engine = EngineParams {
                numerics: Numerics {
                    threads,
                    predictor,
                    ..Numerics::default()
                },
                model: InteractionModel {
                    surface_rule: rule,
                    ..InteractionModel::default()
                },
            };
            direct(&sample, &material, &engine, base);
        }
        let runs: Vec<(StaticMethod, f64, f64)> = methods
            .iter()
            .flat_map(|&m| {
                let a: Vec<f64> = if m == StaticMethod::Cg {
                    aggregates.clone()
                } else {
                    vec![5.0]
                };
                a.into_iter().map(move |a| (m, a))
            })
            .flat_map(|(m, a)| tolerances.iter().map(move |&t| (m, a, t)))
            .collect();
        for &(method, aggregate_d, tolerance) in &runs {
            let engine = EngineParams {
                numerics: Numerics {
                    threads,
                    predictor,
                    ..Numerics::default()
                },
                model: InteractionModel {
                    surface_rule: rule,
                    ..InteractionModel::default()
                },
            };
            let params = StaticParams {
                tolerance,
                max_iterations,
                method,
                aggregate_d,
                ..StaticParams::default()
            };
            match solve_modulus(&sample, &material, &engine, &params) {
                Ok(r) => println!(
                    "{:<18} {:>5} {:>6} {:>12} {:>10.2} {:>15.8e} {:>6.4} {:>8.6} {:>10.2e} {:>8}  aggregate {aggregate_d} tolerance {tolerance:e}",
                    r.method,
                    base,
                    r.n_automata,
                    r.iterations,
                    r.wall_s,
                    r.e_eff_pa,
                    r.e_eff_pa / material.young_modulus_pa,
                    r.nu_eff,
                    r.relative_residual,
                    r.threads
                ),
                Err(e) => println!(
                    "{:<18} {:>5} {:>6} error: {e}",
                    method.name(),
                    base,
                    sample.len()
                ),
            }
        }
    }
}

/// Parses a name by the enum's own `ALL` and `name()` (no table of the example's own).
fn by_name<T: Copy>(all: &[T], name: fn(T) -> &'static str, s: &str, flag: &str) -> T {
    all.iter()
        .copied()
        .find(|&v| name(v) == s)
        .unwrap_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
            panic!("{flag} {s}: allowed values are {}", names.join(", "))
        })
}

/// The sparse-direct comparison: assemble, pin the rigid modes, factor with faer, solve, check.
fn direct(sample: &Sample, material: &Material, engine: &EngineParams, base: f64) {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
    use faer::linalg::cholesky::llt::factor::LltRegularization;
    use faer::sparse::linalg::cholesky::{SymmetricOrdering, factorize_symbolic_cholesky};
    use faer::sparse::{SparseColMat, Triplet};
    use faer::{Conj, Mat, Par, Side};

    let strain = 1e-4;
    let t0 = Instant::now();
    let op = StaticOperator::new(sample, material, engine).expect("operator");
    let n = op.n_automata();
    let (dim, trip) = op.assembled();
    let coupled = dim > 6 * n;
    let h = sample.loaded_length_m;
    let mut fixed = vec![false; dim];
    let mut x_p = vec![0.0; dim];
    for &a in &sample.bottom {
        fixed[6 * a as usize + 2] = true;
    }
    for &a in &sample.top {
        fixed[6 * a as usize + 2] = true;
        x_p[6 * a as usize + 2] = -strain * h;
    }
    let bc_fixed = fixed.clone();
    // pin the rigid modes: x, y of one bottom automaton, y of another on the same row
    let a0 = sample.bottom[0] as usize;
    let p0 = sample.positions[a0];
    let a1 = sample
        .bottom
        .iter()
        .map(|&a| a as usize)
        .filter(|&a| (sample.positions[a][1] - p0[1]).abs() < 1e-3 * sample.brick.diameter_m)
        .max_by(|&a, &b| {
            let da = (sample.positions[a][0] - p0[0]).abs();
            let db = (sample.positions[b][0] - p0[0]).abs();
            da.total_cmp(&db)
        })
        .expect("a second bottom automaton");
    fixed[6 * a0] = true;
    fixed[6 * a0 + 1] = true;
    fixed[6 * a1 + 1] = true;
    let mut rhs = Mat::<f64>::zeros(dim, 1);
    for &(r, c, v) in &trip {
        rhs[(r, 0)] -= v * x_p[c];
    }
    let mut kept: Vec<Triplet<usize, usize, f64>> = trip
        .iter()
        .filter(|&&(r, c, _)| !fixed[r] && !fixed[c])
        .map(|&(r, c, v)| Triplet::new(r, c, v))
        .collect();
    for d in 0..dim {
        if fixed[d] {
            kept.push(Triplet::new(d, d, 1.0));
            rhs[(d, 0)] = 0.0;
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &kept).expect("matrix");
    let nnz_a = a.compute_nnz();
    let assemble_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let symbolic = factorize_symbolic_cholesky(
        a.symbolic(),
        Side::Lower,
        SymmetricOrdering::Amd,
        Default::default(),
    )
    .expect("symbolic");
    let mut values = vec![0.0f64; symbolic.len_val()];
    let par = Par::Seq;
    let mut buf = MemBuffer::new(
        symbolic
            .factorize_numeric_ldlt_scratch::<f64>(par, Default::default())
            .or(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default())),
    );
    let stack = MemStack::new(&mut buf);
    let mut solve_buf = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
    let solve_stack = MemStack::new(&mut solve_buf);
    let kind;
    let mut factor_s = 0.0;
    let mut solve_s = 0.0;
    if coupled {
        kind = "direct-ldlt";
        let ldlt = symbolic
            .factorize_numeric_ldlt(
                &mut values,
                a.as_ref(),
                Side::Lower,
                LdltRegularization::default(),
                par,
                stack,
                Default::default(),
            )
            .expect("ldlt");
        factor_s = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        ldlt.solve_in_place_with_conj(Conj::No, rhs.as_mut(), par, solve_stack);
        solve_s += t2.elapsed().as_secs_f64();
    } else {
        kind = "direct-llt";
        let llt = symbolic
            .factorize_numeric_llt(
                &mut values,
                a.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                par,
                stack,
                Default::default(),
            )
            .expect("llt");
        factor_s = factor_s.max(t1.elapsed().as_secs_f64());
        let t2 = Instant::now();
        llt.solve_in_place_with_conj(Conj::No, rhs.as_mut(), par, solve_stack);
        solve_s += t2.elapsed().as_secs_f64();
    }
    // check with the matrix-free operator
    let x: Vec<f64> = (0..6 * n).map(|d| x_p[d] + rhs[(d, 0)]).collect();
    let mut y = vec![0.0; 6 * n];
    op.apply(&x, &mut y);
    let mut b = vec![0.0; 6 * n];
    op.apply(&x_p[..6 * n], &mut b);
    let (mut r2, mut b2) = (0.0, 0.0);
    for d in 0..6 * n {
        if !bc_fixed[d] {
            r2 += y[d] * y[d];
            b2 += b[d] * b[d];
        }
    }
    let top: f64 = sample.top.iter().map(|&a| -y[6 * a as usize + 2]).sum();
    let e = top / sample.nominal_area_m2() / strain;
    println!(
        "{:<18} {:>5} {:>6} {:>12} {:>10.2} {:>15.6e} {:>6.4} {:>8} {:>10.2e} {:>8}   dim {dim}, nnz(A) {nnz_a}, nnz(L) {}, assemble {assemble_s:.2} s, factor {factor_s:.2} s, solve {solve_s:.3} s",
        kind,
        base,
        n,
        1,
        t0.elapsed().as_secs_f64(),
        e,
        e / material.young_modulus_pa,
        "-",
        (r2 / b2).sqrt(),
        1,
        symbolic.len_val(),
    );
}

/// Times operator applications on a smooth field: with the coupling, and with D = 0 (ν = 0).
fn profile_apply(sample: &Sample, material: &Material, engine: &EngineParams) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(engine.numerics.threads)
        .build()
        .expect("pool");
    for m in [
        *material,
        Material {
            poisson_ratio: 0.0,
            ..*material
        },
    ] {
        let op = StaticOperator::new(sample, &m, engine).expect("operator");
        let x: Vec<f64> = (0..op.n_dof())
            .map(|d| 1e-9 * ((d as f64) * 0.37).sin())
            .collect();
        let mut y = vec![0.0; op.n_dof()];
        let reps = 10;
        let t = Instant::now();
        let inner: usize = pool.install(|| (0..reps).map(|_| op.apply_counting(&x, &mut y)).sum());
        println!(
            "apply ν = {}: {:.2} ms per application, {} inner mean-stress iterations each",
            m.poisson_ratio,
            1e3 * t.elapsed().as_secs_f64() / reps as f64,
            inner / reps
        );
    }
}
