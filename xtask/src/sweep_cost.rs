//! `cargo xtask sweep-cost [--figure fig10] [--preset paper] [--parallel N]`: what a figure
//! preset's sweep has cost so far and what the rest will cost, per size class, read from the
//! runs on disk (`target/repro/<figure>` unless `--out`): the wall times of the finished runs,
//! the progress of the checkpointed ones, and for the rest an extrapolation, marked as such.
//!
//! The extrapolation: a run costs (seconds per automaton-step of its class) × (its automata) ×
//! (its steps). The automata are exact (each planned sample is built); the seconds per
//! automaton-step and the steps per run are the means of the finished runs of the same size
//! class, and for a class with no finished run, of all finished runs (the steps scaled by the
//! class's height, since the loading velocity, the diameter and so the time step are the same).
//! The total wall time assumes the sweep's `--parallel` runs at a time, each on one thread.
//!
//! It also reports the share of each finished run's loading (in strain) before the first pair
//! broke: the elastic part, which the elastic start (`loading.static_start_fraction`) takes from
//! the static solver instead of stepping through it.
//!
//! And it reports what the finished runs spent after their peak, and what an earlier stop
//! (`loading.stop_drop_fraction` closer to 1) would have saved, from each run's diagram:
//! walking its rows as the loading loop walks its stop checks, the first row past the running
//! peak (with a broken pair) below the fraction of that peak is where that run would have
//! stopped, and a run whose running peak there is below its final peak would have reported a
//! smaller strength. The loop also checks at its progress steps, between the rows, so this is
//! a reading of the rows, not a rerun.
//!
//! For the default output directory it writes its report into docs/reports/, named after the
//! figure and the preset (docs/reports/fig10-paper-cost.md for the defaults).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::Job;
use mca_cli::output::checkpoint;
use mca_cli::sweep::{checkpoint_path, read_result, result_path};

use crate::common::{self, DiagramRow, Preset};

/// One planned run and what is known of it.
struct Planned {
    id: String,
    /// The run's `loading.stop_drop_fraction`.
    stop_drop_fraction: f64,
    base: f64,
    height: f64,
    porosity: f64,
    automata: usize,
    state: RunState,
}

enum RunState {
    Complete {
        wall_s: f64,
        steps: u64,
        /// Share of the steps before the first break (None when nothing broke).
        elastic_share: Option<f64>,
    },
    /// Checkpointed: steps and wall time so far.
    Running {
        wall_s: f64,
        steps: u64,
    },
    NotStarted,
}

/// Means over the finished runs of a class (or of all).
#[derive(Clone, Copy)]
struct Rates {
    s_per_automaton_step: f64,
    steps_per_height: f64,
}

fn rates<'a>(runs: impl Iterator<Item = &'a Planned>) -> Option<Rates> {
    let (mut wall, mut work, mut steps_per_height, mut n) = (0.0, 0.0, 0.0, 0usize);
    for r in runs {
        if let RunState::Complete { wall_s, steps, .. } = r.state {
            wall += wall_s;
            work += r.automata as f64 * steps as f64;
            steps_per_height += steps as f64 / r.height;
            n += 1;
        }
    }
    (n > 0).then(|| Rates {
        s_per_automaton_step: wall / work,
        steps_per_height: steps_per_height / n as f64,
    })
}

