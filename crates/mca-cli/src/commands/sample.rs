//! `mca sample [SCENE.toml] [--set KEY=VALUE ...] [--json]`: build the sample of a scene
//! and report its porosity, counts, removed fragments and pore clusters.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use mca_lattice::Sample;

use crate::job::{SampleSummary, build_sample};
use crate::scene::{SampleSection, Scene};

#[derive(Args)]
pub struct SampleArgs {
    /// Scene file (TOML). Without it, the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. `--set sample.porosity=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn execute(args: SampleArgs) -> Result<()> {
    let mut scene = Scene::load(args.scene.as_deref())?;
    scene.apply_sets(&args.sets)?;
    scene.check_present_sections()?;
    let section: SampleSection = scene.section("sample")?;
    let sample = build_sample(&section)?;
    if args.json {
        crate::outln!("{}", serde_json::to_string_pretty(&sample_json(&sample))?);
    } else {
        print_table(&sample, &scene.source);
    }
    Ok(())
}

/// The sample's report as JSON (the `sample` object of run summaries).
pub fn sample_json(sample: &Sample) -> serde_json::Value {
    serde_json::to_value(SampleSummary::of(sample)).unwrap_or(serde_json::Value::Null)
}

fn print_table(sample: &Sample, source: &str) {
    let r = &sample.report;
    let p = &r.pores;
    let um = 1e6;
    crate::outln!("sample of {source}");
    crate::outln!("  packing              {}", sample.brick.packing.name());
    crate::outln!(
        "  size                 {:.3} x {:.3} x {:.3} µm (extent {} x {} x {})",
        sample.nominal_size_m[0] * um,
        sample.nominal_size_m[1] * um,
        sample.nominal_size_m[2] * um,
        sample.extent[0],
        sample.extent[1],
        sample.extent[2]
    );
    crate::outln!("  sites                {}", r.n_sites);
    crate::outln!("  pores                {}", r.n_pores);
    crate::outln!(
        "  porosity             {:.6} (target {:.6})",
        r.porosity,
        r.porosity_target
    );
    crate::outln!("  fragments removed    {} automata", r.n_fragment_automata);
    crate::outln!("  automata             {}", r.n_automata);
    crate::outln!("  pairs                {}", r.n_pairs);
    crate::outln!(
        "  pore clusters        {} (largest {} sites)",
        p.n_clusters,
        p.largest_cluster
    );
    let yes = |b: bool| if b { "yes" } else { "no" };
    crate::outln!(
        "  spanning x / y / z   {} / {} / {}",
        yes(p.spanning_axis[0]),
        yes(p.spanning_axis[1]),
        yes(p.spanning_axis[2])
    );
    crate::outln!(
        "  pore volume          {:.1} % spanning, {:.1} % closed, {:.1} % open (not spanning)",
        100.0 * p.spanning_fraction,
        100.0 * p.closed_fraction,
        100.0 * p.open_fraction
    );
}
