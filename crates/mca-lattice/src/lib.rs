//! # mca-lattice
//!
//! Packings (fcc, simple cubic), brick samples with their loading layers, pores made by
//! removing automata at random, and the flat nearest-neighbour pair list the physics runs on.
//!
//! Owns: site positions, pair arrays with `u32` ids, contact area and cell volume of a
//! packing, pore placement (seeded and portable), removal of load-free fragments, the
//! sample's pore-cluster report (computed with `mca-percolation`).
//!
//! Must not know about: forces, stresses, time stepping, files or the command line.
//!
//! ```
//! use mca_lattice::{BrickSpec, Packing, PoreSpec, Sample};
//! let brick = BrickSpec { packing: Packing::Fcc, diameter_m: 1e-6, base: 10.0, height: 15.0 };
//! let sample = Sample::build(brick, PoreSpec { porosity: 0.1, seed: 7, ..PoreSpec::default() }).unwrap();
//! assert_eq!(sample.report.n_sites, 2058);
//! assert_eq!(sample.report.n_pores, 206); // round(0.1 · 2058)
//! ```

mod brick;
mod error;
mod packing;
mod sample;

pub use brick::{Brick, BrickSpec, HalfAdjacency, MAX_DIAMETER_M, MIN_DIAMETER_M, PairList, csr};
pub use error::LatticeError;
pub use packing::Packing;
pub use sample::{PoreReport, PoreSpec, Sample, SampleReport};
