//! Measurement driver for docs/model.md and docs/performance.md (not a product: the CLI is).
//!
//! `cargo run --release -p mca-core --example study -- compress --base 20 --height 30 --max-strain 6e-4`
//! `cargo run --release -p mca-core --example study -- vibrate --base 6 --height 9 --dt-factor 0.5 --steps 6000`
//!
//! `--help` lists every flag with its default.

use clap::{Parser, Subcommand};
use mca_core::{
    CompressionScene, EngineParams, InteractionModel, Material, Numerics, Predictor, Recorder,
    RotationLawKind, Simulation, SurfaceRule, run_compression,
};
use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
use rand::{Rng, SeedableRng};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    mode: Mode,
}

/// The brick and the engine knobs both modes share.
#[derive(clap::Args)]
struct Common {
    /// Side of the square base, units of d.
    #[arg(long, default_value_t = 10.0)]
    base: f64,
    /// Height, units of d.
    #[arg(long, default_value_t = 15.0)]
    height: f64,
    /// Porosity C.
    #[arg(long, default_value_t = 0.0)]
    porosity: f64,
    /// Free-surface rule (engine.surface_rule names).
    #[arg(long, default_value = "face-area", value_parser = parse_surface_rule)]
    rule: SurfaceRule,
    /// dt = dt_factor · R / c_p.
    #[arg(long, default_value_t = 0.5)]
    dt_factor: f64,
    /// Mean-stress predictor (engine.predictor names).
    #[arg(long, default_value = "two-pass", value_parser = parse_predictor)]
    predictor: Predictor,
}

#[derive(Subcommand)]
enum Mode {
    /// Uniaxial compression of a ZrO2 brick: modulus, strength, throughput and stage breakdown.
    Compress {
        #[command(flatten)]
        common: Common,
        /// Top-layer velocity, m/s.
        #[arg(long, default_value_t = 0.5)]
        velocity: f64,
        /// Strength σc, Pa (inf: no fracture).
        #[arg(long, default_value_t = f64::INFINITY)]
        strength: f64,
        #[arg(long, default_value_t = 2e-3)]
        max_strain: f64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Seed of the pore placement.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Velocity ramp time in units of h/c_p.
        #[arg(long, default_value_t = 10.0)]
        ramp_factor: f64,
        /// Factor on the relative-rotation stiffness.
        #[arg(long, default_value_t = 1.0)]
        rotation_factor: f64,
        /// Print the loading diagram (about 60 rows).
        #[arg(long)]
        rows: bool,
    },
    /// Undamped free vibration from random velocities: total energy per window against the first.
    Vibrate {
        #[command(flatten)]
        common: Common,
        #[arg(long, default_value_t = 20000)]
        steps: usize,
        /// Poisson's ratio ν.
        #[arg(long, default_value_t = 0.3)]
        nu: f64,
        /// Relative-rotation law (engine.rotation_law names).
        #[arg(long, default_value = "paper-eq14", value_parser = parse_rotation_law)]
        rotation_law: RotationLawKind,
    },
}

/// Parses a scene name by the enum's own names (its `ALL` and `name()`), so the example has no
/// table of its own.
fn by_name<T: Copy>(all: &[T], name: fn(T) -> &'static str, s: &str) -> Result<T, String> {
    all.iter().copied().find(|&v| name(v) == s).ok_or_else(|| {
        let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
        format!("allowed values: {}", names.join(", "))
    })
}
fn parse_surface_rule(s: &str) -> Result<SurfaceRule, String> {
    by_name(&SurfaceRule::ALL, SurfaceRule::name, s)
}
fn parse_predictor(s: &str) -> Result<Predictor, String> {
    by_name(&Predictor::ALL, Predictor::name, s)
}
fn parse_rotation_law(s: &str) -> Result<RotationLawKind, String> {
    by_name(&RotationLawKind::ALL, RotationLawKind::name, s)
}

fn main() {
    let cli = Cli::parse();
    let common = match &cli.mode {
        Mode::Compress { common, .. } | Mode::Vibrate { common, .. } => common,
    };
    let (base, height, porosity, rule, dtf, pred) = (
        common.base,
        common.height,
        common.porosity,
        common.rule,
        common.dt_factor,
        common.predictor,
    );
    let brick = BrickSpec {
        packing: Packing::Fcc,
        diameter_m: 1e-6,
        base,
        height,
    };
    if let Mode::Vibrate {
        steps,
        nu,
        rotation_law,
        ..
    } = cli.mode
    {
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
            numerics: Numerics {
                dt_factor: dtf,
                predictor: pred,
                ..Numerics::default()
            },
            model: InteractionModel {
                surface_rule: rule,
                rotation_law,
                ..InteractionModel::default()
            },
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
    let Mode::Compress {
        velocity: v,
        strength: sigc,
        max_strain,
        threads,
        seed,
        ramp_factor,
        rotation_factor: rot,
        rows,
        ..
    } = cli.mode
    else {
        unreachable!("the vibrate mode returned above")
    };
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
        numerics: Numerics {
            dt_factor: dtf,
            predictor: pred,
            threads,
            ..Numerics::default()
        },
        model: InteractionModel {
            surface_rule: rule,
            rotation_stiffness_factor: rot,
            ..InteractionModel::default()
        },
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
    if rows {
        for row in rec.rows.iter().step_by(rec.rows.len().div_ceil(60).max(1)) {
            println!(
                "  {:.5} {:.4e} {} ke={:.3e}",
                row.strain, row.stress_pa, row.broken_pairs, row.kinetic_energy_j
            );
        }
    }
}
