//! `cargo xtask surface-study [--bases 5,10,15,20] [--threads T]`: the free-surface rules of
//! docs/model.md on solid ZrO2 fcc bricks (height 1.5 × base), explicit and static side by side,
//! with the bulk extrapolated from bases 10–20 and the end-layer study (static, heights 15–60 d).
//! The targets: E_eff and ν_eff extrapolated linearly in 1/width from bases 10, 15, 20
//! within 0.5 % of E0 and 0.005 of ν, and the surface effect no worse than the reference code's.
//! With the default bases it writes `docs/reports/surface-rules.md`; any other set only
//! `target/repro/surface-study/report.md` (the smoke test's use).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::job::Job;
use mca_cli::scene::Scene;

use crate::common;

/// The rules compared, in the order of the table (the default last).
const RULES: &[&str] = &[
    "plain",
    "divisor",
    "pyramid-volume",
    "face-area-plain-ends",
    "face-area",
];

/// The default bases (d) of the table.
pub const DEFAULT_BASES: &[f64] = &[5.0, 10.0, 15.0, 20.0];

/// The bases of the extrapolation (linear in 1/width through 10, 15 and 20).
const EXTRAPOLATION_BASES: &[f64] = &[10.0, 15.0, 20.0];

/// The reference code (LIGGGHTS-MCA, the authors' public code) run on the same bricks with
/// the same loading: (base, E_eff/E0, ν_eff). External reference data, like the paper's
/// parameters: they do not change when this code does.
const REFERENCE_CODE: &[(f64, f64, f64)] = &[
    (5.0, 0.816, 0.261),
    (10.0, 0.909, 0.283),
    (15.0, 0.939, 0.289),
    (20.0, 0.954, 0.292),
];

/// The elastic scene of the table: 0.2 % strain at 0.5 m/s, no fracture.
const ELASTIC: &[&str] = &[
    "material.strength_pa=inf",
    "fracture.criterion=none",
    "loading.max_strain=0.002",
];

/// (base, moduli) for each base of the table.
type SizeRows = Vec<(f64, Moduli)>;

/// E_eff/E0 and ν_eff of one brick.
#[derive(Clone, Copy)]
struct Moduli {
    e_rel: f64,
    nu: f64,
}

fn scene_for(root: &Path, base: f64, height: f64, rule: &str, threads: usize) -> Result<Job> {
    let mut scene = Scene::load(Some(&root.join("configs/solid-10um.toml")))?;
    let mut sets: Vec<String> = ELASTIC.iter().map(|s| s.to_string()).collect();
    sets.push(format!("sample.base={base}"));
    sets.push(format!("sample.height={height}"));
    sets.push(format!("engine.surface_rule={rule}"));
    sets.push(format!("engine.threads={threads}"));
    scene.apply_sets(&sets)?;
    Job::prepare(scene)
}

fn explicit(job: &Job) -> Result<(Moduli, usize)> {
    let r = job.compression()?.run(&mut mca_core::NoObserver);
    anyhow::ensure!(r.complete, "explicit run incomplete: {:?}", r.error);
    let e0 = job.resolved.material.young_modulus_pa;
    Ok((
        Moduli {
            e_rel: r.summary.e_eff_pa / e0,
            nu: r.summary.nu_eff,
        },
        r.summary.n_automata,
    ))
}

fn statics(job: &Job) -> Result<Moduli> {
    let s = job.solve_static()?;
    Ok(Moduli {
        e_rel: s.e_eff_pa / job.resolved.material.young_modulus_pa,
        nu: s.nu_eff,
    })
}

/// Least-squares straight line y = a + b x; returns the intercept a (the value at x = 0).
fn intercept(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    my - sxy / sxx * mx
}

/// Bulk E/E0 and ν from a straight line in 1/width through the extrapolation bases, when all of
/// them were run.
fn extrapolate(rows: &[(f64, Moduli)]) -> Option<Moduli> {
    let pts: Vec<(f64, Moduli)> = EXTRAPOLATION_BASES
        .iter()
        .map(|b| rows.iter().find(|r| r.0 == *b).map(|r| (1.0 / b, r.1)))
        .collect::<Option<_>>()?;
    Some(Moduli {
        e_rel: intercept(&pts.iter().map(|p| (p.0, p.1.e_rel)).collect::<Vec<_>>()),
        nu: intercept(&pts.iter().map(|p| (p.0, p.1.nu)).collect::<Vec<_>>()),
    })
}

