//! The typed summary of one run, the content of `summary.json` and of a sweep's
//! `runs/<id>.json`: written by serde from [`RunSummary`] and read back into it, so that a
//! renamed field is a compile error in every reader (xtask's figures, the sweep's cache), not
//! an empty column.
//!
//! JSON has no NaN or infinity: a number that was not computed (the strength of a static
//! solve, E_eff of a failed run) is written as `null` and read back as NaN, and an uncapped
//! friction is written as the string `"inf"`, as a scene writes it.

use std::collections::BTreeMap;

use mca_lattice::Sample;
use serde::{Deserialize, Serialize};

/// One run's result. The fields every solver reports sit at the top; the explicit
/// dynamics' own figures and the static solve's own figures are flattened into the same
/// object, so `summary.json` stays one flat table whichever solver wrote it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run reached its stop criterion (explicit) or converged (static).
    pub complete: bool,
    /// "explicit" or "static".
    pub solver: String,
    /// Why the run stopped: `max_strain`, `stress_drop`, `past_peak`, `max_steps`,
    /// `cancelled` (Ctrl-C, SIGTERM), `non_finite`, `output_error` (a file could not be written),
    /// `converged` or `failed` for a static solve; `running` in the placeholder a run writes
    /// when it starts.
    pub stop_reason: String,
    /// The error that ended a failed run.
    pub error: Option<String>,
    #[serde(with = "nullable")]
    pub e_eff_pa: f64,
    #[serde(with = "nullable")]
    pub nu_eff: f64,
    /// E_eff / E0 of the automaton material.
    #[serde(with = "nullable")]
    pub e_eff_rel: f64,
    /// The strength: the peak stress of a diagram that went past its peak. NaN (`null`) when
    /// the run did not pass its peak (then only `max_stress_pa`, a lower bound, is known) and
    /// for a static solve (not computed).
    #[serde(with = "nullable")]
    pub strength_pa: f64,
    /// The largest stress of the diagram so far, whether or not it passed its peak (NaN for a
    /// static solve).
    #[serde(with = "nullable")]
    pub max_stress_pa: f64,
    #[serde(with = "nullable")]
    pub strain_at_peak: f64,
    /// Whether the diagram went past its peak (None for a static solve).
    pub peak_passed: Option<bool>,
    #[serde(with = "nullable")]
    pub porosity: f64,
    pub n_automata: usize,
    pub n_pairs: usize,
    pub steps: u64,
    #[serde(with = "nullable")]
    pub stress_area_m2: f64,
    #[serde(with = "nullable")]
    pub loaded_length_m: f64,
    #[serde(with = "nullable")]
    pub wall_s: f64,
    pub threads: usize,
    pub seed: u64,
    pub surface_rule: String,
    pub rotation_law: String,
    #[serde(flatten)]
    pub explicit: Option<ExplicitFigures>,
    #[serde(flatten)]
    pub static_solve: Option<StaticFigures>,
    /// The sample's report (as `mca sample --json` prints it).
    pub sample: SampleSummary,
    /// Where the scene came from (a path, "embedded default", a preset name).
    pub scene_source: String,
    /// The fully resolved scene table, after `--set` overrides.
    pub scene: serde_json::Value,
    pub mca_version: String,
    /// The git revision the program was built from (`<commit>`, `<commit>-dirty` or `unknown`).
    #[serde(default)]
    pub git_revision: String,
    /// The fingerprint of the sources that decide a run's numbers (see the crate's build.rs):
    /// what the sweep cache compares, since builds of other commits with the same physics
    /// compute the same bits.
    #[serde(default)]
    pub source_fingerprint: String,
    /// The machine that computed it.
    #[serde(default)]
    pub host: String,
    /// When the summary was written, RFC 3339 UTC.
    #[serde(default)]
    pub written_utc: String,
    /// A sweep's run id (absent outside sweeps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// A sweep run's `--set` overrides of the base scene (absent outside sweeps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrides: Option<Vec<String>>,
}

