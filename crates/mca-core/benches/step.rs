//! Throughput of the full step on the paper's fcc bricks (docs/performance.md).
//!
//! `cargo bench -p mca-core`: automaton-steps per second on the 20 µm (base 20, height 30,
//! 16 464 automata, 92 610 pairs) and 40 µm (base 40, height 60) solid bricks, 1 and 2
//! threads, under uniaxial loading with fracture enabled (the production configuration), plus
//! the state's bytes per automaton. Criterion reports time per step; automaton-steps/s =
//! n_automata / (time per step), printed once per configuration.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mca_core::boundary::UniaxialCompression;
use mca_core::{EngineParams, Material, Numerics, Simulation};
use mca_lattice::{BrickSpec, Packing, Sample};

fn loaded(base: f64, height: f64, threads: usize) -> (Simulation, usize) {
    let sample = Sample::solid(BrickSpec {
        packing: Packing::Fcc,
        diameter_m: 1e-6,
        base,
        height,
    })
    .unwrap();
    let material = Material::zro2(2e9);
    let mut sim = Simulation::new(
        &sample,
        &material,
        &EngineParams {
            numerics: Numerics {
                threads,
                ..Numerics::default()
            },
            ..EngineParams::default()
        },
    )
    .unwrap();
    let bc = UniaxialCompression {
        velocity_m_s: 0.5,
        ramp_time_s: 1e-8,
    };
    sim.set_boundary(Box::new(bc), &[&sample.bottom, &sample.top])
        .unwrap();
    // get past the first steps so the arrays hold a realistic state
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let bytes = sim.memory_bytes() / sample.len();
    (sim, bytes)
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(20);
    for (name, base, height) in [("20um", 20.0, 30.0), ("40um", 40.0, 60.0)] {
        for threads in [1, 2] {
            let (mut sim, bytes) = loaded(base, height, threads);
            let n = sim.state().n_automata();
            eprintln!(
                "{name}: {n} automata, {} pairs, {bytes} bytes/automaton, {threads} thread(s)",
                sim.state().n_pairs()
            );
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(name, threads), &threads, |b, _| {
                b.iter(|| sim.step().unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
