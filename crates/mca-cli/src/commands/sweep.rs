//! `mca sweep SWEEP.toml [--out DIR] [--shard I/N] [--aggregate] [--emit-slurm]`: many runs of
//! one base scene over a grid of any scene keys, each result written atomically to its own file,
//! resumable, shardable across machines, and aggregated into one CSV and one JSON.
//!
//! A sweep file:
//!
//! ```toml
//! scene = "../configs/default.toml"   # the base scene, relative to this file (or an inline [scene] table)
//! fields = ["e_eff_pa", "strength_pa"] # summary fields of the aggregate (default: a standard set)
//! [grid]                               # every combination of these values is one run
//! "sample.porosity" = [0.0, 0.1, 0.2]
//! "sample.seed" = [1, 2, 3]
//! [[sizes]]                            # optional: brick size by porosity (as the paper presets)
//! max_porosity = 0.15
//! base = 8
//! height = 12
//! ```
//!
//! Runs are numbered in the order of the grid (keys in sorted order, the last key fastest); a
//! shard I of N takes the runs whose number is I modulo N, the same on every machine. Without
//! `--shard`, a Slurm array task takes its shard from `SLURM_ARRAY_TASK_ID`, `_MIN` and `_COUNT`.
//! Owns: the sweep file, run ids, shards, the aggregate files, the sbatch scripts. The running
//! and skipping of runs is [`crate::sweep`]'s.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use serde::Deserialize;

use crate::error::input_error;
use crate::output::atomic::write_atomic;
use crate::output::checkpoint::CheckpointEvery;
use crate::scene::Scene;
use crate::sweep::{
    RunSpec, SweepOptions, SweepResult, csv_cell, read_result, result_path, run_sweep,
    summary_field,
};

#[derive(Args)]
pub struct SweepArgs {
    /// The sweep file (TOML): base scene, grid, optional sizes and fields.
    pub sweep: PathBuf,
    /// Output directory: `runs/<id>.json` (+ `.csv`), aggregate.csv, aggregate.json, sweep.toml.
    #[arg(long, default_value = "mca-sweep")]
    pub out: PathBuf,
    /// Run only shard I of N (0-based), e.g. `--shard 0/3`; the same runs on every machine.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Do not run anything: merge the results in DIR into aggregate.csv / aggregate.json (after
    /// the shards of a sweep finished). Missing runs are listed and make the exit code 1.
    #[arg(long)]
    pub aggregate: bool,
    /// Write DIR/slurm/array.sbatch (one array task per shard), DIR/slurm/aggregate.sbatch and
    /// DIR/slurm/submit.sh (submits both, the aggregate after the array), then stop.
    #[arg(long, value_name = "SHARDS")]
    pub emit_slurm: Option<usize>,
    /// Runs at the same time (default: all cores).
    #[arg(long)]
    pub parallel: Option<usize>,
    /// Checkpoint each explicit run every STEPS steps or TIME of wall clock (as `mca run
    /// --checkpoint-every`), so that a sweep (or an array task) killed in a long run continues
    /// that run where it was when started again.
    #[arg(long, value_name = "STEPS|TIME")]
    pub checkpoint_every: Option<String>,
}

