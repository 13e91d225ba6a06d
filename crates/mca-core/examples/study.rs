//! Measurement driver for docs/model.md and docs/performance.md (not a product: the CLI is).
//!
//! cargo run --release -p mca-core --example study -- compress base height porosity rule dt_factor v_m_s sigma_c max_strain threads [seed] [predictor] [ramp_factor]
//! cargo run --release -p mca-core --example study -- vibrate base height porosity rule dt_factor steps [predictor] [nu] [rotation_law]

use mca_core::{
    CompressionScene, EngineParams, Material, Predictor, Recorder, Simulation, SurfaceRule,
    run_compression,
};
use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
use rand::{Rng, SeedableRng};

fn arg<T: std::str::FromStr>(a: &[String], i: usize, default: T) -> T {
    a.get(i).and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mode = a.get(1).cloned().unwrap_or_default();
    let base: f64 = arg(&a, 2, 10.0);
    let height: f64 = arg(&a, 3, 15.0);
    let porosity: f64 = arg(&a, 4, 0.0);
    let rule =
        SurfaceRule::from_name(a.get(5).map(|s| s.as_str()).unwrap_or("face-area")).expect("rule");
    let dtf: f64 = arg(&a, 6, 0.5);
    let brick = BrickSpec {
        packing: Packing::Fcc,
        diameter_m: 1e-6,
        base,
        height,
    };
    if mode == "vibrate" {
        let steps: usize = arg(&a, 7, 20000);
        let pred = Predictor::from_name(a.get(8).map(|s| s.as_str()).unwrap_or("two-pass"))
            .expect("predictor");
        let nu: f64 = arg(&a, 9, 0.3);
        let rotation_law = mca_core::RotationLawKind::from_name(
            a.get(10).map(|s| s.as_str()).unwrap_or("paper-eq14"),
        )
        .expect("rotation law");
        let sample = Sample::build(
            brick,
            PoreSpec {
                porosity,
                seed: 2,
                ..PoreSpec::default()
            },
        )
        .unwrap();
        let m = Material {
            young_modulus_pa: 80e9,
            poisson_ratio: nu,
            density_kg_m3: 6000.0,
            strength_pa: f64::INFINITY,
        };
        let p = EngineParams {
            surface_rule: rule,
            dt_factor: dtf,
            predictor: pred,
            rotation_law,
            ..EngineParams::default()
        };
        let mut sim = Simulation::new(&sample, &m, &p).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = sim.state().n_automata();
        for i in 0..n {
            for k in 0..3 {
                sim.state_mut().automata.velocity[i][k] = rng.random_range(-0.17..0.17);
            }
        }
        let x0 = sim.state().automata.position.clone();
        let windows = 6;
        let mut sums = vec![0.0; windows];
        let mut ksum = vec![0.0; windows];
        let mut cnt = vec![0usize; windows];
        for s in 0..steps {
            if let Err(e) = sim.step() {
                println!(
                    "vibrate rule={} dtf={dtf} pred={} nu={nu} N={n}: {e}",
                    rule.name(),
                    pred.name()
                );
                return;
            }
            if s % 10 == 0 {
                let st = &sim.state().automata;
                let mut u = 0.0;
                for i in 0..n {
                    for k in 0..3 {
                        u -= 0.5
                            * (st.force[i][k] * (st.position[i][k] - x0[i][k])
                                + st.torque[i][k] * st.rotation[i][k]);
                    }
                }
                let w = s * windows / steps;
                sums[w] += sim.energy().kinetic_j + u;
                ksum[w] += sim.energy().kinetic_j;
                cnt[w] += 1;
            }
        }
        let e: Vec<f64> = (0..windows)
            .map(|w| sums[w] / cnt[w] as f64 / (sums[0] / cnt[0] as f64))
            .collect();
        let k: Vec<f64> = (0..windows)
            .map(|w| ksum[w] / cnt[w] as f64 / (sums[0] / cnt[0] as f64))
            .collect();
        println!(
            "vibrate rule={} dtf={dtf} pred={} nu={nu} N={n} steps={steps}: E/E0 windows {:.4?} KE/E0 {:.3?}",
            rule.name(),
            pred.name(),
            e,
            k
        );
        return;
    }
    let v: f64 = arg(&a, 7, 0.5);
    let sigc: f64 = arg(&a, 8, f64::INFINITY);
    let max_strain: f64 = arg(&a, 9, 2e-3);
    let threads: usize = arg(&a, 10, 1);
    let seed: u64 = arg(&a, 11, 1);
    let pred = Predictor::from_name(a.get(12).map(|s| s.as_str()).unwrap_or("two-pass"))
        .expect("predictor");
    let ramp_factor: f64 = arg(&a, 13, 10.0);
    let rot: f64 = arg(&a, 14, 1.0);
    let sample = Sample::build(
        brick,
        PoreSpec {
            porosity,
            seed,
            ..PoreSpec::default()
        },
    )
    .unwrap();
    let m = Material::zro2(sigc);
    let p = EngineParams {
        surface_rule: rule,
        dt_factor: dtf,
        predictor: pred,
        threads,
        rotation_stiffness_factor: rot,
        ..EngineParams::default()
    };
    let scene = CompressionScene {
        velocity_m_s: v,
        max_strain,
        ramp_time_s: Some(ramp_factor * sample.loaded_length_m / m.p_wave_speed()),
        ..CompressionScene::default()
    };
    let mut rec = Recorder::default();
    let r = run_compression(&sample, &m, &p, &scene, &mut rec).unwrap();
    let s = &r.summary;
    println!(
        "compress base={base} h={height} C={porosity} rule={} dtf={dtf} v={v} sc={sigc:e} seed={seed}: N={} pairs={} E/E0={:.4} nu={:.4} strength={:.4e} eps_peak={:.4e} eps_fb={:.4e} broken={} steps={} wall={:.2}s rate={:.3e} threads={} bytes/aut={:.0} stop={:?} err={:?}",
        rule.name(),
        s.n_automata,
        s.n_pairs,
        s.e_eff_pa / 80e9,
        s.nu_eff,
        s.strength_pa,
        s.strain_at_peak,
        s.strain_at_first_break,
        s.broken_pairs,
        s.steps,
        s.wall_s,
        s.automaton_steps_per_s,
        s.threads,
        s.memory_bytes_per_automaton,
        r.stop,
        r.error
    );
    let t = r.timers;
    let tot = t.total().as_secs_f64();
    let br: Vec<String> = t
        .breakdown()
        .iter()
        .map(|(n, x)| format!("{n} {:.1}%", 100.0 * x / tot))
        .collect();
    println!("  stages: {}", br.join(", "));
    if std::env::var("ROWS").is_ok() {
        for row in rec.rows.iter().step_by(rec.rows.len().div_ceil(60).max(1)) {
            println!(
                "  {:.5} {:.4e} {} ke={:.3e}",
                row.strain, row.stress_pa, row.broken_pairs, row.kinetic_energy_j
            );
        }
    }
}
