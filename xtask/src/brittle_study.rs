//! `cargo xtask brittle-study [--preset quick|paper|contacts|contacts-low|contacts-high|contacts-friction|contacts-mid-friction|smoke]`: what shapes
//! the post-peak branch of the loading diagram. For porous bricks loaded to fracture it varies
//! one model choice at a time against a stated baseline (the broken-pair friction μ_f, whether
//! broken pairs keep their full shear and moment resistance in compression, the loading
//! velocity, the relative-rotation law, the brick size, the new-contact search) and reports the
//! strength, the strain at the peak and the strain the diagram needs after its peak to fall
//! below half the peak (the paper's "sharp drop" for C ≤ 30 %). The quick preset writes
//! `docs/reports/brittle-diagrams.md`, the paper preset brittle-paper-size.md, the contacts and
//! contacts-low presets brittle-new-contacts.md and brittle-new-contacts-low.md, the
//! contacts-high, contacts-friction and contacts-mid-friction presets
//! brittle-new-contacts-high.md, brittle-new-contacts-friction.md and
//! brittle-new-contacts-mid-friction.md; the smoke preset
//! (a seconds-long variant, run by `cargo test -p xtask`) only
//! `target/repro/brittle-study/report.md`.
//! `--variants KEY,...` runs only the named variants: their report goes to the output directory
//! and their pictures (with their data) are published, but the study's report in docs/ is left
//! alone, since its table needs every variant.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use mca_cli::scene::Scene;
use mca_cli::sweep::RunSpec;

use crate::common;
use crate::replot::{self, Diagram, Diagrams};

/// One model choice varied against the baseline.
struct Variant {
    key: &'static str,
    label: &'static str,
    sets: &'static [&'static str],
    /// Overrides of the brick size (base, height) for this variant.
    size: Option<(f64, f64)>,
    /// The porosities of this variant, when not all of the preset's.
    only: Option<&'static [f64]>,
}

