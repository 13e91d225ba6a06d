//! Times the quasi-static methods on solid ZrO2 fcc bricks (height 1.5 × base, d = 1 µm).
//!
//! `cargo run --release -p mca-core --example static_methods -- [--base 20,30,40] [--methods cg,dynamic-relaxation]
//!  [--threads 1] [--tolerance 1e-8] [--max-iterations N] [--nu 0.3] [--rule face-area]
//!  [--predictor two-pass]`
//!
//! Prints one line per (base, method): n, iterations, wall s, E_eff, E_eff/E0, ν_eff, residual.

use mca_core::{EngineParams, Material, StaticMethod, StaticParams, SurfaceRule, solve_modulus};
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
    let methods: Vec<StaticMethod> = get("--methods")
        .unwrap_or_else(|| "cg,dynamic-relaxation".into())
        .split(',')
        .map(|s| StaticMethod::from_name(s).expect("--methods"))
        .collect();
    let threads: usize = get("--threads").map_or(1, |s| s.parse().expect("--threads"));
    let tolerance: f64 = get("--tolerance").map_or(1e-8, |s| s.parse().expect("--tolerance"));
    let max_iterations: usize =
        get("--max-iterations").map_or(200_000, |s| s.parse().expect("--max-iterations"));
    let nu: f64 = get("--nu").map_or(0.3, |s| s.parse().expect("--nu"));
    let rule = get("--rule").map_or(SurfaceRule::FaceArea, |s| {
        SurfaceRule::from_name(&s).expect("--rule")
    });
    let predictor = get("--predictor").map_or(mca_core::Predictor::TwoPass, |s| {
        mca_core::Predictor::from_name(&s).expect("--predictor")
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
        let sample = Sample::build(brick, PoreSpec::default()).expect("sample");
        for &method in &methods {
            let engine = EngineParams {
                threads,
                surface_rule: rule,
                predictor,
                ..EngineParams::default()
            };
            let params = StaticParams {
                tolerance,
                max_iterations,
                method,
                ..StaticParams::default()
            };
            match solve_modulus(&sample, &material, &engine, &params) {
                Ok(r) => println!(
                    "{:<18} {:>5} {:>6} {:>12} {:>10.2} {:>15.6e} {:>6.4} {:>8.4} {:>10.2e} {:>8}",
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