pub fn run(
    figure: &str,
    preset_name: &str,
    out: &Path,
    parallel: usize,
    publish: bool,
) -> Result<String> {
    let (preset, preset_path) = Preset::load(figure, preset_name)?;
    let base_scene = preset.base_scene()?;
    let mut planned = Vec::new();
    for spec in preset.runs() {
        let mut scene = base_scene.clone();
        scene.apply_sets(&spec.sets)?;
        let job = Job::prepare(scene).with_context(|| format!("run {}", spec.id))?;
        let brick = &job.resolved.sample;
        let summary = read_result(&result_path(out, &spec.id));
        let state = match summary {
            Some(s) if s.complete => {
                let elastic_share = s.explicit.as_ref().and_then(|e| {
                    (e.strain_at_first_break.is_finite() && e.final_strain > 0.0)
                        .then(|| e.strain_at_first_break / e.final_strain)
                });
                RunState::Complete {
                    wall_s: s.wall_s,
                    steps: s.steps,
                    elastic_share,
                }
            }
            _ => match checkpoint::read_progress(&checkpoint_path(out, &spec.id)) {
                Ok((steps, wall_s)) => RunState::Running { wall_s, steps },
                Err(_) => RunState::NotStarted,
            },
        };
        planned.push(Planned {
            id: spec.id.clone(),
            stop_drop_fraction: job.resolved.loading.stop_drop_fraction,
            base: brick.base,
            height: brick.height,
            porosity: brick.porosity.unwrap_or(0.0),
            automata: job.sample.len(),
            state,
        });
    }
    let all = rates(planned.iter());
    let mut classes: BTreeMap<(u64, u64), Vec<&Planned>> = BTreeMap::new();
    for p in &planned {
        classes
            .entry((p.base.to_bits(), p.height.to_bits()))
            .or_default()
            .push(p);
    }

    let mut md = String::new();
    writeln!(
        md,
        "<!-- generated by `cargo xtask sweep-cost --figure {figure} --preset {preset_name}`; do not edit -->\n\
         # What the {figure} {preset_name} preset costs\n\n\
         Preset `{}` (`{}`), runs read from `{}`; {}.\n\n\
         Wall times are the runs' own (one thread each, {parallel} runs at a time on this machine's \
         cores). **Measured** is the finished runs and the finished part of the checkpointed ones; \
         **extrapolated** is the rest: (seconds per automaton-step of the class) × (the run's \
         automata, exact) × (the class's mean steps per run), from the finished runs of the class, \
         or of all finished runs (steps scaled by height) where the class has none.\n",
        preset_name,
        preset_path
            .strip_prefix(common::workspace_root())
            .unwrap_or(&preset_path)
            .display(),
        // relative to the workspace when inside it, so the report names no machine's paths
        out.strip_prefix(common::workspace_root())
            .unwrap_or(out)
            .display(),
        common::provenance(),
    )?;
    writeln!(
        md,
        "| size (base × height, d) | runs | finished | checkpointed | automata per run | steps per finished run | s per finished run | automaton-steps/s per run | strain share before the first break | measured (run-h) | extrapolated rest (run-h) | rates from |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    let (mut measured_total, mut rest_total) = (0.0, 0.0);
    let any_porous_finished = planned
        .iter()
        .any(|p| p.porosity > 0.0 && matches!(p.state, RunState::Complete { .. }));
    let mut lower_bound = false;
    for runs in classes.values() {
        let (base, height) = (runs[0].base, runs[0].height);
        let own = rates(runs.iter().copied());
        let porous_finished = runs
            .iter()
            .any(|p| p.porosity > 0.0 && matches!(p.state, RunState::Complete { .. }));
        let (rate, from) = match (own, all) {
            (Some(r), _) if porous_finished => (Some(r), "this class"),
            // a solid brick breaks at once after its first pair; a porous one goes on through
            // a damage branch, so its steps are underestimated by the solid run's
            (Some(r), _) => (
                Some(r),
                "this class, its solid run only (a lower bound for the porous runs)",
            ),
            (None, Some(r)) if any_porous_finished => (Some(r), "all finished runs"),
            (None, Some(r)) => (
                Some(r),
                "all finished runs, solid only (a lower bound for the porous runs)",
            ),
            (None, None) => (None, "none yet"),
        };
        lower_bound |= !porous_finished;
        let (mut measured, mut rest) = (0.0, 0.0);
        let (mut finished, mut running) = (0, 0);
        let (mut steps, mut walls, mut shares) = (Vec::new(), Vec::new(), Vec::new());
        for p in runs {
            let expected_steps = rate.map(|r| r.steps_per_height * p.height);
            let cost =
                |steps: f64| rate.map(|r| r.s_per_automaton_step * p.automata as f64 * steps);
            match p.state {
                RunState::Complete {
                    wall_s,
                    steps: s,
                    elastic_share,
                } => {
                    finished += 1;
                    measured += wall_s;
                    steps.push(s as f64);
                    walls.push(wall_s);
                    shares.extend(elastic_share);
                }
                RunState::Running { wall_s, steps: s } => {
                    running += 1;
                    measured += wall_s;
                    if let (Some(e), Some(_)) = (expected_steps, rate) {
                        rest += cost((e - s as f64).max(0.0)).unwrap_or(f64::NAN);
                    } else {
                        rest = f64::NAN;
                    }
                }
                RunState::NotStarted => {
                    rest += expected_steps.and_then(cost).unwrap_or(f64::NAN);
                }
            }
        }
        let automata: Vec<usize> = runs.iter().map(|p| p.automata).collect();
        let (amin, amax) = (
            automata.iter().min().copied().unwrap_or(0),
            automata.iter().max().copied().unwrap_or(0),
        );
        let range = |v: &[f64], digits: usize| -> String {
            if v.is_empty() {
                return "–".into();
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            format!("{mean:.digits$} ({lo:.digits$}–{hi:.digits$})")
        };
        let per_run_rate: Vec<f64> = runs
            .iter()
            .filter_map(|p| match p.state {
                RunState::Complete { wall_s, steps, .. } => {
                    Some(p.automata as f64 * steps as f64 / wall_s / 1e6)
                }
                _ => None,
            })
            .collect();
        let shares_pct: Vec<f64> = shares.iter().map(|s| 100.0 * s).collect();
        let porosities: Vec<f64> = runs.iter().map(|p| p.porosity).collect();
        let (cmin, cmax) = porosities
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        writeln!(
            md,
            "| {base} × {height} (C = {cmin:.2}–{cmax:.2}) | {} | {finished} | {running} | {amin}–{amax} | {} | {} | {} M | {} % | {:.2} | {} | {from} |",
            runs.len(),
            range(&steps, 0),
            range(&walls, 0),
            range(&per_run_rate, 2),
            range(&shares_pct, 0),
            measured / 3600.0,
            if rest.is_nan() {
                "unknown".to_string()
            } else {
                format!("{:.2}", rest / 3600.0)
            },
        )?;
        measured_total += measured;
        rest_total += rest;
    }
    let p = parallel.max(1) as f64;
    writeln!(
        md,
        "\nRun time: **{:.2} h** ({:.1} s) measured, {} extrapolated; at {parallel} runs at a \
         time that is {} of wall time for the whole preset ({:.2} h of it already spent).",
        measured_total / 3600.0,
        measured_total,
        if rest_total.is_nan() {
            "the rest cannot be".to_string()
        } else {
            format!("**{:.2} h** ({:.1} s)", rest_total / 3600.0, rest_total)
        },
        if rest_total.is_nan() {
            "an unknown amount".to_string()
        } else {
            format!("**{:.1} h**", (measured_total + rest_total) / p / 3600.0)
        },
        measured_total / p / 3600.0,
    )?;
    if lower_bound && rest_total > 0.0 {
        writeln!(
            md,
            "\nThe extrapolation is a **lower bound**: where a size class has no finished porous \
             run its steps per run come from solid runs, and a porous brick goes on through a \
             damage branch after its first break (docs/reports/static-start.md: with the elastic \
             start a porous run takes up to 1.7 times the steps of the solid one of its size)."
        )?;
    }
    write_post_peak(&mut md, &planned, out)?;
    print!("{md}");
    if publish {
        let name = format!("{figure}-{preset_name}-cost");
        let path = common::reports_dir().join(name + ".md");
        std::fs::write(&path, &md)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(md)
}

/// Where the loading loop's stress-drop rule with `fraction` first stops on `rows` (the row's
/// step), and the running peak there; None when it never stops on them.
fn drop_stop(rows: &[DiagramRow], fraction: f64) -> Option<(u64, f64)> {
    let (mut peak, mut peak_strain) = (0.0_f64, 0.0_f64);
    for r in rows {
        if r.stress_pa > peak {
            (peak, peak_strain) = (r.stress_pa, r.strain);
        }
        if r.broken_pairs > 0 && r.strain > peak_strain && r.stress_pa < fraction * peak {
            return Some((r.step, peak));
        }
    }
    None
}

/// The drop fractions the report tries besides the runs' own.
const EARLIER_STOPS: [f64; 3] = [0.8, 0.85, 0.9];

/// The steps and run time the finished runs spent after their peak, and what an earlier stop
/// on a stress drop would have saved (see the module documentation).
fn write_post_peak(md: &mut String, planned: &[Planned], out: &Path) -> Result<()> {
    let mut runs = Vec::new();
    for p in planned {
        if let RunState::Complete { wall_s, steps, .. } = p.state {
            let Ok(rows) = common::read_diagram_rows(out, &p.id) else {
                continue;
            };
            // the run's peak: the highest row
            let Some(peak) =
                (0..rows.len()).max_by(|&a, &b| rows[a].stress_pa.total_cmp(&rows[b].stress_pa))
            else {
                continue;
            };
            if steps == 0 {
                continue;
            }
            runs.push((p, wall_s, steps, rows, peak));
        }
    }
    if runs.is_empty() {
        return Ok(());
    }
    let total_wall: f64 = runs.iter().map(|r| r.1).sum();
    // the wall time of a run's steps after step k, at the run's mean rate (the elastic start's
    // static solve comes before every step, so this leaves it out)
    let wall_after =
        |wall: f64, steps: u64, k: u64| wall * steps.saturating_sub(k) as f64 / steps as f64;
    let post_wall: f64 = runs
        .iter()
        .map(|(_, wall, steps, rows, peak)| wall_after(*wall, *steps, rows[*peak].step))
        .sum();
    let mut own: Vec<f64> = runs.iter().map(|r| r.0.stop_drop_fraction).collect();
    own.sort_by(f64::total_cmp);
    own.dedup();
    writeln!(
        md,
        "\n## After the peak\n\n\
         The {} finished runs with a diagram spent {:.1} % of their run time ({:.0} of {:.0} s) \
         after their peak (the highest row of the diagram). They stop once the stress falls \
         below `loading.stop_drop_fraction` = {} of the running peak. Read from their rows (the \
         loop also checks at its progress steps, between rows, so this is an estimate, not a \
         rerun), a stop closer to the peak would have saved:\n\n\
         | stop at a fall to | run time saved | runs that would have stopped before their peak |\n\
         | --- | --- | --- |",
        runs.len(),
        100.0 * post_wall / total_wall,
        post_wall,
        total_wall,
        own.iter()
            .map(|f| format!("{f}"))
            .collect::<Vec<_>>()
            .join(", "),
    )?;
    // the margin of those stops: the deepest fall below the running peak before the final one
    let deepest = runs
        .iter()
        .filter_map(|(p, _, _, rows, k)| {
            let mut peak = 0.0_f64;
            let mut low = f64::INFINITY;
            for r in &rows[..*k] {
                peak = peak.max(r.stress_pa);
                if r.broken_pairs > 0 && peak > 0.0 {
                    low = low.min(r.stress_pa / peak);
                }
            }
            low.is_finite().then_some((low, p.id.as_str()))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    for fraction in EARLIER_STOPS {
        let (mut saved, mut early) = (0.0, Vec::new());
        for (p, wall, steps, rows, k) in &runs {
            let final_peak = rows[*k].stress_pa;
            let own_stop = drop_stop(rows, p.stop_drop_fraction).map_or(*steps, |s| s.0);
            if let Some((step, peak)) = drop_stop(rows, fraction) {
                if step < own_stop {
                    saved += wall_after(*wall, *steps, step) - wall_after(*wall, *steps, own_stop);
                }
                if peak < final_peak {
                    early.push(p.id.as_str());
                }
            }
        }
        writeln!(
            md,
            "| {fraction} of the peak | {:.1} % ({saved:.0} s) | {} |",
            100.0 * saved / total_wall,
            if early.is_empty() {
                "none".to_string()
            } else {
                format!("{} ({})", early.len(), early.join(", "))
            }
        )?;
    }
    if let Some((low, id)) = deepest {
        writeln!(
            md,
            "\nThe margin: before its final peak, no run's stress (rows with a broken pair) fell \
             below {low:.3} of its running peak (the deepest: {id}). A stop must lie below \
             that, with room for the realisations not run and the steps between rows."
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::drop_stop;
    use crate::common::DiagramRow;

    fn rows(points: &[(f64, f64, u64)]) -> Vec<DiagramRow> {
        points
            .iter()
            .enumerate()
            .map(|(k, &(strain, stress_pa, broken_pairs))| DiagramRow {
                step: 10 * k as u64,
                strain,
                stress_pa,
                broken_pairs,
            })
            .collect()
    }

    #[test]
    fn the_drop_rule_stops_where_the_loop_would() {
        // a 12 % dip after the first breaks, then a higher peak, then the fall
        let r = rows(&[
            (0.0, 0.0, 0),
            (0.01, 1.0, 0),
            (0.02, 2.0, 3),
            (0.03, 1.76, 9),
            (0.04, 2.5, 12),
            (0.05, 1.6, 40),
        ]);
        // 0.9 stops in the dip, before the final peak of 2.5
        assert_eq!(drop_stop(&r, 0.9), Some((30, 2.0)));
        // 0.85 does not see the dip (1.76 > 0.85 × 2.0) and stops in the fall, after the peak
        assert_eq!(drop_stop(&r, 0.85), Some((50, 2.5)));
        // 0.5 never stops on these rows
        assert_eq!(drop_stop(&r, 0.5), None);
    }

    #[test]
    fn a_fall_before_the_first_break_does_not_stop() {
        // the loop's rule needs a broken pair: an elastic wobble is not a fracture
        let r = rows(&[
            (0.0, 0.0, 0),
            (0.01, 1.0, 0),
            (0.02, 0.5, 0),
            (0.03, 1.2, 0),
        ]);
        assert_eq!(drop_stop(&r, 0.9), None);
    }
}
