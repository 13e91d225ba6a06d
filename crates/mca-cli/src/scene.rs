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

use mca_core::{
    CompressionScene, EngineParams, Fracture, InteractionModel, Material, Numerics, Predictor,
    RotationLawKind, StaticParams, StaticStart, SurfaceRule,
};
use mca_lattice::{BrickSpec, Packing, PoreSpec};

use crate::error::input_error;

/// The scene the `mca run` and `mca sample` commands use when no file is given: a small
/// porous fcc brick with fracture that finishes in about a minute on 2 cores.
pub const DEFAULT_SCENE: &str = include_str!("../../../configs/default.toml");

/// `[sample]`: geometry of the brick ([`BrickSpec`]) and its pores ([`PoreSpec`]) in one
/// table. Absent pore keys take [`PoreSpec::default`].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SampleSection {
    /// "fcc" (the paper's, the default) or "sc".
    #[serde(default = "default_packing")]
    pub packing: Packing,
    pub diameter_m: f64,
    pub base: f64,
    pub height: f64,
    pub porosity: Option<f64>,
    pub seed: Option<u64>,
    pub keep_loading_layers: Option<bool>,
    pub pore_size: Option<u32>,
    pub remove_fragments: Option<bool>,
}

fn default_packing() -> Packing {
    Packing::Fcc
}

impl SampleSection {
    pub fn brick(&self) -> BrickSpec {
        BrickSpec {
            packing: self.packing,
            diameter_m: self.diameter_m,
            base: self.base,
            height: self.height,
        }
    }

    pub fn pores(&self) -> PoreSpec {
        let d = PoreSpec::default();
        PoreSpec {
            porosity: self.porosity.unwrap_or(d.porosity),
            seed: self.seed.unwrap_or(d.seed),
            keep_loading_layers: self.keep_loading_layers.unwrap_or(d.keep_loading_layers),
            pore_size: self.pore_size.unwrap_or(d.pore_size),
            remove_fragments: self.remove_fragments.unwrap_or(d.remove_fragments),
        }
    }
}

/// `[loading]`: the uniaxial compression. Absent keys take [`CompressionScene::default`].
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LoadingSection {
    pub velocity_m_s: Option<f64>,
    pub ramp_time_s: Option<f64>,
    pub max_strain: Option<f64>,
    pub stop_drop_fraction: Option<f64>,
    pub stop_strain_past_peak: Option<f64>,
    pub max_steps: Option<u64>,
    /// Start a fracture run on its elastic path at this fraction of the predicted first-break
    /// strain (mca_core::StaticStart); 0: from rest.
    pub static_start_fraction: Option<f64>,
}

/// `[engine]`: the integrator's numerics (time step, predictor, threads: [`Numerics`]) and the
/// model choices of the interaction (surface rule, friction, rotation law: [`InteractionModel`],
/// whose fracture criterion is read from `[fracture]`). One table for both, so scenes keep
/// their keys. Absent keys take [`EngineParams::default`], except `friction`, which a scene
/// whose pairs can break must state.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EngineSection {
    pub dt_factor: Option<f64>,
    pub dt_s: Option<f64>,
    pub predictor: Option<Predictor>,
    pub surface_rule: Option<SurfaceRule>,
    pub friction: Option<f64>,
    pub rotation_law: Option<RotationLawKind>,
    pub rotation_stiffness_factor: Option<f64>,
    /// New contacts between automata that were not neighbours (default false).
    pub new_contacts: Option<bool>,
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
    /// 0 or absent: no LAMMPS dump.
    pub dump_every_steps: Option<u64>,
}

/// `[run]`: which solver answers the scene.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub solver: Option<Solver>,
}

/// The solver of a run (`run.solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// Explicit dynamics of the loading (mca_core::run_compression): modulus and strength.
    #[default]
    Explicit,
    /// Quasi-static elastic solve (mca_core::solve_modulus): E_eff and ν_eff, no strength.
    Static,
}

impl Solver {
    pub const ALL: [Solver; 2] = [Solver::Explicit, Solver::Static];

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
    pub material: Material,
    pub engine: EngineParams,
    pub loading: CompressionScene,
    pub vtk_every_steps: u64,
    pub dump_every_steps: u64,
    pub solver: Solver,
    pub static_params: StaticParams,
}