/// The baseline: the Eq. 14 rotation law with the reference code's μ_f = 0.3, at the trade-off
/// study's recommended 2 m/s; each variant changes one thing.
const VARIANTS: &[Variant] = &[
    Variant {
        key: "baseline",
        label: "baseline: Eq. 14 rotation law, μ_f = 0.3 (the reference code's), 2 m/s",
        sets: &[],
        size: None,
        only: None,
    },
    Variant {
        key: "mu0",
        label: "μ_f = 0 (the default: broken pairs carry no shear and no moment)",
        sets: &["engine.friction=0"],
        size: None,
        only: None,
    },
    Variant {
        key: "mu06",
        label: "μ_f = 0.6",
        sets: &["engine.friction=0.6"],
        size: None,
        only: None,
    },
    Variant {
        key: "muinf",
        label: "μ_f = ∞ (broken pairs keep full shear and moment resistance in compression)",
        sets: &["engine.friction=inf"],
        size: None,
        only: None,
    },
    Variant {
        key: "v05",
        label: "0.5 m/s",
        sets: &["loading.velocity_m_s=0.5"],
        size: None,
        only: None,
    },
    Variant {
        key: "harmonic",
        label: "harmonic-mean rotation law",
        sets: &["engine.rotation_law=harmonic-mean"],
        size: None,
        only: None,
    },
    Variant {
        key: "before",
        label: "the former defaults: harmonic-mean law, μ_f = 0.3, 0.5 m/s",
        sets: &[
            "engine.rotation_law=harmonic-mean",
            "loading.velocity_m_s=0.5",
        ],
        size: None,
        only: None,
    },
    Variant {
        key: "base20",
        label: "base 20 (the paper's size below 15 %)",
        sets: &[],
        size: Some((20.0, 30.0)),
        only: None,
    },
    Variant {
        key: "base20mu0",
        label: "base 20, μ_f = 0 (the defaults at the paper's size)",
        sets: &["engine.friction=0"],
        size: Some((20.0, 30.0)),
        only: None,
    },
    Variant {
        key: "base20mu0start",
        label: "base 20, μ_f = 0, elastic start at 0.9 (the control of the start)",
        sets: &["engine.friction=0", "loading.static_start_fraction=0.9"],
        size: Some((20.0, 30.0)),
        only: None,
    },
    Variant {
        key: "base40mu0start",
        label: "base 40 (the paper's size for 35–50 %), μ_f = 0, elastic start at 0.9",
        sets: &["engine.friction=0", "loading.static_start_fraction=0.9"],
        size: Some((40.0, 60.0)),
        only: None,
    },
    Variant {
        key: "base40mu03start",
        label: "base 40, μ_f = 0.3 (the reference code's), elastic start at 0.9",
        sets: &["loading.static_start_fraction=0.9"],
        size: Some((40.0, 60.0)),
        only: Some(&[0.5]),
    },
    Variant {
        key: "base20mu0nc",
        label: "base 20, μ_f = 0, new contacts (`engine.new_contacts`)",
        sets: &["engine.friction=0", "engine.new_contacts=true"],
        size: Some((20.0, 30.0)),
        only: None,
    },
    Variant {
        key: "base40mu0startnc",
        label: "base 40, μ_f = 0, elastic start at 0.9, new contacts",
        sets: &[
            "engine.friction=0",
            "loading.static_start_fraction=0.9",
            "engine.new_contacts=true",
        ],
        size: Some((40.0, 60.0)),
        only: None,
    },
    Variant {
        key: "base30mu0start",
        label: "base 30 (the paper's size for 15–30 %), μ_f = 0, elastic start at 0.9",
        sets: &["engine.friction=0", "loading.static_start_fraction=0.9"],
        size: Some((30.0, 45.0)),
        only: Some(&[0.3]),
    },
    Variant {
        key: "base30mu0startnc",
        label: "base 30, μ_f = 0, elastic start at 0.9, new contacts",
        sets: &[
            "engine.friction=0",
            "loading.static_start_fraction=0.9",
            "engine.new_contacts=true",
        ],
        size: Some((30.0, 45.0)),
        only: Some(&[0.3]),
    },
    Variant {
        key: "base40mu0nc",
        label: "base 40, μ_f = 0, from rest, new contacts, to 8 % strain (the Fig. 8 paper preset's choices)",
        sets: &[
            "engine.friction=0",
            "engine.new_contacts=true",
            "loading.max_strain=0.08",
        ],
        size: Some((40.0, 60.0)),
        only: None,
    },
    Variant {
        key: "base40mu03nc",
        label: "base 40, μ_f = 0.3 (the reference code's), from rest, new contacts, to 8 % strain",
        sets: &["engine.new_contacts=true", "loading.max_strain=0.08"],
        size: Some((40.0, 60.0)),
        only: Some(&[0.4]),
    },
    Variant {
        key: "base20mu03nc",
        label: "base 20, μ_f = 0.3 (the reference code's), from rest, new contacts",
        sets: &["engine.new_contacts=true"],
        size: Some((20.0, 30.0)),
        only: None,
    },
    Variant {
        key: "base30mu03startnc",
        label: "base 30, μ_f = 0.3, elastic start at 0.9, new contacts",
        sets: &[
            "loading.static_start_fraction=0.9",
            "engine.new_contacts=true",
        ],
        size: Some((30.0, 45.0)),
        only: Some(&[0.3]),
    },
    Variant {
        key: "base20mu01nc",
        label: "base 20, μ_f = 0.1, from rest, new contacts",
        sets: &["engine.friction=0.1", "engine.new_contacts=true"],
        size: Some((20.0, 30.0)),
        only: Some(&[0.1, 0.3]),
    },
    Variant {
        key: "base40mu01nc",
        label: "base 40, μ_f = 0.1, from rest, new contacts",
        sets: &["engine.friction=0.1", "engine.new_contacts=true"],
        size: Some((40.0, 60.0)),
        only: Some(&[0.4]),
    },
    Variant {
        key: "base20v05",
        label: "base 20, μ_f = 0, 0.5 m/s (the velocity check of the Fig. 10 subset)",
        sets: &["engine.friction=0", "loading.velocity_m_s=0.5"],
        size: Some((20.0, 30.0)),
        only: Some(&[0.1]),
    },
];