impl RunSummary {
    /// Marks a run that finished incomplete when a figure it must deliver is not finite (E_eff,
    /// ν_eff, the strength of a strength run that passed its peak, the static residual): a
    /// number that cannot be trusted is never passed off as a result.
    pub(crate) fn checked(mut self, strength_run: bool) -> RunSummary {
        if !self.complete {
            return self;
        }
        let mut undefined = Vec::new();
        if !self.e_eff_pa.is_finite() {
            undefined.push("E_eff");
        }
        if !self.nu_eff.is_finite() {
            undefined.push("nu_eff");
        }
        if strength_run && self.peak_passed == Some(true) && !self.strength_pa.is_finite() {
            undefined.push("the strength");
        }
        if let Some(s) = &self.static_solve
            && !s.relative_residual.is_finite()
        {
            undefined.push("the relative residual");
        }
        if undefined.is_empty() {
            return self;
        }
        let why = match &self.explicit {
            Some(e) if e.fit_rows < 3 => format!(
                "the E_eff/nu_eff fit window (strain {:.3e} to {:.3e}) held {} diagram rows, at \
                 least 3 are needed: widen analysis.fit_window, raise loading.max_strain or lower \
                 output.row_every_steps",
                e.fit_strain_window[0], e.fit_strain_window[1], e.fit_rows
            ),
            Some(_) => "the run went through an undefined state (e.g. every pair broke at once, \
                        or the material constants overflow in double precision): check the \
                        scene's material and loading"
                .to_string(),
            None => "the constants overflow or underflow in double precision: check the scene's \
                     material"
                .to_string(),
        };
        self.complete = false;
        self.error = Some(format!(
            "{} came out non-finite or undefined, so the run is not a result: {why}",
            undefined.join(", ")
        ));
        self
    }
}

/// What only the explicit dynamics report: the fit window, the quasi-static check, the
/// strength's context, the time stepping and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExplicitFigures {
    pub fit_strain_window: [f64; 2],
    pub fit_rows: usize,
    /// Largest kinetic / internal energy over the fit window.
    #[serde(with = "nullable")]
    pub max_kinetic_ratio: f64,
    /// `max_kinetic_ratio` below [`crate::job::QUASI_STATIC_KINETIC_RATIO`] (or not measured).
    pub quasi_static: bool,
    #[serde(with = "nullable")]
    pub strain_at_first_break: f64,
    #[serde(with = "nullable")]
    pub final_strain: f64,
    pub broken_pairs: usize,
    #[serde(with = "nullable")]
    pub dt_s: f64,
    #[serde(with = "nullable")]
    pub dt_factor: f64,
    #[serde(with = "nullable")]
    pub velocity_m_s: f64,
    #[serde(with = "nullable")]
    pub ramp_time_s: f64,
    #[serde(with = "nullable")]
    pub automaton_steps_per_s: f64,
    /// μ_f of broken pairs (`"inf"` in JSON when uncapped).
    #[serde(with = "friction")]
    pub friction: f64,
    pub predictor: String,
    #[serde(with = "nullable")]
    pub memory_bytes_per_automaton: f64,
    pub diagram_rows: usize,
    pub vtk_frames: usize,
    /// Wall seconds per stage of the step.
    pub stage_seconds: BTreeMap<String, f64>,
    /// The elastic start (`loading.static_start_fraction`), when the run had one: its linear
    /// branch is the static solve's, and the explicit steps began at `start_strain`.
    #[serde(default)]
    pub elastic_start: Option<ElasticStartFigures>,
    /// With `engine.new_contacts`: the searches run and the unlinked pairs they added (beyond
    /// `n_pairs`, the sample's own).
    #[serde(default)]
    pub new_contacts: Option<NewContactFigures>,
}

/// What the new-contact search did in a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NewContactFigures {
    pub searches: u64,
    pub pairs_added: usize,
}

/// Where a run with an elastic start began its explicit dynamics, and what that saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElasticStartFigures {
    #[serde(with = "nullable")]
    pub start_strain: f64,
    /// The strain at which the linear elastic solution first meets the fracture criterion
    /// (null: never).
    #[serde(with = "nullable")]
    pub predicted_first_break_strain: f64,
    /// The steps a run from rest takes to reach `start_strain`, not computed.
    pub skipped_steps: u64,
    pub static_iterations: usize,
    #[serde(with = "nullable")]
    pub static_wall_s: f64,
    /// Out-of-balance force of the start state relative to the top reaction: of the linear
    /// field, and after the Newton steps.
    #[serde(with = "nullable")]
    pub residual_linear: f64,
    #[serde(with = "nullable")]
    pub residual: f64,
}