/// The summary fields of the aggregate when the sweep file names none.
const DEFAULT_FIELDS: &[&str] = &[
    "complete",
    "solver",
    "stop_reason",
    "e_eff_pa",
    "e_eff_rel",
    "nu_eff",
    "strength_pa",
    "max_stress_pa",
    "strain_at_peak",
    "peak_passed",
    "porosity",
    "n_automata",
    "steps",
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// A path (relative to the sweep file) or an inline scene table.
    scene: Option<SceneRef>,
    grid: toml::Table,
    #[serde(default)]
    sizes: Vec<SizeRule>,
    fields: Option<Vec<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum SceneRef {
    Path(String),
    Inline(toml::Table),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SizeRule {
    max_porosity: f64,
    base: f64,
    height: f64,
}

/// A sweep resolved: its base scene, its runs (id, overrides, grid values) and fields.
pub struct Sweep {
    pub base: Scene,
    pub runs: Vec<RunSpec>,
    /// Per run: (grid key, value as TOML text), in the grid's key order.
    pub values: Vec<Vec<(String, String)>>,
    pub keys: Vec<String>,
    pub fields: Vec<String>,
    /// The sweep as resolved, written to DIR/sweep.toml: another sweep's directory is refused.
    pub identity: String,
}

impl Sweep {
    /// Reads and resolves a sweep file; every combination is resolved and checked (through
    /// the sweep's own validation) before anything runs.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| input_error(format!("cannot read sweep file {}: {e}", path.display())))?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| {
            input_error(format!(
                "sweep file {}: {}",
                path.display(),
                e.message().trim()
            ))
        })?;
        let base = match &file.scene {
            None => Scene::load(None)?,
            Some(SceneRef::Path(p)) => {
                let dir = path.parent().unwrap_or(Path::new("."));
                Scene::load(Some(&dir.join(p)))?
            }
            Some(SceneRef::Inline(t)) => Scene::parse(
                &toml::to_string(t).map_err(anyhow::Error::new)?,
                format!("{} [scene]", path.display()),
            )?,
        };
        if file.grid.is_empty() {
            return Err(input_error(format!(
                "sweep file {}: [grid] is empty: give at least one key with a list of values",
                path.display()
            )));
        }
        let mut keys = Vec::new();
        let mut lists: Vec<Vec<String>> = Vec::new();
        for (key, value) in &file.grid {
            let toml::Value::Array(items) = value else {
                return Err(input_error(format!(
                    "sweep grid `{key}` must be a list of values, e.g. [0.0, 0.1]"
                )));
            };
            if items.is_empty() {
                return Err(input_error(format!(
                    "sweep grid `{key}` is an empty list: nothing to run"
                )));
            }
            if !key.contains('.') {
                return Err(input_error(format!(
                    "sweep grid `{key}` must be a scene key SECTION.KEY (quote it: \"sample.porosity\")"
                )));
            }
            keys.push(key.clone());
            lists.push(items.iter().map(toml::Value::to_string).collect());
        }
        if !file.sizes.is_empty() && !keys.iter().any(|k| k == "sample.porosity") {
            return Err(input_error(
                "sweep [[sizes]] choose the brick by porosity: the grid must have \"sample.porosity\"",
            ));
        }
        let total: usize = lists.iter().map(Vec::len).product();
        let mut runs = Vec::with_capacity(total);
        let mut values = Vec::with_capacity(total);
        for index in 0..total {
            // mixed radix, the last key fastest
            let mut rest = index;
            let mut picks = vec![0; lists.len()];
            for k in (0..lists.len()).rev() {
                picks[k] = rest % lists[k].len();
                rest /= lists[k].len();
            }
            let row: Vec<(String, String)> = keys
                .iter()
                .zip(&picks)
                .zip(&lists)
                .map(|((key, &p), list)| (key.clone(), list[p].clone()))
                .collect();
            let mut sets: Vec<String> = row.iter().map(|(k, v)| format!("{k}={v}")).collect();
            if let Some((_, c)) = row.iter().find(|(k, _)| k == "sample.porosity")
                && let Some(rule) = size_for(&file.sizes, c)?
            {
                sets.push(format!("sample.base={}", rule.base));
                sets.push(format!("sample.height={}", rule.height));
            }
            runs.push(RunSpec {
                id: run_id(index, &row),
                sets,
            });
            values.push(row);
        }
        let fields = file
            .fields
            .unwrap_or_else(|| DEFAULT_FIELDS.iter().map(|s| s.to_string()).collect());
        let identity = format!(
            "# the sweep this directory holds (resolved); a different sweep is refused here\n{}",
            toml::to_string(&identity_table(&base, &runs)).map_err(anyhow::Error::new)?
        );
        Ok(Sweep {
            base,
            runs,
            values,
            keys,
            fields,
            identity,
        })
    }

    /// The runs of shard `index` of `count`.
    pub fn shard(&self, index: usize, count: usize) -> Vec<RunSpec> {
        self.runs
            .iter()
            .enumerate()
            .filter(|(k, _)| k % count == index)
            .map(|(_, r)| r.clone())
            .collect()
    }
}

