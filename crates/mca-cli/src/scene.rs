//! Scene files: TOML in, validated typed sections out.
//!
//! Keys carry SI units in their names (`young_modulus_pa`, `diameter_m`) or are counts in
//! units of d (`base`, `height`). Every key is documented in `configs/README.md`.
//! `--set KEY=VALUE` overrides any key without editing the file; the value is read as a
//! TOML value (`0.3`, `true`, `"fcc"`; a bare word is taken as a string).
//!
//! Unknown keys, wrong types and malformed TOML are input errors (exit 2) whose one-line
//! message names the key. Range checks live with the libraries that own the quantity
//! (`mca-lattice` for the sample, `mca-core` for the material and the run) and name the
//! same dotted keys.

use std::path::Path;

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::error::input_error;

/// The scene the `mca run` and `mca sample` commands use when no file is given: a small
/// porous fcc brick with fracture that finishes in about a minute on 2 cores.
pub const DEFAULT_SCENE: &str = include_str!("../../../configs/default.toml");

/// `[sample]`: geometry of the brick and its pores.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SampleSection {
    /// "fcc" (the paper's) or "sc".
    #[serde(default = "default_packing")]
    pub packing: String,
    /// Automaton size d (nearest-neighbour distance), metres.
    pub diameter_m: f64,
    /// Side of the square base, units of d (>= 2).
    pub base: f64,
    /// Height, units of d (>= 2).
    pub height: f64,
    /// Target porosity C in [0, 1).
    #[serde(default)]
    pub porosity: f64,
    /// Seed of the pore placement.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Keep the loading layers free of pores.
    #[serde(default = "default_true")]
    pub keep_loading_layers: bool,
    /// Pore size in neighbour shells (1 = single automata).
    #[serde(default = "default_pore_size")]
    pub pore_size: u32,
    /// Remove solid fragments not connected to both loading layers.
    #[serde(default = "default_true")]
    pub remove_fragments: bool,
}

/// `[material]`: the automaton material. Physical constants: every key is required.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    pub young_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_m3: f64,
    /// σc; `inf` disables fracture.
    pub strength_pa: f64,
}

/// `[loading]`: the uniaxial compression. Absent keys take mca-core's documented defaults.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadingSection {
    pub velocity_m_s: Option<f64>,
    pub ramp_time_s: Option<f64>,
    pub max_strain: Option<f64>,
    pub stop_drop_fraction: Option<f64>,
    pub stop_strain_past_peak: Option<f64>,
    pub max_steps: Option<u64>,
}

/// `[engine]`: numerical knobs of the explicit integrator.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EngineSection {
    pub dt_factor: Option<f64>,
    pub dt_s: Option<f64>,
    pub predictor: Option<String>,
    pub surface_rule: Option<String>,
    /// μ_f of broken pairs; required when pairs can break.
    pub friction: Option<f64>,
    /// "paper-eq14" (default, k = G_i + G_j) or "harmonic-mean" (k = G_iG_j/(G_i + G_j)).
    pub rotation_law: Option<String>,
    pub rotation_stiffness_factor: Option<f64>,
    /// 0 or absent: all available cores.
    pub threads: Option<usize>,
}

/// `[analysis]`: how the summary is read off the diagram.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSection {
    pub fit_window: Option<[f64; 2]>,
}

/// `[output]`: what is written and how often.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    pub row_every_steps: Option<u64>,
    pub progress_every_steps: Option<u64>,
    /// 0 or absent: no VTK snapshots.
    pub vtk_every_steps: Option<u64>,
}

/// `[run]`: which solver answers the scene.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// "explicit" (the default: dynamics, modulus and strength) or "static" (modulus and
    /// Poisson ratio only, from a quasi-static solve).
    pub solver: Option<String>,
}

/// `[static]`: the quasi-static elastic solve (`run.solver = "static"`, `mca modulus`).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StaticSection {
    pub strain: Option<f64>,
    pub tolerance: Option<f64>,
    pub max_iterations: Option<usize>,
    pub method: Option<String>,
    pub aggregate_d: Option<f64>,
}

/// The solver of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// Explicit dynamics of the loading (mca_core::run_compression).
    Explicit,
    /// Quasi-static elastic solve (mca_core::solve_modulus): E_eff and ν_eff, no strength.
    Static,
}

