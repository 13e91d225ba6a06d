//! `mca sample [SCENE.toml] [--set KEY=VALUE ...] [--json]`: build the sample of a scene
//! and report its porosity, counts, removed fragments and pore clusters.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
use serde_json::json;

use crate::error::input_error;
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
    let section: SampleSection = scene.section("sample")?;
    let sample = build_sample(&section)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&sample_json(&sample))?);
    } else {
        print_table(&sample, &scene.source);
    }
    Ok(())
}

/// Builds the sample of a `[sample]` section; range errors are input errors naming the key.
pub fn build_sample(section: &SampleSection) -> Result<Sample> {
    let packing = Packing::from_name(&section.packing).ok_or_else(|| {
        input_error(format!(
            "sample.packing = \"{}\" is unknown: allowed values are \"fcc\", \"sc\"",
            section.packing
        ))
    })?;
    let brick = BrickSpec {
        packing,
        diameter_m: section.diameter_m,
        base: section.base,
        height: section.height,
    };
    let pores = PoreSpec {
        porosity: section.porosity,
        seed: section.seed,
        keep_loading_layers: section.keep_loading_layers,
        pore_size: section.pore_size,
        remove_fragments: section.remove_fragments,
    };
    Sample::build(brick, pores).map_err(|e| input_error(e.to_string()))
}

/// The sample's report as JSON (also embedded in run summaries).
pub fn sample_json(sample: &Sample) -> serde_json::Value {
    let r = &sample.report;
    let p = &r.pores;
    json!({
        "packing": sample.brick.packing.name(),
        "diameter_m": sample.brick.diameter_m,
        "base": sample.brick.base,
        "height": sample.brick.height,
        "extent": sample.extent,
        "width_m": sample.nominal_size_m[0],
        "height_m": sample.nominal_size_m[2],
        "nominal_area_m2": sample.nominal_area_m2(),
        "n_sites": r.n_sites,
        "n_pores": r.n_pores,
        "n_fragment_automata": r.n_fragment_automata,
        "n_automata": r.n_automata,
        "n_pairs": r.n_pairs,
        "porosity_target": r.porosity_target,
        "porosity": r.porosity,
        "seed": sample.pores.seed,
        "pore_clusters": {
            "n_clusters": p.n_clusters,
            "largest_cluster": p.largest_cluster,
            "spanning_x": p.spanning_axis[0],
            "spanning_y": p.spanning_axis[1],
            "spanning_z": p.spanning_axis[2],
            "spanning_fraction": p.spanning_fraction,
            "closed_fraction": p.closed_fraction,
            "open_fraction": p.open_fraction,
            "size_distribution": p.size_distribution.iter()
                .map(|&(size, count)| json!({"size": size, "count": count}))
                .collect::<Vec<_>>(),
        },
    })
}

fn print_table(sample: &Sample, source: &str) {
    let r = &sample.report;
    let p = &r.pores;
    let um = 1e6;
    println!("sample of {source}");
    println!("  packing              {}", sample.brick.packing.name());
    println!(
        "  size                 {:.3} x {:.3} x {:.3} µm (extent {} x {} x {})",
        sample.nominal_size_m[0] * um,
        sample.nominal_size_m[1] * um,
        sample.nominal_size_m[2] * um,
        sample.extent[0],
        sample.extent[1],
        sample.extent[2]
    );
    println!("  sites                {}", r.n_sites);
    println!("  pores                {}", r.n_pores);
    println!(
        "  porosity             {:.6} (target {:.6})",
        r.porosity, r.porosity_target
    );
    println!("  fragments removed    {} automata", r.n_fragment_automata);
    println!("  automata             {}", r.n_automata);
    println!("  pairs                {}", r.n_pairs);
    println!(
        "  pore clusters        {} (largest {} sites)",
        p.n_clusters, p.largest_cluster
    );
    let yes = |b: bool| if b { "yes" } else { "no" };
    println!(
        "  spanning x / y / z   {} / {} / {}",
        yes(p.spanning_axis[0]),
        yes(p.spanning_axis[1]),
        yes(p.spanning_axis[2])
    );
    println!(
        "  pore volume          {:.1} % spanning, {:.1} % closed, {:.1} % open (not spanning)",
        100.0 * p.spanning_fraction,
        100.0 * p.closed_fraction,
        100.0 * p.open_fraction
    );
}
