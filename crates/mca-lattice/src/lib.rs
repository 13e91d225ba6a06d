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
