//! mca-core's integration tests (one binary): closed forms, conservation laws, objectivity,
//! dense elasticity, properties, determinism and the compression scene.

mod compression;
mod conservation;
mod determinism;
mod elastic_start;
mod elasticity;
mod extremes;
mod helpers;
mod new_contacts;
mod properties;
mod quasistatic;
mod surface;
mod two_automata;
