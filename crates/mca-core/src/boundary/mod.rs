//! Boundary conditions, one file each, behind [`BoundaryCondition`]: a condition names groups of
//! automata (a `u8` per automaton in the state, 0 = free) and prescribes, at any time, velocity
//! components for each group. The stages apply the table per automaton, so a condition costs no
//! call per automaton. The reaction is the internal force on a group, read after the step.
//!
//! Knows nothing about the interaction laws.

pub mod uniaxial;

pub use uniaxial::UniaxialCompression;

/// Number of groups a condition may use (group 0 is always free).
pub const MAX_GROUPS: usize = 4;

/// Prescribed velocity components per group: `Some(v)` overrides that component.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Prescribed {
    pub velocity: [[Option<f64>; 3]; MAX_GROUPS],
}

impl Prescribed {
    #[inline(always)]
    pub fn apply(&self, group: u8, v: &mut [f64; 3]) {
        if group != 0 {
            let g = &self.velocity[group as usize];
            for a in 0..3 {
                if let Some(x) = g[a] {
                    v[a] = x;
                }
            }
        }
    }
}

/// A kinematic boundary condition.
pub trait BoundaryCondition: Send + Sync {
    fn name(&self) -> &'static str;
    /// The velocity overrides at time `t` (s).
    fn prescribed(&self, t: f64) -> Prescribed;
}
