//! The interaction laws of a pair, one file each: the many-body normal law, the tangential law
//! with its objective history rotation, the relative-rotation moment and the compression-only
//! frictional contact of broken pairs (docs/model.md "Laws", "Relative rotation", "Broken
//! pairs and the post-peak branch").
//!
//! Each law is a small `Copy` struct of precomputed constants with `#[inline]` kernels on plain
//! numbers, so the pair stage stays branch-light and allocation-free. The laws know nothing
//! about arrays, stages or threads. Single material: the constants are those of one
//! `Material` (heterogeneous materials would make them per-pair lookups).

pub mod contact;
pub mod normal;
pub mod rotation;
pub mod shear;

pub use contact::CoulombContact;
pub use normal::NormalLaw;
pub use rotation::{RotationLaw, RotationLawKind};
pub use shear::{Rotation, ShearLaw, rotate};