/// Writes one size table: the base, the `leading` columns (`lead(k)` gives their cells for base
/// k), one column per rule, and the straight-line bulk row. Returns the bulk of the default rule
/// (the last column) when the extrapolation bases were all run.
fn size_table(
    md: &mut String,
    leading: &[&str],
    lead: impl Fn(usize) -> Vec<String>,
    columns: &[&SizeRows],
    bases: &[f64],
    label: &str,
) -> Result<Option<Moduli>> {
    md.push_str("| base (d) |");
    for name in leading.iter().chain(RULES) {
        write!(md, " {name} |")?;
    }
    md.push_str("\n| --- |");
    md.push_str(&" --- |".repeat(leading.len() + RULES.len()));
    md.push('\n');
    for (k, &base) in bases.iter().enumerate() {
        write!(md, "| {base} |")?;
        for cell in lead(k) {
            write!(md, " {cell} |")?;
        }
        for rows in columns {
            write!(md, " {:.4} / {:.4} |", rows[k].1.e_rel, rows[k].1.nu)?;
        }
        md.push('\n');
    }
    write!(md, "| bulk, linear in 1/width (10–20), {label} |")?;
    md.push_str(&" — |".repeat(leading.len()));
    let mut default_bulk = None;
    for rows in columns {
        default_bulk = extrapolate(rows);
        match default_bulk {
            Some(b) => write!(md, " {:.4} / {:.4} |", b.e_rel, b.nu)?,
            None => md.push_str(" — |"),
        }
    }
    md.push('\n');
    Ok(default_bulk)
}

