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
//! ### Which estimator, measured
//! With 20 000 trials per size (seed 1), deviation of each estimator from the published
//! threshold, any-direction wrapping criterion:
//!
//! | lattice | L | crossing of R_L, R_{L/2} | mean first-wrap `n*/N` | `R_L(p_c)` |
//! |---|---|---|---|---|
//! | square | 64 | −0.00008 | −0.0093 | 0.688 |
//! | square | 128 | −0.00041 | −0.0056 | 0.694 |
//! | triangular | 64 | −0.00014 | −0.0087 | 0.682 |
//! | sc | 16 | +0.00018 | +0.0007 | 0.460 |
//! | sc | 32 | −0.00001 | +0.0002 | 0.461 |
//! | bcc | 32 | −0.00012 | +0.0001 | 0.462 |
//! | fcc | 16 | −0.00005 | +0.0002 | 0.464 |
//! | fcc | 32 | +0.00002 | +0.0001 | 0.463 |
//!
//! The crossing is within its statistical error (a few 1e-4) everywhere; the mean
//! first-wrap point is good in 3D but biased by ~`L^(-3/4)` in 2D; the wrapping
//! probability at `p_c` is about 0.69 on the square torus (the exact universal value is
//! 0.690473725), about 0.68 on the sheared torus of the triangular lattice, and about
//! 0.46 on a cubic torus in 3D, which is why a fixed level of 0.5 would be biased.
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
pub use newman_ziff::{FirstWrap, Scratch, run_trial, trial_rng};
pub use threshold::{
    Criterion, Method, Par, ThresholdConfig, ThresholdError, ThresholdEstimate, WrapCurve,
    estimate_threshold, sample_first_wraps,
};
