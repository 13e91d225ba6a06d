//! The loading diagram as CSV: one header and one row format, shared by `mca run` (streamed)
//! and sweeps (one file per run).

use mca_core::DiagramRow;

/// The header line (without newline).
pub const HEADER: &str =
    "step,time_s,strain,stress_pa,lateral_strain,kinetic_energy_j,elastic_energy_j,broken_pairs";

/// One row (without newline); floats in exponent form, exact to round-trip.
pub fn row(r: &DiagramRow) -> String {
    format!(
        "{},{:e},{:e},{:e},{:e},{:e},{:e},{}",
        r.step,
        r.time_s,
        r.strain,
        r.stress_pa,
        r.lateral_strain,
        r.kinetic_energy_j,
        r.elastic_energy_j,
        r.broken_pairs
    )
}