pub fn run(out: &Path, bases: &[f64], threads: usize) -> Result<()> {
    std::fs::create_dir_all(out)?;
    let root = common::workspace_root();
    let started = std::time::Instant::now();
    let nu0 = 0.3;
    // per rule: its name, then (base, moduli) of the explicit runs and of the static solves
    let mut table: Vec<(String, SizeRows, SizeRows)> = Vec::new();
    let mut automata = Vec::new();
    for rule in RULES {
        let (mut ex, mut st) = (Vec::new(), Vec::new());
        for &base in bases {
            eprintln!("surface-study: {rule}, base {base}");
            let run = scene_for(&root, base, 1.5 * base, rule, threads)?;
            let (m, n) = explicit(&run).with_context(|| format!("{rule}, base {base}"))?;
            ex.push((base, m));
            st.push((
                base,
                statics(&run).with_context(|| format!("{rule}, base {base}"))?,
            ));
            if automata.len() < bases.len() {
                automata.push(n);
            }
        }
        table.push((rule.to_string(), ex, st));
    }
    let mut md =
        String::from("# Free-surface rules: E_eff and ν_eff of solid bricks against size\n\n");
    writeln!(
        md,
        "`cargo xtask surface-study --threads {threads}`; {}. Solid ZrO2 fcc bricks (E0 = 80 GPa, ν = 0.3, d = 1 µm), height 1.5 × base, free lateral faces, frictionless loaded end layers. Explicit: loaded at 0.5 m/s to 0.2 % strain (ramp 10 h/c_p, dt 0.5 R/c_p, E_eff fitted after the ramp); static: `mca modulus` (strain 1e-4). Each cell is E_eff/E0 / ν_eff. The rules are described in docs/model.md \"Free surfaces\"; the reference code's column is LIGGGHTS-MCA (the authors' public code) on the same bricks.\n",
        common::provenance()
    )?;
    let explicit_rows: Vec<&SizeRows> = table.iter().map(|t| &t.1).collect();
    let static_rows: Vec<&SizeRows> = table.iter().map(|t| &t.2).collect();
    md.push_str("## Explicit dynamics\n\n");
    let reference = |k: usize| {
        let cell = REFERENCE_CODE
            .iter()
            .find(|r| r.0 == bases[k])
            .map_or("—".to_string(), |r| format!("{:.3} / {:.3}", r.1, r.2));
        vec![automata[k].to_string(), cell]
    };
    let mut acceptance = Vec::new();
    let bulk = size_table(
        &mut md,
        &["automata", "LIGGGHTS-MCA"],
        reference,
        &explicit_rows,
        bases,
        "explicit",
    )?;
    acceptance.extend(bulk.map(|b| ("explicit", b)));
    md.push_str("\n## Static equilibrium (the same bricks)\n\n");
    let bulk = size_table(&mut md, &[], |_| Vec::new(), &static_rows, bases, "static")?;
    acceptance.extend(bulk.map(|b| ("static", b)));
    // the surface effect against the reference code, default rule
    let default = table.last().expect("rules"); // face-area
    md.push_str("\n## Targets, default rule `face-area`\n\n");
    for (label, b) in &acceptance {
        let holds = (b.e_rel - 1.0).abs() <= 0.005 && (b.nu - nu0).abs() <= 0.005;
        writeln!(
            md,
            "- Bulk, {label}: E∞/E0 = {:.4} ({:+.2} %), ν∞ = {:.4} (criterion: within 0.5 % and 0.005): **{}**.",
            b.e_rel,
            100.0 * (b.e_rel - 1.0),
            b.nu,
            if holds { "holds" } else { "misses" }
        )?;
    }
    for &(base, e_ref, nu_ref) in REFERENCE_CODE {
        if let Some((_, m)) = default.1.iter().find(|r| r.0 == base) {
            let closer = (m.e_rel - 1.0).abs() <= (e_ref - 1.0).abs()
                && (m.nu - nu0).abs() <= (nu_ref - nu0).abs();
            writeln!(
                md,
                "- Base {base}: |E/E0 − 1| = {:.2} % against the reference code's {:.1} %, |ν − 0.3| = {:.4} against {:.3}: **{}**.",
                100.0 * (m.e_rel - 1.0).abs(),
                100.0 * (e_ref - 1.0).abs(),
                (m.nu - nu0).abs(),
                (nu_ref - nu0).abs(),
                if closer { "closer" } else { "not closer" }
            )?;
        }
    }
    if let Some((_, m)) = default.1.iter().find(|r| r.0 == 10.0) {
        let holds = (m.e_rel - 1.0).abs() <= 0.03 && (m.nu - nu0).abs() <= 0.03;
        writeln!(
            md,
            "- The paper's criterion on the 10 µm brick (`mca run configs/solid-10um.toml`, explicit): E within 3 % ({:+.2} %), ν within 0.03 ({:+.4}): **{}**.",
            100.0 * (m.e_rel - 1.0),
            m.nu - nu0,
            if holds { "holds" } else { "misses" }
        )?;
    }
    // the end-layer study: height at fixed base, static (the end effect scales with 1/height)
    md.push_str("\n## End layers: E_eff/E0 against height at fixed base (static)\n\n");
    md.push_str("The loaded end layers are the sample's other surface. With plain end layers their mean stress is half the bulk's in the uniaxial state and the deficit falls as 1/height; with the loaded-face divisor of `face-area` it nearly disappears.\n\n| base (d) | height (d) | face-area-plain-ends | face-area |\n| --- | --- | --- | --- |\n");
    for &base in bases
        .iter()
        .filter(|b| **b == 10.0 || **b == 20.0 || bases.len() <= 2)
    {
        for factor in [1.5, 3.0, 6.0] {
            let height = factor * base;
            write!(md, "| {base} | {height} |")?;
            for rule in ["face-area-plain-ends", "face-area"] {
                let m = statics(&scene_for(&root, base, height, rule, threads)?)?;
                write!(md, " {:.4} / {:.4} |", m.e_rel, m.nu)?;
            }
            md.push('\n');
        }
    }
    writeln!(
        md,
        "\nWall time of the whole study: {:.0} s.",
        started.elapsed().as_secs_f64()
    )?;
    std::fs::write(out.join("report.md"), &md)?;
    if bases == DEFAULT_BASES {
        std::fs::write(root.join("docs/reports/surface-rules.md"), &md)?;
        eprintln!("wrote docs/reports/surface-rules.md");
    }
    print!("{md}");
    eprintln!("wrote {}", out.join("report.md").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn straight_line_intercept_is_exact_on_a_line() {
        let pts = [(0.1, 0.98), (0.2, 0.96), (0.05, 0.99)];
        assert!((super::intercept(&pts) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn smoke_study_writes_its_report() {
        let out = std::env::temp_dir().join(format!("mca-xtask-surface-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::run(&out, &[3.0, 4.0], 1).unwrap();
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for needle in ["face-area-plain-ends", "Static equilibrium", "End layers"] {
            assert!(md.contains(needle), "{needle} missing");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}
