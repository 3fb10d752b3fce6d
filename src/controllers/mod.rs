//! Top-drive controllers. A drive reads [`Measurements`] (what a rig can measure, never
//! the simulator's internals) and returns the motor voltage. New drives plug in as
//! variants of [`Drive`], dispatched by `match`, so the integration loop stays free of
//! dynamic dispatch.

pub mod lqr;

/// Surface (and, where a scenario allows a downhole tool, bit) measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    pub t: f64,
    /// Armature current (A); 0 without a motor.
    pub current: f64,
    /// Rotary table angle (rad) and speed (rad/s).
    pub table_angle: f64,
    pub table_speed: f64,
    /// Downhole channel: bit angle (rad) and speed (rad/s), for drives that need them.
    pub bit_angle: f64,
    pub bit_speed: f64,
}

/// The LQR law's fixed parts: V_c = V_ref − K (x − x_d) (Eq. 16, SPEC §5).
#[derive(Clone, Debug, PartialEq)]
pub struct LqrLaw {
    pub gains: [f64; 5],
    pub v_ref: f64,
    /// I_ss (A): the steady current at ω_d.
    pub current: f64,
    /// Δ_ss = T_ss / K_t (rad): the steady twist.
    pub twist: f64,
    pub omega_d: f64,
    pub switch_on_s: f64,
    /// Table angle at switch-on, once switched on.
    pub angle_on: Option<f64>,
}

/// The drive of a simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Constant voltage V_ref for ω_d (SPEC §5), ramped from 0 over `ramp_s` from rest.
    Conventional { v_ref: f64, ramp_s: f64 },
    /// STRS: the speed set point of the ideal source behind the virtual spring–damper.
    Strs { omega_d: f64, ramp_s: f64 },
    /// LQR; conventional (ramped) until switched on.
    Lqr { law: LqrLaw, ramp_s: f64 },
}

fn ramp(value: f64, t: f64, ramp_s: f64) -> f64 {
    if ramp_s > 0.0 && t < ramp_s {
        value * t / ramp_s
    } else {
        value
    }
}

impl Drive {
    /// The command for the measurements `m`: motor voltage (V), or for STRS the speed set
    /// point (rad/s).
    #[inline]
    pub fn command(&self, m: &Measurements) -> f64 {
        match self {
            Drive::Conventional { v_ref, ramp_s } => ramp(*v_ref, m.t, *ramp_s),
            Drive::Strs { omega_d, ramp_s } => ramp(*omega_d, m.t, *ramp_s),
            Drive::Lqr { law, ramp_s } => match law.angle_on {
                None => ramp(law.v_ref, m.t, *ramp_s),
                Some(angle_on) => {
                    let k = &law.gains;
                    let w = law.omega_d;
                    let err = [
                        m.current - law.current,
                        m.table_angle - (angle_on + w * (m.t - law.switch_on_s)),
                        m.table_speed - w,
                        (m.table_angle - m.bit_angle) - law.twist,
                        m.bit_speed - w,
                    ];
                    law.v_ref - (0..5).map(|i| k[i] * err[i]).sum::<f64>()
                }
            },
        }
    }

    /// Time at which the drive changes its law (the LQR switch-on), if it is still ahead.
    pub fn switch_time(&self) -> Option<f64> {
        match self {
            Drive::Lqr { law, .. } if law.angle_on.is_none() => Some(law.switch_on_s),
            _ => None,
        }
    }

    /// Switches the law at its switch time; the angle reference starts at the table angle.
    pub fn switch_on(&mut self, table_angle: f64) {
        if let Drive::Lqr { law, .. } = self {
            law.angle_on = Some(table_angle);
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Drive::Conventional { .. } => "conventional",
            Drive::Strs { .. } => "strs",
            Drive::Lqr { .. } => "lqr",
        }
    }
}
