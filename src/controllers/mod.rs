//! Top-drive controllers. A drive reads [`Measurements`] (what a rig can measure, never
//! the simulator's internals) and returns the motor voltage. New drives plug in as
//! variants of [`Drive`], dispatched by `match`, so the integration loop stays free of
//! dynamic dispatch.

pub mod channels;
pub mod lqr;
pub mod setup;

/// Surface (and, where a scenario allows a downhole tool, bit) measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    pub t: f64,
    /// Armature current (A) and the voltage last applied (V); 0 without a motor.
    pub current: f64,
    pub voltage: f64,
    /// Rotary table angle (rad) and speed (rad/s).
    pub table_angle: f64,
    pub table_speed: f64,
    /// Surface torque (the kelly's torque, N m) and hook load (N).
    pub surface_torque: f64,
    pub hook_load: f64,
    /// Downhole channel: bit angle (rad) and speed (rad/s), for drives that need them.
    pub bit_angle: f64,
    pub bit_speed: f64,
}

impl Measurements {
    /// Channel k in the order of `scenario::CHANNELS`.
    pub fn channel(&self, k: usize) -> f64 {
        [
            self.current,
            self.voltage,
            self.table_angle,
            self.table_speed,
            self.surface_torque,
            self.hook_load,
            self.bit_angle,
            self.bit_speed,
        ][k]
    }
    pub fn set_channel(&mut self, k: usize, v: f64) {
        let slot = match k {
            0 => &mut self.current,
            1 => &mut self.voltage,
            2 => &mut self.table_angle,
            3 => &mut self.table_speed,
            4 => &mut self.surface_torque,
            5 => &mut self.hook_load,
            6 => &mut self.bit_angle,
            _ => &mut self.bit_speed,
        };
        *slot = v;
    }
}

/// Seeded Gaussian noise (xorshift64* and Box–Muller), so a run is reproducible.
#[derive(Clone, Debug)]
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        Noise {
            state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1,
            spare: None,
        }
    }
    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let v = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// A standard normal variate.
    pub fn gauss(&mut self) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
    /// A noise sample of standard deviation `sigma` (no draw when it is 0).
    pub fn sample(&mut self, sigma: f64) -> f64 {
        if sigma > 0.0 {
            sigma * self.gauss()
        } else {
            0.0
        }
    }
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
    /// A virtual spring–damper (STRS through the motor, or the SoftSpeed PI) realised by the
    /// DC motor with a current loop.
    MotorTorque(MotorTorqueLaw),
}

/// T_v = K (θ_set − φ_rt + θ₀) + C (ω_set − φ̇_rt), made by the motor: the current command
/// I_c = T_v / (n K_m), and V = R_m I_c + n K_m φ̇_rt + L ω_c (I_c − I), so that
/// dI/dt = (R_m/L + ω_c)(I_c − I).
#[derive(Clone, Debug, PartialEq)]
pub struct MotorTorqueLaw {
    pub stiffness: f64,
    pub damping: f64,
    pub omega_d: f64,
    pub ramp_s: f64,
    /// Wind-up that carries the steady load: θ₀ = n K_m I_ss / K.
    pub wind_up: f64,
    /// Table angle at t = 0 (its reference starts there).
    pub angle_0: f64,
    pub current_loop: f64,
    /// n K_m, R_m, L.
    pub torque_per_amp: f64,
    pub resistance: f64,
    pub inductance: f64,
}

impl MotorTorqueLaw {
    /// Speed set point and its integral (the reference angle) at t, with the ramp.
    fn set_point(&self, t: f64) -> (f64, f64) {
        let w = self.omega_d;
        if self.ramp_s > 0.0 && t < self.ramp_s {
            (w * t / self.ramp_s, 0.5 * w * t * t / self.ramp_s)
        } else if self.ramp_s > 0.0 {
            (w, w * (t - 0.5 * self.ramp_s))
        } else {
            (w, w * t)
        }
    }

    pub fn virtual_torque(&self, m: &Measurements) -> f64 {
        let (w, theta) = self.set_point(m.t);
        self.stiffness * (theta + self.angle_0 - m.table_angle + self.wind_up)
            + self.damping * (w - m.table_speed)
    }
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
            Drive::MotorTorque(law) => {
                let i_cmd = law.virtual_torque(m) / law.torque_per_amp;
                law.resistance * i_cmd
                    + law.torque_per_amp * m.table_speed
                    + law.inductance * law.current_loop * (i_cmd - m.current)
            }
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
            Drive::MotorTorque(_) => "motor-torque",
        }
    }
}