/// The variants of the paper preset: the high-porosity bricks at the paper's size for 35–50 %,
/// with the base-20 runs from rest and with the start as the controls of size and start, and
/// the reference code's friction at C = 0.5.
const PAPER_SIZE: [&str; 4] = ["base20mu0", PAPER_ONLY[0], PAPER_ONLY[1], PAPER_ONLY[2]];

/// The variants only the paper or contacts presets run (the quick preset runs every other one).
const PAPER_ONLY: [&str; 13] = [
    "base20mu0start",
    "base40mu0start",
    "base40mu03start",
    "base20mu0nc",
    "base40mu0startnc",
    "base30mu0start",
    "base30mu0startnc",
    "base40mu0nc",
    "base40mu03nc",
    "base20mu03nc",
    "base30mu03startnc",
    "base20mu01nc",
    "base40mu01nc",
];

/// The contacts preset: the defaults at base 20 (from rest) and base 40 (with the start), each
/// without and with new contacts.
const CONTACTS: [&str; 4] = [
    "base20mu0",
    "base20mu0nc",
    "base40mu0start",
    "base40mu0startnc",
];

/// The contacts-low preset: the same comparison below 40 %, where the paper's diagrams drop
/// sharply and must keep doing so with new contacts: base 20 (the paper's size below 15 %) at
/// C = 0.1 and 0.3, base 30 (its size for 15–30 %) at C = 0.3.
const CONTACTS_LOW: [&str; 4] = [
    "base20mu0",
    "base20mu0nc",
    "base30mu0start",
    "base30mu0startnc",
];

/// The contacts-high preset: what the contacts preset left open above 40 %, from rest as the
/// Fig. 8 paper preset loads: more realisations (seeds 2 and 3; seed 1 is that preset's own
/// run), the reference code's friction once contacts form (at C = 0.4: a friction run to 8 %
/// strain at 40 µm takes most of an hour), and strain enough for a slow fall.
const CONTACTS_HIGH: [&str; 2] = ["base40mu0nc", "base40mu03nc"];

/// The contacts-friction preset: the other half of the contacts-high question below 40 %.
/// There μ_f = 0.3 with new contacts gives the quasi-viscous fall at C = 0.4; here the same
/// friction runs at the contacts-low preset's sizes and porosities (base 20 at C = 0.1 and 0.3,
/// base 30 from the start at C = 0.3), where the paper's diagrams drop sharply. One friction
/// for both regimes needs both answers.
const CONTACTS_FRICTION: [&str; 2] = ["base20mu03nc", "base30mu03startnc"];

/// The contacts-mid-friction preset: μ_f = 0 gives the sharp drop below 40 % and mostly above,
/// μ_f = 0.3 the slow fall on both sides (contacts-high, contacts-friction); a friction between
/// them, on the same realisations where they exist (seed 2 of the base-20 rows, seeds 2 and 3
/// of the 40 µm rows at C = 0.4), asks whether one value gives both regimes.
const CONTACTS_MID_FRICTION: [&str; 2] = ["base20mu01nc", "base40mu01nc"];

/// The variants whose keys are in `keys`, in the table's order.
fn named(keys: &[&str]) -> Vec<&'static Variant> {
    VARIANTS.iter().filter(|v| keys.contains(&v.key)).collect()
}

/// Which of [`VARIANTS`] a preset runs.
enum Selection {
    /// Every variant but these.
    AllBut(&'static [&'static str]),
    /// These, in the table's order.
    Named(&'static [&'static str]),
    /// The first n variants at the preset's own brick size (the smoke preset).
    FirstAtTheirSize(usize),
}

/// One preset of the study.
struct Preset {
    name: &'static str,
    /// The brick (base, height), in diameters, of the variants without a size of their own.
    size: (f64, f64),
    porosities: &'static [f64],
    seeds: &'static [u64],
    variants: Selection,
    /// The report's title and the paragraph after its common introduction.
    title: &'static str,
    intro: Option<&'static str>,
    /// Whether the report says that one choice changes at a time against the baseline.
    one_at_a_time: bool,
    /// The variants whose seed-1 diagrams are drawn.
    plotted: &'static [&'static str],
    /// Where the report is published in docs/reports (the smoke preset's is not).
    report: Option<&'static str>,
}