impl Solver {
    pub fn name(self) -> &'static str {
        match self {
            Solver::Explicit => "explicit",
            Solver::Static => "static",
        }
    }
}

/// Everything a compression run needs, resolved from a scene (defaults filled from mca-core).
#[derive(Debug, Clone)]
pub struct ResolvedRun {
    pub sample: SampleSection,
    pub material: mca_core::Material,
    pub engine: mca_core::EngineParams,
    pub loading: mca_core::CompressionScene,
    pub vtk_every_steps: u64,
    pub solver: Solver,
    pub static_params: mca_core::StaticParams,
}

impl ResolvedRun {
    pub fn from_scene(scene: &Scene) -> Result<ResolvedRun> {
        use mca_core::{
            CompressionScene, EngineParams, Fracture, Material, Predictor, RotationLawKind,
            SurfaceRule,
        };

        let sample: SampleSection = scene.section("sample")?;
        let m: MaterialSection = scene.section("material")?;
        let l: LoadingSection = scene.section("loading")?;
        let e: EngineSection = scene.section("engine")?;
        let a: AnalysisSection = scene.section("analysis")?;
        let o: OutputSection = scene.section("output")?;
        let r: RunSection = scene.section("run")?;
        let st: StaticSection = scene.section("static")?;

        let material = Material {
            young_modulus_pa: m.young_modulus_pa,
            poisson_ratio: m.poisson_ratio,
            density_kg_m3: m.density_kg_m3,
            strength_pa: m.strength_pa,
        };
        let mut engine = EngineParams::default();
        if let Some(v) = e.dt_factor {
            engine.dt_factor = v;
        }
        engine.dt_s = e.dt_s;
        if let Some(name) = &e.predictor {
            engine.predictor = Predictor::from_name(name).ok_or_else(|| {
                input_error(format!(
                    "engine.predictor = \"{name}\" is unknown: allowed values are \"two-pass\", \"four-pass\", \"lagged\""
                ))
            })?;
        }
        if let Some(name) = &e.surface_rule {
            engine.surface_rule = SurfaceRule::from_name(name).ok_or_else(|| {
                input_error(format!(
                    "engine.surface_rule = \"{name}\" is unknown: allowed values are {}",
                    SurfaceRule::allowed_names()
                ))
            })?;
        }
        if let Some(v) = e.friction {
            engine.friction = v;
        }
        if let Some(name) = &e.rotation_law {
            engine.rotation_law = RotationLawKind::from_name(name).ok_or_else(|| {
                input_error(format!(
                    "engine.rotation_law = \"{name}\" is unknown: allowed values are {}",
                    RotationLawKind::allowed_names()
                ))
            })?;
        }
        if let Some(v) = e.rotation_stiffness_factor {
            engine.rotation_stiffness_factor = v;
        }
        engine.threads = match e.threads {
            None | Some(0) => std::thread::available_parallelism().map_or(1, |n| n.get()),
            Some(t) => t,
        };
        engine.fracture = scene.fracture()?;
        let mut loading = CompressionScene::default();
        if let Some(v) = l.velocity_m_s {
            loading.velocity_m_s = v;
        }
        if l.ramp_time_s.is_some() {
            loading.ramp_time_s = l.ramp_time_s;
        }
        if let Some(v) = l.max_strain {
            loading.max_strain = v;
        }
        if let Some(v) = l.stop_drop_fraction {
            loading.stop_drop_fraction = v;
        }
        if let Some(v) = l.stop_strain_past_peak {
            loading.stop_strain_past_peak = v;
        }
        if let Some(v) = l.max_steps {
            loading.max_steps = v;
        }
        if let Some(v) = a.fit_window {
            loading.fit_window = v;
        }
        if let Some(v) = o.row_every_steps {
            loading.row_every_steps = v;
        }
        if let Some(v) = o.progress_every_steps {
            loading.progress_every_steps = v;
        }
        let vtk_every_steps = o.vtk_every_steps.unwrap_or(0);
        if vtk_every_steps > 0 {
            // snapshots are taken at progress reports: report at least that often
            loading.progress_every_steps = loading.progress_every_steps.min(vtk_every_steps);
        }
        let solver = match r.solver.as_deref() {
            None | Some("explicit") => Solver::Explicit,
            Some("static") => Solver::Static,
            Some(other) => {
                return Err(input_error(format!(
                    "run.solver = \"{other}\" is unknown: allowed values are \"explicit\", \"static\""
                )));
            }
        };
        let mut static_params = mca_core::StaticParams::default();
        if let Some(v) = st.strain {
            static_params.strain = v;
        }
        if let Some(v) = st.tolerance {
            static_params.tolerance = v;
        }
        if let Some(v) = st.max_iterations {
            static_params.max_iterations = v;
        }
        if let Some(v) = st.aggregate_d {
            static_params.aggregate_d = v;
        }
        if let Some(name) = &st.method {
            static_params.method = mca_core::StaticMethod::from_name(name).ok_or_else(|| {
                input_error(format!(
                    "static.method = \"{name}\" is unknown: allowed values are \"cg\", \"cg-block-jacobi\", \"dynamic-relaxation\""
                ))
            })?;
        }
        static_params
            .validate()
            .map_err(|e| input_error(e.to_string()))?;
        // the friction of broken pairs is physics the paper does not give: a scene in which
        // pairs can break must state it (no silent physical default)
        let pairs_can_break = solver == Solver::Explicit
            && material.strength_pa.is_finite()
            && !matches!(engine.fracture, Fracture::None);
        if pairs_can_break && e.friction.is_none() {
            return Err(input_error(
                "engine.friction is required when pairs can break (material.strength_pa finite, \
                 fracture.criterion not \"none\", explicit solver): the Coulomb coefficient μ_f \
                 of broken pairs in contact, >= 0 or inf. The paper gives no value; the shipped \
                 scenes use 0, the MCA authors' public code 0.3 (docs/reports/brittle-diagrams.md)",
            ));
        }
        Ok(ResolvedRun {
            sample,
            material,
            engine,
            loading,
            vtk_every_steps,
            solver,
            static_params,
        })
    }
}