/// The base scene and every run's id and overrides, as TOML (which, unlike JSON, keeps `inf`).
fn identity_table(base: &Scene, runs: &[RunSpec]) -> toml::Table {
    let runs: Vec<toml::Value> = runs
        .iter()
        .map(|r| {
            let mut t = toml::Table::new();
            t.insert("id".into(), r.id.clone().into());
            t.insert(
                "sets".into(),
                toml::Value::Array(r.sets.iter().map(|s| s.clone().into()).collect()),
            );
            t.into()
        })
        .collect();
    let mut t = toml::Table::new();
    t.insert("base_scene".into(), base.table.clone().into());
    t.insert("runs".into(), toml::Value::Array(runs));
    t
}

fn size_for<'a>(sizes: &'a [SizeRule], porosity: &str) -> Result<Option<&'a SizeRule>> {
    if sizes.is_empty() {
        return Ok(None);
    }
    let c: f64 = porosity.parse().map_err(|_| {
        input_error(format!(
            "sweep grid `sample.porosity` = {porosity} is not a number"
        ))
    })?;
    sizes
        .iter()
        .find(|r| c <= r.max_porosity)
        .map(Some)
        .ok_or_else(|| {
            input_error(format!(
                "sweep [[sizes]]: no rule covers sample.porosity = {c} (raise the last max_porosity)"
            ))
        })
}

/// A file-name-safe id that says what the run is: its number and its grid values.
fn run_id(index: usize, row: &[(String, String)]) -> String {
    let mut id = format!("r{index:04}");
    for (key, value) in row {
        let name = key.rsplit('.').next().unwrap_or(key);
        let value: String = value
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        id.push_str(&format!("-{name}{value}"));
    }
    id
}

