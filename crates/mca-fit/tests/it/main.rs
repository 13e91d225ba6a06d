//! mca-fit's integration tests (one binary): the error paths, the paper's laws, and the NIST
//! StRD certified problems.

mod errors;
mod laws;
mod nist;