impl ResolvedRun {
    /// The scene with every value in force written out, defaults included (the velocity ramp
    /// as the time it resolves to): rerunning it reproduces this run bit for bit, whatever the
    /// defaults of the program that reruns it. `engine.threads` is the count this run used
    /// (results do not depend on it).
    pub fn to_scene(&self) -> toml::Table {
        fn table<T: serde::Serialize>(value: &T) -> toml::Value {
            toml::Value::try_from(value).expect("scene types serialise to TOML")
        }
        let r = self;
        let brick = r.sample.brick();
        let pores = r.sample.pores();
        let l = &r.loading;
        let (n, m) = (&r.engine.numerics, &r.engine.model);
        let ramp = l
            .ramp_time_s
            .unwrap_or_else(|| mca_core::default_ramp_time_s(&r.material, brick.loaded_length_m()));
        let mut sample = toml::Table::new();
        sample.insert("packing".into(), brick.packing.name().into());
        sample.insert("diameter_m".into(), brick.diameter_m.into());
        sample.insert("base".into(), brick.base.into());
        sample.insert("height".into(), brick.height.into());
        sample.insert("porosity".into(), pores.porosity.into());
        sample.insert("seed".into(), toml::Value::Integer(pores.seed as i64));
        sample.insert(
            "keep_loading_layers".into(),
            pores.keep_loading_layers.into(),
        );
        sample.insert(
            "pore_size".into(),
            toml::Value::Integer(pores.pore_size.into()),
        );
        sample.insert("remove_fragments".into(), pores.remove_fragments.into());
        let mut loading = toml::Table::new();
        loading.insert("velocity_m_s".into(), l.velocity_m_s.into());
        loading.insert("ramp_time_s".into(), ramp.into());
        loading.insert("max_strain".into(), l.max_strain.into());
        loading.insert("stop_drop_fraction".into(), l.stop_drop_fraction.into());
        loading.insert(
            "stop_strain_past_peak".into(),
            l.stop_strain_past_peak.into(),
        );
        loading.insert("max_steps".into(), toml::Value::Integer(l.max_steps as i64));
        loading.insert(
            "static_start_fraction".into(),
            l.static_start.map_or(0.0, |s| s.fraction).into(),
        );
        let mut engine = toml::Table::new();
        engine.insert("dt_factor".into(), n.dt_factor.into());
        if let Some(dt) = n.dt_s {
            engine.insert("dt_s".into(), dt.into());
        }
        engine.insert("predictor".into(), n.predictor.name().into());
        engine.insert("surface_rule".into(), m.surface_rule.name().into());
        engine.insert("friction".into(), m.friction.into());
        engine.insert("rotation_law".into(), m.rotation_law.name().into());
        engine.insert(
            "rotation_stiffness_factor".into(),
            m.rotation_stiffness_factor.into(),
        );
        engine.insert("new_contacts".into(), m.new_contacts.into());
        engine.insert("threads".into(), toml::Value::Integer(n.threads as i64));
        let mut analysis = toml::Table::new();
        analysis.insert(
            "fit_window".into(),
            toml::Value::Array(l.fit_window.iter().map(|&v| v.into()).collect()),
        );
        let mut output = toml::Table::new();
        output.insert(
            "row_every_steps".into(),
            toml::Value::Integer(l.row_every_steps as i64),
        );
        output.insert(
            "progress_every_steps".into(),
            toml::Value::Integer(l.progress_every_steps as i64),
        );
        output.insert(
            "vtk_every_steps".into(),
            toml::Value::Integer(r.vtk_every_steps as i64),
        );
        output.insert(
            "dump_every_steps".into(),
            toml::Value::Integer(r.dump_every_steps as i64),
        );
        let mut run = toml::Table::new();
        run.insert("solver".into(), r.solver.name().into());
        let mut scene = toml::Table::new();
        scene.insert("run".into(), run.into());
        scene.insert("sample".into(), sample.into());
        scene.insert("material".into(), table(&r.material));
        scene.insert("loading".into(), loading.into());
        scene.insert("engine".into(), engine.into());
        scene.insert("fracture".into(), table(&m.fracture));
        scene.insert("analysis".into(), analysis.into());
        scene.insert("output".into(), output.into());
        scene.insert("static".into(), table(&r.static_params));
        scene
    }
}

/// `value` if the scene set it, else the default in force.
fn or_default<T>(value: Option<T>, default: &mut T) {
    if let Some(v) = value {
        *default = v;
    }
}

