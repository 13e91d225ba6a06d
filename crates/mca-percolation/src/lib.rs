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
//! ## Clusters of any graph
//!
//! Sites are `u32` ids `0..n`; the caller gives occupancy as `&[bool]` and adjacency as
//! an edge list ([`Clusters::from_edges`]), a neighbour function
//! ([`Clusters::from_neighbours`]) or a petgraph [`UnGraph`](petgraph::graph::UnGraph)
//! ([`Clusters::from_graph`]). Only edges between two occupied sites join. Cluster ids
//! are numbered in order of each cluster's smallest site, so they are deterministic.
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
//!
//! [`classify`] sorts the clusters of a brick (or any body) against pairs of opposite
//! faces: spanning (touches both faces of some pair), closed (touches no face), open
//! (the rest), with the volume fraction of each. `examples/user_graph.rs` is a worked
//! example on a user-defined graph.
//!
//! ## Thresholds on periodic lattices
//!
//! [`Lattice`] builds the square, triangular, simple cubic, bcc and fcc lattices of
//! linear size `L` with periodic wrap (bcc and fcc in their conventional cubic cells:
//! `2 L³` and `4 L³` sites). [`estimate_threshold`] runs Newman–Ziff trials (Newman &
//! Ziff, PRE 64, 016706 (2001)): sites are occupied one by one in a random order, clusters
//! merged by union-find, and a cluster that winds around the torus is detected exactly
//! from the displacement vectors stored with the union-find. The first-wrap occupations
//! give `R_L(p)` by binomial convolution, and `p_c` is where the curves of sizes `L`
//! and `L/2` cross (see [`Method`] for why, and for the alternatives).
//!
//! ```
//! use mca_percolation::{LatticeKind, ThresholdConfig, estimate_threshold};
//!
//! let est = estimate_threshold(&ThresholdConfig::new(LatticeKind::SimpleCubic, 8, 400, 1))
//!     .unwrap();
//! assert!((est.pc - 0.3116).abs() < 5.0 * est.pc_stderr + 0.003);
//! ```
//!
//! ### Which estimator
//! The crossing of `R_L` and `R_{L/2}` is used because the wrapping probability at `p_c` is not
//! a universal 0.5 (it depends on the lattice's torus), so a fixed level would be biased, and the
//! mean first-wrap point carries a finite-size bias that is large in 2D. The crate's README gives
//! the measured deviations of the three estimators and the command that measures them.
//!
//! ### Determinism
//! Trial `t` uses its own ChaCha8 stream derived from `(seed, t)` and results are
//! gathered in trial order, so an estimate is bitwise identical for any thread count.

mod classify;
mod clusters;
mod lattice;
mod newman_ziff;
mod threshold;

pub use classify::{Classification, classify};
pub use clusters::{ClusterError, Clusters, NO_CLUSTER};
pub use lattice::{Hop, Lattice, LatticeError, LatticeKind};
pub use newman_ziff::FirstWrap;
pub use threshold::{
    Criterion, Method, Par, ThresholdConfig, ThresholdError, ThresholdEstimate, WrapCurve,
    estimate_threshold, sample_first_wraps,
};
