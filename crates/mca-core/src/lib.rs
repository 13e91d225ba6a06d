//! # mca-core
//!
//! The movable cellular automaton (MCA) physics specified in docs/model.md (Smolin et al., Eng. Fract.
//! Mech. 130 (2014) 53–64): state as struct of arrays, the fixed stage sequence of a time step,
//! interaction laws, fracture criteria, boundary conditions, the uniaxial compression scene and
//! the observer through which a run reports.
//!
//! Must not know about: files, TOML/JSON/CSV, the command line, progress bars.
//!
//! Code map: [`material`] (E, ν, ρ, σc → G, K, D, c_p), [`state`] (arrays), [`surface`]
//! (free-surface rules), [`law`] (normal, shear, rotation, contact), [`fracture`] (criteria),
//! [`boundary`] (kinematic conditions), [`timestep`] (dt and its limit), [`step`] (the stages,
//! with their scratch in the private `workspace`), [`simulation`] (a stepped simulation with its
//! own thread pool), [`observe`] (rows, progress, cancel), [`compression`] (the paper's scene and
//! its summary), [`quasistatic`] (E_eff and ν_eff from a static solve of the linearised
//! interaction, without time integration).
//!
//! ```
//! use mca_core::{CompressionScene, EngineParams, Material, Numerics, Recorder, run_compression};
//! use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
//!
//! let brick = BrickSpec { packing: Packing::Fcc, diameter_m: 1e-6, base: 4.0, height: 6.0 };
//! let sample = Sample::build(brick, PoreSpec { porosity: 0.0, ..PoreSpec::default() }).unwrap();
//! let material = Material::zro2(f64::INFINITY); // E = 80 GPa, ν = 0.3, no fracture
//! let numerics = Numerics { threads: 1, ..Numerics::default() };
//! let engine = EngineParams { numerics, ..EngineParams::default() };
//! let scene = CompressionScene { max_strain: 2e-3, velocity_m_s: 1.0, ..CompressionScene::default() };
//! let mut rows = Recorder::default();
//! let report = run_compression(&sample, &material, &engine, &scene, &mut rows).unwrap();
//! assert!(report.complete);
//! let e = report.summary.e_eff_pa;
//! assert!(e > 60e9 && e < 85e9, "E_eff = {e}");
//! assert!(!rows.rows.is_empty());
//! ```
//!
//! A driver that can be cancelled (Ctrl-C) and snapshots the state: implement [`Observer`];
//! `progress` gets read access to the [`State`] and returns [`Control::Stop`] to stop, after
//! which the report has `complete == false` and `stop == StopReason::Cancelled`.
//!
//! ```
//! use mca_core::compression::CompressionRun;
//! use mca_core::{CompressionScene, Control, DiagramRow, EngineParams, Material, Observer, Progress, State, StopReason};
//! use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
//!
//! struct StopAfter(u64, usize);
//! impl Observer for StopAfter {
//!     fn row(&mut self, _row: &DiagramRow) { self.1 += 1; }
//!     fn progress(&mut self, p: &Progress, state: &State) -> Control {
//!         // a snapshot would read state.automata.position, .stress, state.pairs.state here
//!         assert_eq!(state.n_automata(), 270);
//!         if p.step >= self.0 { Control::Stop } else { Control::Continue }
//!     }
//! }
//! let brick = BrickSpec { packing: Packing::Fcc, diameter_m: 1e-6, base: 5.0, height: 7.5 };
//! let sample = Sample::build(brick, PoreSpec::default()).unwrap();
//! let scene = CompressionScene { progress_every_steps: 100, ..CompressionScene::default() };
//! let run = CompressionRun::new(&sample, &Material::zro2(2e9), &EngineParams::default(), &scene).unwrap();
//! let report = run.run(&mut StopAfter(300, 0));
//! assert_eq!(report.stop, StopReason::Cancelled);
//! assert!(!report.complete);
//! assert_eq!(report.summary.steps, 300);
//! ```

pub mod boundary;
pub mod compression;
pub mod contact;
mod elastic_start;
pub mod error;
pub mod fracture;
pub mod law;
pub mod material;
pub mod observe;
pub mod palette;
pub mod quasistatic;
pub mod simulation;
pub mod state;
pub mod step;
pub mod surface;
pub mod timestep;
mod workspace;

pub use compression::{
    CompressionScene, ElasticStart, RunCheckpoint, RunReport, StaticStart, StopReason, Summary,
    default_ramp_time_s, run_compression,
};
pub use error::{CoreError, ErrorKind};
pub use fracture::Fracture;
pub use law::RotationLawKind;
pub use material::Material;
pub use observe::{Control, DiagramRow, NoObserver, Observer, Progress, Recorder};
pub use quasistatic::{
    ElasticField, StaticMethod, StaticOperator, StaticParams, StaticReport, solve_field,
    solve_modulus,
};
pub use simulation::{
    Energy, EngineParams, InteractionModel, Numerics, Simulation, SimulationSnapshot,
};
pub use state::{PairState, State};
pub use step::{Predictor, StageTimers};
pub use surface::SurfaceRule;
