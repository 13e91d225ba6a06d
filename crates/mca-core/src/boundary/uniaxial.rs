//! Uniaxial compression (S0 §3): the top loading layer moves down with one velocity, ramped
//! smoothly from 0 to v over the ramp time t_r as v(t) = v·½(1 − cos(π t/t_r)) (C¹: no jerk at
//! either end) and constant afterwards; the bottom layer is fixed in z; every automaton moves
//! freely in x and y and rotates freely (frictionless platens).

use super::{BoundaryCondition, Prescribed};

/// Group of the bottom loading layer.
pub const BOTTOM: u8 = 1;
/// Group of the top loading layer.
pub const TOP: u8 = 2;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniaxialCompression {
    /// Final speed of the top layer, m/s (> 0 compresses).
    pub velocity_m_s: f64,
    /// Ramp time t_r, s (0: a step in velocity).
    pub ramp_time_s: f64,
}

impl UniaxialCompression {
    /// Downward speed of the top layer at time t.
    pub fn top_speed(&self, t: f64) -> f64 {
        if t >= self.ramp_time_s {
            self.velocity_m_s
        } else {
            self.velocity_m_s * 0.5 * (1.0 - (std::f64::consts::PI * t / self.ramp_time_s).cos())
        }
    }

    /// Top displacement at time t (the integral of the speed), m.
    pub fn top_displacement(&self, t: f64) -> f64 {
        let tr = self.ramp_time_s;
        let v = self.velocity_m_s;
        if t >= tr {
            v * (t - 0.5 * tr)
        } else {
            let w = std::f64::consts::PI / tr;
            0.5 * v * (t - (w * t).sin() / w)
        }
    }
}

impl BoundaryCondition for UniaxialCompression {
    fn name(&self) -> &'static str {
        "uniaxial-compression"
    }

    fn prescribed(&self, t: f64) -> Prescribed {
        let mut p = Prescribed::default();
        p.velocity[BOTTOM as usize][2] = Some(0.0);
        p.velocity[TOP as usize][2] = Some(-self.top_speed(t));
        p
    }
}
