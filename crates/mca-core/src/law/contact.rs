//! Broken pairs (docs/model.md "Broken pairs and the post-peak branch"): compression only, no re-bonding, and a
//! Coulomb cap on the shear stress and the moment: |τ| ≤ μ_f |σ|, |μ|/R ≤ μ_f |σ|.
//! The gap is tracked with the contact distance r_c set when the pair opens: it stays open
//! while r ≥ r_c and only min(r, r_c) drives its normal increment.

use crate::state::{dot, scale};

#[derive(Debug, Clone, Copy)]
pub struct CoulombContact {
    pub friction: f64,
    pub radius: f64,
}

impl CoulombContact {
    /// The effective distance increment of a broken pair moving from `r_old` to `r_new`.
    #[inline(always)]
    pub fn effective_increment(r_old: f64, r_new: f64, r_c: f64) -> f64 {
        r_new.min(r_c) - r_old.min(r_c)
    }

    /// Caps τ and μ of a compressed broken pair (`sigma` ≤ 0). An infinite friction caps
    /// nothing (written out, so that ∞ · 0 at σ = 0 never reaches a comparison).
    #[inline(always)]
    pub fn cap(&self, sigma: f64, tau: [f64; 3], mu: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        if self.friction == f64::INFINITY {
            return (tau, mu);
        }
        let limit = self.friction * sigma.abs();
        let t2 = dot(tau, tau);
        let tau = if t2 > limit * limit {
            scale(tau, limit / t2.sqrt())
        } else {
            tau
        };
        let mlimit = limit * self.radius;
        let m2 = dot(mu, mu);
        let mu = if m2 > mlimit * mlimit {
            scale(mu, mlimit / m2.sqrt())
        } else {
            mu
        };
        (tau, mu)
    }
}