/// `I/N` from the flag, else from a Slurm array task's environment, else None (all runs).
fn shard_of(flag: Option<&str>) -> Result<Option<(usize, usize)>> {
    let parse = |i: &str, n: &str, what: &str| -> Result<(usize, usize)> {
        let (i, n): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| input_error(format!("{what}: `{i}` is not a shard index")))?,
            n.trim()
                .parse()
                .map_err(|_| input_error(format!("{what}: `{n}` is not a shard count")))?,
        );
        if n == 0 || i >= n {
            return Err(input_error(format!(
                "{what}: shard {i} of {n} does not exist (I must be in 0..N, N >= 1)"
            )));
        }
        Ok((i, n))
    };
    if let Some(s) = flag {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| input_error(format!("--shard {s}: must be I/N, e.g. 0/3")))?;
        return parse(i, n, &format!("--shard {s}")).map(Some);
    }
    match (
        std::env::var("SLURM_ARRAY_TASK_ID"),
        std::env::var("SLURM_ARRAY_TASK_COUNT"),
    ) {
        (Ok(id), Ok(count)) => {
            let min: usize = std::env::var("SLURM_ARRAY_TASK_MIN")
                .ok()
                .and_then(|m| m.parse().ok())
                .unwrap_or(0);
            let id: usize = id
                .parse()
                .map_err(|_| input_error(format!("SLURM_ARRAY_TASK_ID = {id} is not a number")))?;
            let index = id.checked_sub(min).ok_or_else(|| {
                input_error(format!(
                    "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            parse(&index.to_string(), &count, "the Slurm array task").map(Some)
        }
        _ => Ok(None),
    }
}

/// Claims DIR for this sweep: its `sweep.toml` must be this sweep's (or absent).
fn claim(dir: &Path, sweep: &Sweep) -> Result<()> {
    std::fs::create_dir_all(dir.join("runs")).map_err(|e| {
        input_error(format!(
            "--out {}: cannot create directory: {e}",
            dir.display()
        ))
    })?;
    let path = dir.join("sweep.toml");
    match std::fs::read_to_string(&path) {
        Ok(existing) if existing != sweep.identity => Err(input_error(format!(
            "--out {}: the directory holds another sweep (its sweep.toml differs: another base \
             scene, grid or sizes); use another --out",
            dir.display()
        ))),
        Ok(_) => Ok(()),
        Err(_) => write_atomic(&path, sweep.identity.as_bytes())
            .with_context(|| format!("writing {}", path.display())),
    }
}

/// Resolves every run of the sweep (all shards), so that a bad value fails before anything
/// runs, naming the run (its id carries the combination) and the key.
fn validate_all(sweep: &Sweep) -> Result<()> {
    for run in &sweep.runs {
        let mut scene = sweep.base.clone();
        scene.apply_sets(&run.sets)?;
        crate::scene::ResolvedRun::from_scene(&scene)
            .with_context(|| format!("sweep run `{}` ({})", run.id, run.sets.join(" ")))?;
    }
    Ok(())
}

pub fn execute(args: SweepArgs) -> Result<()> {
    let sweep = Sweep::load(&args.sweep)?;
    let shard = shard_of(args.shard.as_deref())?;
    let checkpoint_every = args
        .checkpoint_every
        .as_deref()
        .map(CheckpointEvery::parse)
        .transpose()?;
    validate_all(&sweep)?;
    if let Some(shards) = args.emit_slurm {
        return emit_slurm(&args, &sweep, shards);
    }
    if args.aggregate {
        claim_existing(&args.out, &sweep)?;
        return aggregate(&args.out, &sweep);
    }
    claim(&args.out, &sweep)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let options = SweepOptions {
        parallel_runs: args.parallel.unwrap_or(cores).max(1),
        threads_per_run: 1,
        progress: true,
        checkpoint_every,
    };
    let runs = match shard {
        Some((i, n)) => sweep.shard(i, n),
        None => sweep.runs.clone(),
    };
    eprintln!(
        "sweep {}: {} runs{} into {}",
        args.sweep.display(),
        runs.len(),
        shard.map_or(String::new(), |(i, n)| format!(
            " (shard {i} of {n}, of {} in all)",
            sweep.runs.len()
        )),
        args.out.display()
    );
    let results = run_sweep(&sweep.base, &runs, &args.out, &options)?;
    let failed = results.iter().filter(|r| r.complete().is_none()).count();
    if shard.is_none() {
        aggregate(&args.out, &sweep)?;
    }
    if failed > 0 {
        anyhow::bail!(
            "{failed} of {} runs did not complete (rerun the sweep to retry them)",
            runs.len()
        );
    }
    Ok(())
}

fn claim_existing(dir: &Path, sweep: &Sweep) -> Result<()> {
    match std::fs::read_to_string(dir.join("sweep.toml")) {
        Ok(existing) if existing == sweep.identity => Ok(()),
        Ok(_) => Err(input_error(format!(
            "--aggregate: {} holds another sweep (its sweep.toml differs from {})",
            dir.display(),
            "this sweep file"
        ))),
        Err(_) => Err(input_error(format!(
            "--aggregate: {} holds no sweep (no sweep.toml): run the sweep or its shards first",
            dir.display()
        ))),
    }
}

/// Writes aggregate.csv (run_id, the grid values, the fields) and aggregate.json (the same
/// per run with the overrides) from the result files; the rows are the same whichever shards
/// produced them. Missing or incomplete runs are listed and make it an error.
fn aggregate(dir: &Path, sweep: &Sweep) -> Result<()> {
    let results: Vec<SweepResult> = sweep
        .runs
        .iter()
        .map(|r| SweepResult {
            run_id: r.id.clone(),
            summary: read_result(&result_path(dir, &r.id)).filter(|s| {
                s.run_id.as_deref() == Some(r.id.as_str()) && s.overrides.as_ref() == Some(&r.sets)
            }),
        })
        .collect();
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(
        std::iter::once("run_id")
            .chain(sweep.keys.iter().map(String::as_str))
            .chain(sweep.fields.iter().map(String::as_str)),
    )?;
    let mut rows_json = Vec::new();
    for ((run, result), row) in sweep.runs.iter().zip(&results).zip(&sweep.values) {
        let value = result
            .summary
            .as_ref()
            .and_then(|s| serde_json::to_value(s).ok())
            .unwrap_or(serde_json::Value::Null);
        let mut record = vec![run.id.clone()];
        record.extend(row.iter().map(|(_, v)| v.trim_matches('"').to_string()));
        let mut fields = serde_json::Map::new();
        for f in &sweep.fields {
            let v = summary_field(&value, f);
            record.push(csv_cell(v));
            fields.insert(f.clone(), v.clone());
        }
        csv.write_record(&record)?;
        rows_json.push(serde_json::json!({
            "run_id": run.id,
            "parameters": row.iter().map(|(k, v)| (k.clone(), toml_text_to_json(v))).collect::<serde_json::Map<_, _>>(),
            "overrides": run.sets,
            "fields": fields,
        }));
    }
    let bytes = csv.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    write_atomic(&dir.join("aggregate.csv"), &bytes)
        .with_context(|| format!("writing {}", dir.join("aggregate.csv").display()))?;
    let missing: Vec<&str> = results
        .iter()
        .filter(|r| r.complete().is_none())
        .map(|r| r.run_id.as_str())
        .collect();
    let json = serde_json::json!({ "runs": rows_json, "missing_or_incomplete": missing });
    write_atomic(
        &dir.join("aggregate.json"),
        format!("{json:#}\n").as_bytes(),
    )
    .with_context(|| format!("writing {}", dir.join("aggregate.json").display()))?;
    eprintln!(
        "aggregate of {} runs: {} and {}",
        sweep.runs.len(),
        dir.join("aggregate.csv").display(),
        dir.join("aggregate.json").display()
    );
    if !missing.is_empty() {
        anyhow::bail!(
            "{} of {} runs are missing or incomplete (their rows are empty): {}",
            missing.len(),
            sweep.runs.len(),
            missing.join(", ")
        );
    }
    Ok(())
}

/// A grid value (TOML text) as JSON, read as `--set` reads it.
fn toml_text_to_json(text: &str) -> serde_json::Value {
    serde_json::to_value(crate::scene::parse_value(text))
        .unwrap_or_else(|_| serde_json::Value::String(text.to_string()))
}

/// The sbatch scripts of a sharded sweep: an array of `shards` tasks and an aggregate job that
/// waits for the whole array.
fn emit_slurm(args: &SweepArgs, sweep: &Sweep, shards: usize) -> Result<()> {
    if shards == 0 || shards > sweep.runs.len() {
        return Err(input_error(format!(
            "--emit-slurm {shards}: must be in 1..={} (the sweep's runs)",
            sweep.runs.len()
        )));
    }
    let dir = args.out.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mca = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("mca"));
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    std::fs::create_dir_all(&args.out)?;
    let (sweep_file, out) = (abs(&args.sweep), abs(&args.out));
    let array = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=mca-sweep\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={out}/slurm/shard-%a.log\n\
         # one array task per shard: mca takes its shard from SLURM_ARRAY_TASK_ID / _COUNT\n\
         exec {mca} sweep {sweep_file} --out {out} --parallel 1{checkpoints}\n",
        last = shards - 1,
        // a task killed by its time limit and resubmitted continues its run
        checkpoints = match args.checkpoint_every.as_deref() {
            Some(e) => format!(
                " --checkpoint-every {}",
                CheckpointEvery::parse(e)?.as_flag()
            ),
            None => String::new(),
        },
        mca = mca.display(),
        sweep_file = sweep_file.display(),
        out = out.display(),
    );
    let aggregate = format!(
        "#!/bin/bash\n\
         #SBATCH --job-name=mca-aggregate\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --output={out}/slurm/aggregate.log\n\
         exec {mca} sweep {sweep_file} --out {out} --aggregate\n",
        mca = mca.display(),
        sweep_file = sweep_file.display(),
        out = out.display(),
    );
    let submit = format!(
        "#!/bin/bash\n\
         # submits the array, then the aggregate once every array task has ended\n\
         set -euo pipefail\n\
         cd \"$(dirname \"$0\")\"\n\
         array=$(sbatch --parsable array.sbatch)\n\
         sbatch --parsable --dependency=afterany:${{array}} aggregate.sbatch\n\
         echo \"array job ${{array}}; results in {out}\"\n",
        out = out.display()
    );
    for (name, text) in [
        ("array.sbatch", array),
        ("aggregate.sbatch", aggregate),
        ("submit.sh", submit),
    ] {
        write_atomic(&dir.join(name), text.as_bytes())
            .with_context(|| format!("writing {}", dir.join(name).display()))?;
    }
    claim(&args.out, sweep)?;
    crate::outln!(
        "wrote {}/{{array.sbatch,aggregate.sbatch,submit.sh}}: {} runs in {shards} array tasks; submit with `bash {}/submit.sh`",
        dir.display(),
        sweep.runs.len(),
        dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn sweep_text(grid: &str) -> String {
        format!(
            "[scene]\n{}\n[grid]\n{grid}\n",
            crate::sweep::tests::TINY
                .lines()
                .map(|l| {
                    if let Some(section) = l.strip_prefix('[') {
                        format!("[scene.{section}")
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        )
    }

    #[test]
    fn the_grid_is_every_combination_in_a_fixed_order_and_shards_partition_it() {
        let dir = std::env::temp_dir().join(format!("mca-sweepfile-{}", std::process::id()));
        let path = write(
            &dir,
            "s.toml",
            &sweep_text("\"sample.porosity\" = [0.0, 0.1]\n\"sample.seed\" = [1, 2, 3]"),
        );
        let s = Sweep::load(&path).unwrap();
        assert_eq!(s.runs.len(), 6);
        assert_eq!(s.runs[0].id, "r0000-porosity0.0-seed1");
        assert_eq!(s.runs[5].id, "r0005-porosity0.1-seed3");
        assert_eq!(s.runs[4].sets, vec!["sample.porosity=0.1", "sample.seed=2"]);
        let mut all: Vec<String> = (0..4).flat_map(|i| s.shard(i, 4)).map(|r| r.id).collect();
        all.sort();
        let mut ids: Vec<String> = s.runs.iter().map(|r| r.id.clone()).collect();
        ids.sort();
        assert_eq!(all, ids, "the shards partition the runs");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_sweep_files_and_shards_are_refused() {
        let dir = std::env::temp_dir().join(format!("mca-sweepbad-{}", std::process::id()));
        for (grid, needle) in [
            ("\"sample.porosity\" = []", "empty list"),
            ("\"sample.porosity\" = 0.1", "must be a list"),
            ("porosity = [0.1]", "SECTION.KEY"),
        ] {
            let path = write(&dir, "bad.toml", &sweep_text(grid));
            let err = Sweep::load(&path).err().expect(grid).to_string();
            assert!(err.contains(needle), "{grid}: {err}");
        }
        let path = write(&dir, "bad.toml", "grid = 3\n");
        assert!(Sweep::load(&path).is_err());
        let path = write(
            &dir,
            "bad.toml",
            "[grid]\n\"sample.porosity\" = [0.1]\n[extra]\n",
        );
        assert!(Sweep::load(&path).is_err());
        for shard in ["3/3", "0/0", "a/2", "1"] {
            let err = shard_of(Some(shard)).unwrap_err();
            assert_eq!(crate::error::exit_code(&err), 2, "{shard}");
        }
        assert_eq!(shard_of(Some("2/3")).unwrap(), Some((2, 3)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