fn default_packing() -> String {
    "fcc".into()
}
fn default_seed() -> u64 {
    1
}
fn default_true() -> bool {
    true
}
fn default_pore_size() -> u32 {
    1
}

/// A scene as parsed: the TOML tree after `--set` overrides, kept whole so that each
/// command reads the sections it needs and the resolved scene can be echoed in outputs.
#[derive(Debug, Clone)]
pub struct Scene {
    pub table: toml::Table,
    /// Where the scene came from (a path, or "embedded default").
    pub source: String,
}

/// The sections every scene may have. Anything else at the top level is an error.
const SECTIONS: &[&str] = &[
    "run", "sample", "material", "loading", "engine", "fracture", "analysis", "output", "static",
];

impl Scene {
    /// Reads a scene file, or the embedded default when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Scene> {
        let (text, source) = match path {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| {
                    input_error(format!("cannot read scene file {}: {e}", p.display()))
                })?;
                (text, p.display().to_string())
            }
            None => (DEFAULT_SCENE.to_string(), "embedded default".to_string()),
        };
        Scene::parse(&text, source)
    }

    /// Parses scene text.
    pub fn parse(text: &str, source: String) -> Result<Scene> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(0);
            input_error(format!(
                "malformed TOML in {source} (line {line}): {}",
                e.message().trim()
            ))
        })?;
        for key in table.keys() {
            if !SECTIONS.contains(&key.as_str()) {
                return Err(input_error(format!(
                    "scene key `{key}` is unknown: allowed sections are {}",
                    SECTIONS.join(", ")
                )));
            }
            if !table[key].is_table() {
                return Err(input_error(format!(
                    "scene key `{key}` must be a [{key}] section"
                )));
            }
        }
        Ok(Scene { table, source })
    }

    /// Applies `KEY=VALUE` overrides (`sample.porosity=0.3`).
    pub fn apply_sets(&mut self, sets: &[String]) -> Result<()> {
        for set in sets {
            let (key, value) = set.split_once('=').ok_or_else(|| {
                input_error(format!(
                    "--set `{set}` must have the form SECTION.KEY=VALUE"
                ))
            })?;
            let key = key.trim();
            let (section, field) = key.split_once('.').ok_or_else(|| {
                input_error(format!("--set key `{key}` must have the form SECTION.KEY"))
            })?;
            if !SECTIONS.contains(&section) {
                return Err(input_error(format!(
                    "--set key `{key}`: section `{section}` is unknown (allowed: {})",
                    SECTIONS.join(", ")
                )));
            }
            let value = parse_value(value.trim());
            let entry = self
                .table
                .entry(section.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            match entry {
                toml::Value::Table(t) => {
                    t.insert(field.to_string(), value);
                }
                _ => {
                    return Err(input_error(format!(
                        "scene key `{section}` is not a section"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Deserializes one section (an absent section is read as empty, so required keys
    /// report themselves as missing).
    /// `[fracture]`: mca-core's [`Fracture`](mca_core::Fracture) read directly (its variant is
    /// `criterion`, its parameters the other keys; without `criterion`, the paper's Mises).
    pub fn fracture(&self) -> Result<mca_core::Fracture> {
        let mut table = match self.table.get("fracture") {
            None => toml::Table::new(),
            Some(toml::Value::Table(t)) => t.clone(),
            Some(_) => return Err(input_error("scene section [fracture] must be a table")),
        };
        let criterion = table
            .entry("criterion")
            .or_insert_with(|| "mises".into())
            .clone();
        let fracture = serde_path_to_error::deserialize::<_, mca_core::Fracture>(
            toml::Value::Table(table.clone()),
        )
        .map_err(|e| {
            let inner = one_line(e.inner().message());
            if inner.contains("variant") {
                input_error(format!("scene key `fracture.criterion`: {inner}"))
            } else {
                input_error(format!(
                    "scene section [fracture] (criterion = {criterion}): {inner}"
                ))
            }
        })?;
        // a key the chosen criterion does not read is an error, not silently ignored: the keys
        // it reads are the ones it writes back
        let used = toml::Table::try_from(fracture).unwrap_or_default();
        if let Some(key) = table.keys().find(|k| !used.contains_key(*k)) {
            return Err(input_error(format!(
                "scene key `fracture.{key}`: criterion = {criterion} does not use it (its keys: {})",
                used.keys().cloned().collect::<Vec<_>>().join(", ")
            )));
        }
        Ok(fracture)
    }

    pub fn section<T: for<'de> Deserialize<'de>>(&self, name: &str) -> Result<T> {
        let value = self
            .table
            .get(name)
            .cloned()
            .unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
        serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
            let path = e.path().to_string();
            let inner = one_line(e.inner().message());
            if path == "." || path.is_empty() {
                input_error(format!("scene section [{name}]: {inner}"))
            } else {
                input_error(format!("scene key `{name}.{path}`: {inner}"))
            }
        })
    }
}

/// Reads `VALUE` as a TOML value; anything that is not valid TOML is a string, so
/// `--set sample.packing=sc` works without quotes.
fn parse_value(text: &str) -> toml::Value {
    let doc = format!("v = {text}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(text.into())),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_overrides_and_types() {
        let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
        scene
            .apply_sets(&["sample.porosity=0.3".into(), "sample.packing=sc".into()])
            .unwrap();
        let s: SampleSection = scene.section("sample").unwrap();
        assert_eq!(s.porosity, 0.3);
        assert_eq!(s.packing, "sc");
    }

    #[test]
    fn unknown_key_is_named() {
        let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
        scene.apply_sets(&["sample.porosty=0.3".into()]).unwrap();
        let err = scene
            .section::<SampleSection>("sample")
            .unwrap_err()
            .to_string();
        assert!(err.contains("porosty"), "{err}");
        assert!(!err.contains('\n'));
    }

    #[test]
    fn mistyped_value_is_named() {
        let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
        scene.apply_sets(&["sample.base=ten".into()]).unwrap();
        let err = scene
            .section::<SampleSection>("sample")
            .unwrap_err()
            .to_string();
        assert!(err.contains("base"), "{err}");
    }

    #[test]
    fn malformed_toml_is_an_input_error() {
        let err = Scene::parse("[sample\nbase = 1", "x".into()).unwrap_err();
        assert_eq!(crate::error::exit_code(&err), 2);
    }
}