impl Preset {
    /// The variants the preset runs, in the table's order.
    fn variants(&self) -> Vec<&'static Variant> {
        match self.variants {
            Selection::AllBut(keys) => VARIANTS.iter().filter(|v| !keys.contains(&v.key)).collect(),
            Selection::Named(keys) => named(keys),
            Selection::FirstAtTheirSize(n) => VARIANTS
                .iter()
                .filter(|v| v.size.is_none())
                .take(n)
                .collect(),
        }
    }

    /// Whether the report has a column of the pairs the new-contact searches added.
    fn contacts_column(&self) -> bool {
        self.name.starts_with("contacts")
    }

    /// The picture of a variant's diagrams: the quick preset's keep their published names.
    fn plot_name(&self, key: &str) -> String {
        match self.name {
            "quick" => format!("brittle_{key}"),
            name => format!("brittle_{name}_{key}"),
        }
    }
}

/// The preset called `name`.
fn preset(name: &str) -> Result<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        anyhow::anyhow!(
            "--preset {name}: allowed values are {}",
            PRESETS
                .iter()
                .map(|p| format!("\"{}\"", p.name))
                .collect::<Vec<_>>()
                .join(", ")
        )
    })
}

/// The presets, in the order `--preset` lists them: everything a preset changes is its row.
const PRESETS: &[Preset] = &[
    Preset {
        name: "quick",
        size: (10.0, 15.0),
        porosities: &[0.0, 0.1, 0.3, 0.5],
        seeds: &[1, 2],
        variants: Selection::AllBut(&PAPER_ONLY),
        title: "What shapes the post-peak branch",
        intro: None,
        one_at_a_time: true,
        plotted: &["mu0", "before", "base20mu0"],
        report: Some("brittle-diagrams.md"),
    },
    Preset {
        name: "paper",
        size: (40.0, 60.0),
        porosities: &[0.4, 0.5],
        seeds: &[1, 2],
        variants: Selection::Named(&PAPER_SIZE),
        title: "The post-peak branch at the paper's size for C ≥ 40 %",
        intro: Some(
            "The paper (section 5): porous 3D samples \"can miss the stage of rapid propagation of \
         the main crack and a sharp drop in the strength, which is typical for brittle \
         materials\", a regime \"observed for 3D samples having porosity greater than 40 %\" \
         (its Fig. 8), whose representative size for 35–50 % is 40 µm. We read that regime as \
         the absence of the sharp drop: the diagram does not fall below half its peak within \
         1 % strain after it. The base-40 rows start from the static solution at 0.9 of the \
         predicted first break (`loading.static_start_fraction`, docs/model.md \"Elastic \
         start\"), which skips the linear branch; the base-20 rows from rest and with the \
         start are the controls of the size and of the start.\n",
        ),
        one_at_a_time: false,
        plotted: &["base20mu0start", "base40mu0start", "base40mu03start"],
        report: Some("brittle-paper-size.md"),
    },
    Preset {
        name: "contacts",
        size: (40.0, 60.0),
        porosities: &[0.4, 0.5],
        seeds: &[1, 2],
        variants: Selection::Named(&CONTACTS),
        title: "The post-peak branch with new contacts",
        intro: Some(
            "The same bricks as the paper preset (docs/reports/brittle-paper-size.md), each \
         without and with new contacts (`engine.new_contacts = true`, docs/model.md \"New \
         contacts\"): automata that were not neighbours get an unlinked pair when they come \
         within d, so the faces of a crack and the fragments after the peak resist overlap \
         instead of passing through each other. \"new pairs\" is the number the searches \
         added over the run, per seed. The question: does the quasi-viscous regime the paper \
         reports above 40 % (no sharp drop: the diagram stays above half its peak for more \
         than 1 % strain after it) appear once those contacts exist?\n",
        ),
        one_at_a_time: false,
        plotted: &["base40mu0start", "base40mu0startnc"],
        report: Some("brittle-new-contacts.md"),
    },
    Preset {
        name: "contacts-low",
        size: (20.0, 30.0),
        porosities: &[0.1, 0.3],
        seeds: &[1, 2],
        variants: Selection::Named(&CONTACTS_LOW),
        title: "The post-peak branch with new contacts below 40 % porosity",
        intro: Some(
            "The control of docs/reports/brittle-new-contacts.md below 40 %: the same runs without \
         and with new contacts (`engine.new_contacts = true`, docs/model.md \"New contacts\"), \
         at the paper's size below 15 % (base 20, from rest) and for 15–30 % (base 30, from \
         the static solution at 0.9 of the predicted first break). The paper describes, for \
         C ≤ 30 %, \"rapid propagation of the main crack and a sharp drop\": the question is \
         whether the diagrams still fall below half their peak within 1 % strain once the \
         crack faces and fragments touch.\n",
        ),
        one_at_a_time: false,
        plotted: &["base20mu0", "base20mu0nc"],
        report: Some("brittle-new-contacts-low.md"),
    },
    Preset {
        name: "contacts-high",
        size: (40.0, 60.0),
        porosities: &[0.4, 0.5],
        seeds: &[2, 3],
        variants: Selection::Named(&CONTACTS_HIGH),
        title: "The post-peak branch with new contacts above 40 %: more seeds, friction, from rest",
        intro: Some(
            "What docs/reports/brittle-new-contacts.md left open: with new contacts two of its four \
         40 µm diagrams at C = 0.4 and 0.5 fell to half their peak more slowly than 1 % strain, \
         the Fig. 8 paper preset's seed-1 runs from rest (docs/reports/fig8-paper.md) did not. \
         Here the 40 µm bricks load from rest, as that preset does, with new contacts, on two \
         more realisations (seeds 2 and 3), with μ_f = 0 and, at C = 0.4, with the reference \
         code's μ_f = 0.3 (a broken pair, new or initial, then resists sliding in \
         compression), to 8 % strain so that a slow fall is not cut. The question: is the slow fall of the \
         paper's quasi-viscous regime the rule above 40 % with these choices, or a property of \
         some realisations?\n",
        ),
        one_at_a_time: false,
        plotted: &["base40mu0nc", "base40mu03nc"],
        report: Some("brittle-new-contacts-high.md"),
    },
    Preset {
        name: "contacts-friction",
        size: (20.0, 30.0),
        porosities: &[0.1, 0.3],
        seeds: &[1, 2],
        variants: Selection::Named(&CONTACTS_FRICTION),
        title: "The post-peak branch with new contacts and friction below 40 %",
        intro: Some(
            "The other half of docs/reports/brittle-new-contacts-high.md: there, with new contacts, \
         the reference code's μ_f = 0.3 made both 40 µm diagrams at C = 0.4 fall slowly (the \
         paper's quasi-viscous regime), where μ_f = 0 made most of them drop. Here the same \
         friction and new contacts run where the paper's diagrams drop sharply (C ≤ 30 %), at \
         the sizes and porosities of docs/reports/brittle-new-contacts-low.md, whose μ_f = 0 \
         rows are the control: base 20 (the paper's size below 15 %) from rest at C = 0.1 \
         and 0.3, base 30 (its size for 15–30 %) from the static solution at 0.9 of the \
         predicted first break at C = 0.3. The question: does one friction give both \
         regimes, a fall to half within 1 % strain here and the slow fall above 40 %?\n",
        ),
        one_at_a_time: false,
        plotted: &["base20mu03nc"],
        report: Some("brittle-new-contacts-friction.md"),
    },
    Preset {
        name: "contacts-mid-friction",
        size: (20.0, 30.0),
        porosities: &[0.1, 0.3, 0.4],
        seeds: &[2, 3],
        variants: Selection::Named(&CONTACTS_MID_FRICTION),
        title: "The post-peak branch with new contacts and a friction between 0 and 0.3",
        intro: Some(
            "With new contacts, μ_f = 0 gives the paper's sharp drop below 40 % \
         (docs/reports/brittle-new-contacts-low.md) and mostly above it too \
         (docs/reports/brittle-new-contacts-high.md), μ_f = 0.3 a slow fall on both sides \
         (docs/reports/brittle-new-contacts-friction.md and the high-porosity report). Here a \
         friction between them, μ_f = 0.1, runs on the same realisations where those reports \
         have them: base 20 from rest at C = 0.1 and 0.3 (seed 2 as there, seed 3 new), \
         base 40 from rest at C = 0.4 (seeds 2 and 3 as in the high-porosity report), to 6 % \
         strain. The question: does one friction give both of the paper's regimes, the fall \
         to half within 1 % strain below 40 % and the slow fall above?\n",
        ),
        one_at_a_time: false,
        plotted: &["base20mu01nc"],
        report: Some("brittle-new-contacts-mid-friction.md"),
    },
    Preset {
        name: "smoke",
        size: (4.0, 6.0),
        porosities: &[0.0, 0.3],
        seeds: &[1],
        variants: Selection::FirstAtTheirSize(2),
        title: "What shapes the post-peak branch",
        intro: None,
        one_at_a_time: true,
        plotted: &["mu0", "before", "base20mu0"],
        report: None,
    },
];

