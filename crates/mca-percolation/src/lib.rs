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
