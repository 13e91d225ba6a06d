//! # mca-percolation
//!
//! Site-percolation cluster analysis on arbitrary graphs, and Newman–Ziff estimation of
//! site-percolation thresholds on built-in periodic lattices.
//!
//! Owns: cluster labels and sizes, spanning tests between site sets, closed vs spanning
//! fractions, the built-in lattices, the threshold estimator.
//!
//! Must not know about: automata, forces, samples, files or the command line. It depends
//! on no other mca crate and is usable on its own.
//!
//! ```
//! use mca_percolation::{Clusters, classify};
//!
//! // a 4-site ring 0-1-2-3-0 with site 2 empty: one cluster {3, 0, 1}
//! let occupied = [true, true, false, true];
//! let ring = [(0, 1), (1, 2), (2, 3), (3, 0)];
//! let c = Clusters::from_edges(&occupied, ring);
//! assert_eq!(c.len(), 1);
//! assert_eq!(c.largest(), Some((0, 3)));
//! let k = classify(&c, &[(&[0], &[3])]);
//! assert_eq!(k.spanning_fraction, 1.0);
//! ```

mod classify;
mod clusters;
mod lattice;
mod newman_ziff;
mod threshold;

pub use classify::{Classification, classify};
pub use clusters::{ClusterError, Clusters, NO_CLUSTER};
pub use lattice::{Hop, Lattice, LatticeError, LatticeKind};
pub use newman_ziff::{FirstWrap, Scratch, run_trial, trial_rng};
pub use threshold::{
    Criterion, Method, Par, ThresholdConfig, ThresholdError, ThresholdEstimate, WrapCurve,
    estimate_threshold, sample_first_wraps,
};