impl ResolvedRun {
    pub fn from_scene(scene: &Scene) -> Result<ResolvedRun> {
        let sample: SampleSection = scene.section("sample")?;
        // [material] and [static] are mca-core's own types, read directly
        let material: Material = scene.section("material")?;
        let static_params: StaticParams = scene.section("static")?;
        let l: LoadingSection = scene.section("loading")?;
        let e: EngineSection = scene.section("engine")?;
        let a: AnalysisSection = scene.section("analysis")?;
        let o: OutputSection = scene.section("output")?;
        let r: RunSection = scene.section("run")?;

        let mut numerics = Numerics::default();
        or_default(e.dt_factor, &mut numerics.dt_factor);
        numerics.dt_s = e.dt_s;
        or_default(e.predictor, &mut numerics.predictor);
        numerics.threads = match e.threads {
            None | Some(0) => std::thread::available_parallelism().map_or(1, |n| n.get()),
            Some(t) => t,
        };
        let mut model = InteractionModel::default();
        or_default(e.surface_rule, &mut model.surface_rule);
        or_default(e.friction, &mut model.friction);
        or_default(e.rotation_law, &mut model.rotation_law);
        or_default(
            e.rotation_stiffness_factor,
            &mut model.rotation_stiffness_factor,
        );
        or_default(e.new_contacts, &mut model.new_contacts);
        model.fracture = scene.fracture()?;
        let engine = EngineParams { numerics, model };
        let mut loading = CompressionScene::default();
        or_default(l.velocity_m_s, &mut loading.velocity_m_s);
        if l.ramp_time_s.is_some() {
            loading.ramp_time_s = l.ramp_time_s;
        }
        or_default(l.max_strain, &mut loading.max_strain);
        or_default(l.stop_drop_fraction, &mut loading.stop_drop_fraction);
        or_default(l.stop_strain_past_peak, &mut loading.stop_strain_past_peak);
        or_default(l.max_steps, &mut loading.max_steps);
        loading.static_start = match l.static_start_fraction {
            None | Some(0.0) => None,
            Some(fraction) => Some(StaticStart {
                fraction,
                params: static_params,
            }),
        };
        or_default(a.fit_window, &mut loading.fit_window);
        or_default(o.row_every_steps, &mut loading.row_every_steps);
        or_default(o.progress_every_steps, &mut loading.progress_every_steps);
        // frames are written at exact step counts after each step: the progress interval (which
        // also samples the peak) stays the scene's, so asking for frames never changes a result
        let vtk_every_steps = o.vtk_every_steps.unwrap_or(0);
        let dump_every_steps = o.dump_every_steps.unwrap_or(0);
        let solver = r.solver.unwrap_or_default();
        static_params.validate().map_err(crate::error::core_error)?;
        // the friction of broken pairs is physics the paper does not give: a scene in which
        // pairs can break must state it (no silent physical default)
        let pairs_can_break = solver == Solver::Explicit
            && material.strength_pa.is_finite()
            && !matches!(engine.model.fracture, Fracture::None);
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
            dump_every_steps,
            solver,
            static_params,
        })
    }
}

/// A scene as parsed: the TOML tree after `--set` overrides, kept whole so that each
/// command reads the sections it needs and the resolved scene can be echoed in outputs.
#[derive(Debug, Clone)]
pub struct Scene {
    pub table: toml::Table,
    /// Where the scene came from (a path, or "embedded default").
    pub source: String,
}

/// The largest scene file read: a scene is a few dozen lines; anything this large is not one.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// The sections every scene may have. Anything else at the top level is an error.
const SECTIONS: &[&str] = &[
    "run", "sample", "material", "loading", "engine", "fracture", "analysis", "output", "static",
];