/// The scene every run starts from: ZrO2 with σc = 2 GPa, μ_f = 0.3 (the reference code's
/// value, the study's baseline; the shipped scenes use 0), loaded at 2 m/s until the stress
/// falls below 40 % of the peak (so the half-peak point
/// is always inside the diagram) or 6 % strain.
pub(crate) const BASE_SCENE: &str = r#"
[sample]
packing = "fcc"
diameter_m = 1e-6
base = 10
height = 15
porosity = 0
seed = 1

[material]
young_modulus_pa = 80e9
poisson_ratio = 0.3
density_kg_m3 = 6000
strength_pa = 2e9

[loading]
velocity_m_s = 2
max_strain = 0.06
stop_drop_fraction = 0.4
stop_strain_past_peak = inf

[engine]
friction = 0.3
"#;

/// The porosities a variant runs: its own restriction, else the preset's.
fn porosities_of<'a>(v: &'a Variant, all: &'a [f64]) -> &'a [f64] {
    v.only.unwrap_or(all)
}

/// One run's outcome.
struct Outcome {
    strength_pa: f64,
    strain_at_peak: f64,
    to_half: Option<f64>,
    peak_passed: bool,
    diagram: Vec<(f64, f64)>,
    /// Pairs the new-contact searches added (None with new contacts off).
    new_pairs: Option<u64>,
}

