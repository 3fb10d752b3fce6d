//! Top-drive controllers. A drive reads [`Measurements`] (what a rig can measure, never
//! the simulator's internals) and returns the motor voltage. New drives plug in as
//! variants of [`Drive`], dispatched by `match`, so the integration loop stays free of
//! dynamic dispatch.

pub mod lqr;

/// Surface (and, where a scenario allows a downhole tool, bit) measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    pub t: f64,
    /// Armature current (A).
    pub current: f64,
    /// Rotary table angle (rad) and speed (rad/s).
    pub table_angle: f64,
    pub table_speed: f64,
}

/// The drive of a simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Constant voltage V_ref for ω_d (SPEC §5), optionally ramped from 0 over `ramp_s`.
    Conventional { v_ref: f64, ramp_s: f64 },
}

impl Drive {
    /// Motor voltage (V) for the measurements `m`.
    #[inline]
    pub fn command(&mut self, m: &Measurements) -> f64 {
        match *self {
            Drive::Conventional { v_ref, ramp_s } => {
                if ramp_s > 0.0 && m.t < ramp_s {
                    v_ref * m.t / ramp_s
                } else {
                    v_ref
                }
            }
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Drive::Conventional { .. } => "conventional",
        }
    }
}