impl Scene {
    /// Reads a scene file, or the embedded default when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Scene> {
        let (text, source) = match path {
            Some(p) => {
                // a regular file of sane size only: a FIFO would block, /dev/zero never end
                let meta = std::fs::metadata(p).map_err(|e| {
                    input_error(format!("cannot read scene file {}: {e}", p.display()))
                })?;
                if !meta.is_file() {
                    return Err(input_error(format!(
                        "scene file {} is not a regular file",
                        p.display()
                    )));
                }
                if meta.len() > MAX_SCENE_BYTES {
                    return Err(input_error(format!(
                        "scene file {} is {} bytes, more than a scene's {MAX_SCENE_BYTES}: is it \
                         the right file?",
                        p.display(),
                        meta.len()
                    )));
                }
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

    /// Checks every section the scene has, whichever command reads it, so that a typo in a
    /// section a command does not use is still an error. A scene with `[material]` is a full
    /// scene: it is resolved as a run resolves it and every range is checked. A scene without it
    /// (e.g. one for `mca sample` alone) has each present section's keys and types checked.
    pub fn check_present_sections(&self) -> Result<()> {
        if self.table.contains_key("material") {
            let resolved = ResolvedRun::from_scene(self)?;
            resolved
                .material
                .validate()
                .and_then(|()| resolved.engine.validate())
                .and_then(|()| resolved.loading.validate())
                .map_err(crate::error::core_error)?;
            return Ok(());
        }
        for name in self.table.keys() {
            match name.as_str() {
                "sample" => self.section::<SampleSection>(name).map(drop),
                "loading" => self.section::<LoadingSection>(name).map(drop),
                "engine" => self.section::<EngineSection>(name).map(drop),
                "fracture" => self.fracture().map(drop),
                "analysis" => self.section::<AnalysisSection>(name).map(drop),
                "output" => self.section::<OutputSection>(name).map(drop),
                "run" => self.section::<RunSection>(name).map(drop),
                "static" => self
                    .section::<StaticParams>(name)
                    .and_then(|p| p.validate().map_err(crate::error::core_error)),
                // `parse` admits only the sections above
                other => Err(input_error(format!("scene key `{other}` is unknown"))),
            }?;
        }
        Ok(())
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
            if value.contains(['\n', '\r']) {
                return Err(input_error(format!(
                    "--set `{key}`: the value holds a line break; it must be one TOML value on \
                     one line (use one --set per key)"
                )));
            }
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
    /// `[fracture]`: mca-core's [`Fracture`] read directly (its variant is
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
pub(crate) fn parse_value(text: &str) -> toml::Value {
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
        assert_eq!(s.pores().porosity, 0.3);
        assert_eq!(s.packing, Packing::SimpleCubic);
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

    /// The names the code prints (`name()`, in summaries and messages) are the names the scene
    /// reads through serde: one spelling per variant, so a summary's value pastes back into a scene.
    #[test]
    fn printed_names_are_the_scene_names() {
        fn check<T>(all: &[T], name: fn(T) -> &'static str)
        where
            T: Copy + PartialEq + std::fmt::Debug + for<'de> Deserialize<'de>,
        {
            for &v in all {
                let parsed: T = toml::Value::String(name(v).into()).try_into().unwrap();
                assert_eq!(parsed, v, "{}", name(v));
            }
        }
        check(&Predictor::ALL, Predictor::name);
        check(&SurfaceRule::ALL, SurfaceRule::name);
        check(&RotationLawKind::ALL, RotationLawKind::name);
        check(&mca_core::StaticMethod::ALL, mca_core::StaticMethod::name);
        check(&Packing::ALL, Packing::name);
        check(&Solver::ALL, Solver::name);
    }

    #[test]
    fn unknown_name_lists_the_allowed_ones() {
        for (set, key, listed) in [
            (
                "engine.predictor=\"three-pass\"",
                "engine.predictor",
                "four-pass",
            ),
            (
                "engine.surface_rule=flat",
                "engine.surface_rule",
                "face-area-plain-ends",
            ),
            (
                "engine.rotation_law=sum",
                "engine.rotation_law",
                "harmonic-mean",
            ),
            ("static.method=lu", "static.method", "cg-block-jacobi"),
            ("sample.packing=hcp", "sample.packing", "sc"),
            ("run.solver=implicit", "run.solver", "static"),
        ] {
            let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
            scene.apply_sets(&[set.into()]).unwrap();
            let err = ResolvedRun::from_scene(&scene).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(key) && msg.contains(listed), "{set}: {msg}");
            assert_eq!(crate::error::exit_code(&err), 2, "{set}");
        }
    }

    /// The names serde lists after "expected" in one of its messages.
    fn expected_names(message: &str) -> Vec<String> {
        let tail = &message[message.find("expected").expect(message)..];
        // up to the end of serde's sentence (the TOML error appends "in `key`" on a new line)
        let sentence = tail.lines().next().unwrap_or_default();
        sentence
            .split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    }

    /// The keys a section type reads, as serde itself lists them for an unknown key.
    fn keys_of<T: for<'de> Deserialize<'de> + std::fmt::Debug>() -> Vec<String> {
        let probe = toml::Table::from_iter([("__probe__".to_string(), toml::Value::Integer(0))]);
        let err = toml::Value::Table(probe).try_into::<T>().unwrap_err();
        expected_names(&err.to_string())
    }

    /// The `[fracture]` keys: `criterion` and every key some criterion reads (found by filling
    /// in each criterion's required keys until it parses, then writing it back).
    fn fracture_keys() -> Vec<String> {
        let probe = toml::Table::from_iter([("criterion".to_string(), "__probe__".into())]);
        let err = toml::Value::Table(probe)
            .try_into::<Fracture>()
            .unwrap_err();
        let mut keys = vec!["criterion".to_string()];
        for criterion in expected_names(&err.to_string()) {
            let mut table = toml::Table::from_iter([("criterion".to_string(), criterion.into())]);
            let fracture = loop {
                match toml::Value::Table(table.clone()).try_into::<Fracture>() {
                    Ok(f) => break f,
                    Err(e) => {
                        let msg = e.to_string();
                        let missing = msg.split("missing field `").nth(1).expect(&msg);
                        let key = missing.split('`').next().unwrap().to_string();
                        table.insert(key, toml::Value::Float(0.0));
                    }
                }
            };
            keys.extend(
                toml::Table::try_from(fracture)
                    .unwrap()
                    .into_iter()
                    .map(|(k, _)| k),
            );
        }
        keys.sort();
        keys.dedup();
        keys
    }

    /// The rows of configs/README.md: `## [section]` headings, then `| `key` | ...` rows.
    fn readme_rows() -> Vec<(String, String)> {
        let text = include_str!("../../../configs/README.md");
        let mut section = None;
        let mut rows = Vec::new();
        for line in text.lines() {
            if let Some(h) = line.strip_prefix("## `[") {
                section = h.split(']').next().map(str::to_string);
            } else if line.starts_with("## ") {
                section = None;
            } else if let (Some(sec), Some(cell)) = (&section, line.strip_prefix("| `")) {
                let key = cell.split('`').next().unwrap();
                rows.push((sec.clone(), key.to_string()));
            }
        }
        rows
    }

    /// Every key the scene reads has a row in configs/README.md under its section, and every
    /// row there names a key the scene reads: the schema and its documentation cannot drift.
    #[test]
    fn every_scene_key_has_a_readme_row_and_every_row_a_key() {
        let schema: Vec<(&str, Vec<String>)> = vec![
            ("run", keys_of::<RunSection>()),
            ("sample", keys_of::<SampleSection>()),
            ("material", keys_of::<Material>()),
            ("loading", keys_of::<LoadingSection>()),
            ("engine", keys_of::<EngineSection>()),
            ("fracture", fracture_keys()),
            ("analysis", keys_of::<AnalysisSection>()),
            ("output", keys_of::<OutputSection>()),
            ("static", keys_of::<StaticParams>()),
        ];
        let sections: Vec<&str> = schema.iter().map(|(s, _)| *s).collect();
        assert_eq!(
            sections, SECTIONS,
            "the schema above lists every section the parser takes"
        );
        let rows = readme_rows();
        for (section, keys) in &schema {
            assert!(!keys.is_empty(), "[{section}] has keys");
            for key in keys {
                assert!(
                    rows.contains(&(section.to_string(), key.clone())),
                    "scene key `{section}.{key}` has no row in configs/README.md"
                );
            }
        }
        for (section, key) in &rows {
            let known = schema
                .iter()
                .any(|(s, keys)| s == section && keys.contains(key));
            assert!(
                known,
                "configs/README.md documents `{section}.{key}`, which no scene reads"
            );
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 384,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5ce7e),
            ..proptest::prelude::ProptestConfig::default()
        })]

        /// Fuzz: any scene text and any `--set` list either resolves, validates and builds its
        /// sample, or is refused with an error; never a panic. Keys are drawn from the real
        /// schema (and misspellings), values from the awkward ones (NaN, ±inf, 1e±308, empty,
        /// wrong types, line breaks, TOML fragments), plus raw text.
        #[test]
        fn any_scene_and_any_set_is_a_result_or_an_error(
            picks in proptest::collection::vec(
                (0usize..64, 0usize..40, proptest::prelude::any::<bool>()), 0..8),
            raw in "[ -~\n\\[\\]=\"]{0,60}",
        ) {
            const KEYS: &[&str] = &[
                "sample.packing", "sample.diameter_m", "sample.base", "sample.height",
                "sample.porosity", "sample.seed", "sample.keep_loading_layers",
                "sample.pore_size", "sample.remove_fragments", "material.young_modulus_pa",
                "material.poisson_ratio", "material.density_kg_m3", "material.strength_pa",
                "loading.velocity_m_s", "loading.ramp_time_s", "loading.max_strain",
                "loading.stop_drop_fraction", "loading.stop_strain_past_peak",
                "loading.max_steps", "engine.dt_factor", "engine.dt_s", "engine.predictor",
                "engine.surface_rule", "engine.friction", "engine.rotation_law",
                "engine.rotation_stiffness_factor", "engine.new_contacts", "engine.threads",
                "fracture.criterion",
                "fracture.alpha", "analysis.fit_window", "output.row_every_steps",
                "output.progress_every_steps", "output.vtk_every_steps", "output.dump_every_steps",
                "run.solver",
                "static.strain", "static.tolerance", "static.max_iterations", "static.method",
                "static.aggregate_d", "sample.porosty", "engine", "nosection.key", "sample.",
                ".base", "sample.base.x",
            ];
            const VALUES: &[&str] = &[
                "nan", "inf", "-inf", "1e308", "1e-300", "-1", "0", "1", "2", "3", "0.3",
                "0.999", "18446744073709551615", "-9223372036854775808", "\"\"", "\"fcc\"",
                "\"sc\"", "sc", "hcp", "\"mises\"", "\"drucker-prager\"", "\"none\"", "static",
                "explicit", "true", "[0.4, 0.9]", "[0.9, 0.4]", "[]", "{}", "{a = 1}",
                "1\n[x]", "\"a\nb\"", "'", "=", "[[x]]", "0x10", "1_000", "2024-01-01",
                "-0.0", "\u{feff}1",
            ];
            let mut sets: Vec<String> = picks
                .iter()
                .map(|&(k, v, valid)| {
                    let key = KEYS[k % KEYS.len()];
                    if valid { format!("{key}={}", VALUES[v % VALUES.len()]) } else { key.to_string() }
                })
                .collect();
            sets.push(raw.clone());
            // a scene text that is the default with the raw text appended
            for text in [DEFAULT_SCENE.to_string(), format!("{DEFAULT_SCENE}\n{raw}"), raw.clone()] {
                let Ok(mut scene) = Scene::parse(&text, "fuzz".into()) else { continue };
                if scene.apply_sets(&sets).is_err() {
                    continue;
                }
                let _ = scene.check_present_sections();
                if let Ok(resolved) = ResolvedRun::from_scene(&scene) {
                    let _ = resolved.to_scene();
                    // build only samples that are small enough to build in a test
                    let sample = resolved.sample.brick();
                    if sample.site_estimate().is_ok_and(|n| n < 20_000)
                        && let Ok(job) = crate::job::Job::prepare(scene) {
                            let _ = job.validate();
                        }
                }
            }
        }
    }

    #[test]
    fn a_line_break_in_a_set_value_is_refused() {
        let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
        let err = scene
            .apply_sets(&["sample.porosity=0.1\nsample.seed = 4".into()])
            .unwrap_err();
        assert!(err.to_string().contains("line break"), "{err}");
        assert_eq!(crate::error::exit_code(&err), 2);
    }

    /// The resolved scene is a fixed point: resolved again, it gives the same scene.
    #[test]
    fn the_resolved_scene_resolves_to_itself() {
        let mut scene = Scene::parse(DEFAULT_SCENE, "default".into()).unwrap();
        scene
            .apply_sets(&["sample.porosity=0.2".into(), "engine.threads=1".into()])
            .unwrap();
        let first = ResolvedRun::from_scene(&scene).unwrap().to_scene();
        let again = Scene {
            table: first.clone(),
            source: "resolved".into(),
        };
        assert_eq!(ResolvedRun::from_scene(&again).unwrap().to_scene(), first);
        for section in SECTIONS {
            assert!(first.contains_key(*section), "[{section}] is written out");
        }
    }

    #[test]
    fn malformed_toml_is_an_input_error() {
        let err = Scene::parse("[sample\nbase = 1", "x".into()).unwrap_err();
        assert_eq!(crate::error::exit_code(&err), 2);
    }
}