/// Runs the study of `preset_name`, all its variants or only those in `only`.
pub fn run(preset_name: &str, only: Option<&[String]>, out: &Path, parallel: usize) -> Result<()> {
    let preset = preset(preset_name)?;
    let ((base, height), porosities, seeds) = (preset.size, preset.porosities, preset.seeds);
    let mut variants = preset.variants();
    let preset_variants = variants.len();
    if let Some(keys) = only {
        for k in keys {
            anyhow::ensure!(
                variants.iter().any(|v| v.key == k),
                "--variants {k}: not a variant of the {preset_name} preset; allowed values: {}",
                variants
                    .iter()
                    .map(|v| v.key)
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        variants.retain(|v| keys.iter().any(|k| k == v.key));
    }
    let subset = only.is_some_and(|k| !k.is_empty()) && variants.len() < preset_variants;
    std::fs::create_dir_all(out)?;
    let scene = Scene::parse(BASE_SCENE, "brittle-study".into())?;
    let mut runs = Vec::new();
    for v in &variants {
        let (b, h) = v.size.unwrap_or((base, height));
        for &c in porosities_of(v, porosities) {
            let seed_list: &[u64] = if c == 0.0 { &seeds[..1] } else { seeds };
            for &seed in seed_list {
                let mut sets: Vec<String> = v.sets.iter().map(|s| s.to_string()).collect();
                sets.extend([
                    format!("sample.base={b}"),
                    format!("sample.height={h}"),
                    format!("sample.porosity={c}"),
                    format!("sample.seed={seed}"),
                ]);
                runs.push(RunSpec {
                    id: format!("{}_c{:03}_s{seed}", v.key, (c * 1000.0).round() as u32),
                    sets,
                });
            }
        }
    }
    let (results, wall) = common::sweep_runs(&scene, &runs, out, parallel)?;
    common::ensure_complete(&results)?;
    let mut outcome = std::collections::BTreeMap::new();
    for (id, r) in results
        .iter()
        .filter_map(|r| Some((r.run_id.clone(), r.complete()?)))
    {
        let diagram = common::read_diagram(out, &id)?;
        let summary_path = out.join("runs").join(format!("{id}.json"));
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&summary_path)
                .with_context(|| format!("reading {}", summary_path.display()))?,
        )?;
        let new_pairs = summary["new_contacts"]["pairs_added"].as_u64();
        outcome.insert(
            id,
            Outcome {
                strength_pa: r.strength_pa,
                strain_at_peak: r.strain_at_peak,
                to_half: common::strain_to_half_peak(&diagram),
                peak_passed: r.peak_passed == Some(true),
                diagram,
                new_pairs,
            },
        );
    }

    let variants_flag = if subset {
        format!(
            " --variants {}",
            variants.iter().map(|v| v.key).collect::<Vec<_>>().join(",")
        )
    } else {
        String::new()
    };
    let mut md = header(preset, &variants_flag, &common::cost_line(&results, wall))?;
    let contacts_column = preset.contacts_column();
    writeln!(
        md,
        "| variant | C | strength (MPa), per seed | strain at peak (%) | to half (%) | peak not passed |{}\n| --- | --- | --- | --- | --- | --- |{}",
        if contacts_column { " new pairs |" } else { "" },
        if contacts_column { " --- |" } else { "" }
    )?;
    for v in &variants {
        for &c in porosities_of(v, porosities) {
            let seed_list: &[u64] = if c == 0.0 { &seeds[..1] } else { seeds };
            let per: Vec<&Outcome> = seed_list
                .iter()
                .filter_map(|s| {
                    outcome.get(&format!(
                        "{}_c{:03}_s{s}",
                        v.key,
                        (c * 1000.0).round() as u32
                    ))
                })
                .collect();
            let join = |f: &dyn Fn(&Outcome) -> String| {
                per.iter().map(|o| f(o)).collect::<Vec<_>>().join(" / ")
            };
            writeln!(
                md,
                "| {} | {c:.1} | {} | {} | {} | {} |{}",
                v.label,
                join(&|o| format!("{:.0}", o.strength_pa / 1e6)),
                join(&|o| format!("{:.2}", 100.0 * o.strain_at_peak)),
                join(&|o| o
                    .to_half
                    .map_or("never".into(), |d| format!("{:.2}", 100.0 * d))),
                per.iter().filter(|o| !o.peak_passed).count(),
                if contacts_column {
                    format!(
                        " {} |",
                        join(&|o| o.new_pairs.map_or("–".into(), |n| n.to_string()))
                    )
                } else {
                    String::new()
                }
            )?;
        }
    }
    // diagrams of the preset's first seed, before and after
    for &key in preset.plotted {
        let Some(v) = variants.iter().find(|v| v.key == key) else {
            continue;
        };
        let name = preset.plot_name(key);
        let curves = porosities
            .iter()
            .filter_map(|&c| {
                let o = outcome.get(&format!(
                    "{key}_c{:03}_s{}",
                    (c * 1000.0).round() as u32,
                    seeds[0]
                ))?;
                Some(Diagram::from_si(c, &o.diagram))
            })
            .collect();
        replot::write(
            out,
            &name,
            replot::source(&format!(
                "brittle-study --preset {preset_name}{variants_flag}"
            )),
            replot::PlotData::Diagrams(Diagrams {
                title: format!("loading diagrams, seed {}: {}", seeds[0], v.label),
                curves,
            }),
        )?;
        writeln!(md, "\n![{}]({name}.png)", v.label)?;
    }
    common::write_report(out, &md)?;
    if let Some(report) = preset.report {
        let docs = common::reports_dir();
        let mut text = md.clone();
        replot::publish(out, |name| name.to_string(), &mut text)?;
        if subset {
            eprintln!(
                "published the pictures of{variants_flag} in docs/reports/img; \
                 docs/reports/{report} needs every variant and was left alone \
                 (this run's table: {})",
                out.join("report.md").display()
            );
        } else {
            std::fs::write(docs.join(report), text)?;
            eprintln!("wrote docs/reports/{report}");
        }
    }
    Ok(())
}