/// What only the static solve reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticFigures {
    #[serde(with = "nullable")]
    pub applied_strain: f64,
    pub static_method: String,
    pub iterations: usize,
    #[serde(with = "nullable")]
    pub relative_residual: f64,
    #[serde(with = "nullable")]
    pub tolerance: f64,
    pub n_dof: usize,
}

/// The sample's report: geometry, counts, porosity and pore clusters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleSummary {
    pub packing: String,
    pub diameter_m: f64,
    pub base: f64,
    pub height: f64,
    pub extent: [i32; 3],
    pub width_m: f64,
    pub height_m: f64,
    pub nominal_area_m2: f64,
    pub n_sites: usize,
    pub n_pores: usize,
    pub n_fragment_automata: usize,
    pub n_automata: usize,
    pub n_pairs: usize,
    pub porosity_target: f64,
    pub porosity: f64,
    pub seed: u64,
    pub pore_clusters: PoreClusterSummary,
}

/// The pore-cluster part of [`SampleSummary`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoreClusterSummary {
    pub n_clusters: usize,
    pub largest_cluster: u32,
    pub spanning_x: bool,
    pub spanning_y: bool,
    pub spanning_z: bool,
    pub spanning_fraction: f64,
    pub closed_fraction: f64,
    pub open_fraction: f64,
    pub size_distribution: Vec<ClusterCount>,
}

/// How many pore clusters have `size` sites.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterCount {
    pub size: u32,
    pub count: u32,
}

impl SampleSummary {
    pub fn of(sample: &Sample) -> SampleSummary {
        let r = &sample.report;
        let p = &r.pores;
        SampleSummary {
            packing: sample.brick.packing.name().to_string(),
            diameter_m: sample.brick.diameter_m,
            base: sample.brick.base,
            height: sample.brick.height,
            extent: sample.extent,
            width_m: sample.nominal_size_m[0],
            height_m: sample.nominal_size_m[2],
            nominal_area_m2: sample.nominal_area_m2(),
            n_sites: r.n_sites,
            n_pores: r.n_pores,
            n_fragment_automata: r.n_fragment_automata,
            n_automata: r.n_automata,
            n_pairs: r.n_pairs,
            porosity_target: r.porosity_target,
            porosity: r.porosity,
            seed: sample.pores.seed,
            pore_clusters: PoreClusterSummary {
                n_clusters: p.n_clusters,
                largest_cluster: p.largest_cluster,
                spanning_x: p.spanning_axis[0],
                spanning_y: p.spanning_axis[1],
                spanning_z: p.spanning_axis[2],
                spanning_fraction: p.spanning_fraction,
                closed_fraction: p.closed_fraction,
                open_fraction: p.open_fraction,
                size_distribution: p
                    .size_distribution
                    .iter()
                    .map(|&(size, count)| ClusterCount { size, count })
                    .collect(),
            },
        }
    }
}

impl RunSummary {
    /// The summary as the JSON text of `summary.json`: pretty-printed with its keys sorted
    /// (through `serde_json::Value`, whose maps are ordered), so that files from any version of
    /// this struct compare line by line.
    pub fn to_json_text(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(&serde_json::to_value(self)?)
    }

    /// The explicit figures; None for a static solve.
    pub fn explicit(&self) -> Option<&ExplicitFigures> {
        self.explicit.as_ref()
    }

    /// Broken pairs at the end of the run (0 for a static solve: nothing can break).
    pub fn broken_pairs(&self) -> usize {
        self.explicit.as_ref().map_or(0, |e| e.broken_pairs)
    }
}

/// f64 ↔ JSON number, with non-finite values as `null` (read back as NaN).
mod nullable {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Friction: a finite μ_f as a number, an uncapped one as `"inf"` (the scene's spelling).
mod friction {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_str("inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Written {
        Number(f64),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Written::deserialize(d)? {
            Written::Number(x) => Ok(x),
            Written::Text(t) if t == "inf" => Ok(f64::INFINITY),
            Written::Text(t) => Err(D::Error::custom(format!(
                "friction = \"{t}\": expected a number or \"inf\""
            ))),
        }
    }
}