/// The report's title and introduction, up to its table.
fn header(preset: &Preset, variants_flag: &str, cost: &str) -> Result<String> {
    let ((base, height), seeds, preset_name) = (preset.size, preset.seeds, preset.name);
    let mut md = String::new();
    writeln!(
        md,
        "# {}\n\n\
         Generated by `cargo xtask brittle-study --preset {preset_name}{}`. {}.\n\n\
         Bricks of base {base} d (height {height} d) unless a row says otherwise, ZrO2 (E0 80 GPa, \
         ν 0.3, σc 2 GPa), Mises criterion, loaded until the stress falls below 40 % of the peak or \
         to 6 % strain (8 % where a row says so); seeds {seeds:?}{}. \"to half\" is the strain the diagram needs after its peak to fall below \
         half the peak: the paper describes, for C ≤ 30 %, \"rapid propagation of the main crack \
         and a sharp drop\", which we read as under 1 % strain; \"never\" means the run ended \
         (40 % drop or the strain limit) without it.\n",
        preset.title,
        variants_flag,
        cost,
        if preset.one_at_a_time {
            " (one solid brick). One choice is changed at a time against the baseline"
        } else {
            ""
        }
    )?;
    if let Some(intro) = preset.intro {
        writeln!(md, "{intro}")?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_unknown_preset_is_refused_with_every_allowed_name() {
        let err = super::preset("nope").err().unwrap().to_string();
        assert!(
            err.starts_with("--preset nope: allowed values are "),
            "{err}"
        );
        for p in super::PRESETS {
            assert!(err.contains(&format!("\"{}\"", p.name)), "{err}");
        }
    }

    #[test]
    fn every_preset_names_only_variants_that_exist() {
        for p in super::PRESETS {
            let keys: Vec<&str> = p.variants().iter().map(|v| v.key).collect();
            assert!(!keys.is_empty(), "{}", p.name);
            if let super::Selection::Named(named) = p.variants {
                assert_eq!(keys.len(), named.len(), "{}: {named:?}", p.name);
            }
            for k in p.plotted {
                assert!(
                    super::VARIANTS.iter().any(|v| v.key == *k),
                    "{}: {k}",
                    p.name
                );
            }
        }
    }

    #[test]
    fn strain_to_half_peak_reads_the_drop() {
        let rows = [
            (0.0, 0.0),
            (0.01, 1.0),
            (0.02, 2.0),
            (0.025, 1.5),
            (0.03, 0.9),
        ];
        let d = crate::common::strain_to_half_peak(&rows).unwrap();
        assert!((d - 0.01).abs() < 1e-12, "{d}");
        assert_eq!(crate::common::strain_to_half_peak(&rows[..4]), None);
    }

    #[test]
    fn smoke_preset_writes_its_report() {
        let out = std::env::temp_dir().join(format!("mca-xtask-brittle-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        super::run("smoke", None, &out, 2).unwrap();
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for needle in ["baseline", "μ_f = 0 (the default", "to half"] {
            assert!(md.contains(needle), "{needle} missing");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn an_unknown_variant_is_refused_with_the_allowed_keys() {
        let out =
            std::env::temp_dir().join(format!("mca-xtask-brittle-bad-{}", std::process::id()));
        let err = super::run("smoke", Some(&["nope".to_string()]), &out, 1)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--variants nope") && err.contains("baseline"),
            "{err}"
        );
        assert!(!out.join("report.md").exists());
    }
}
