//! Top-drive controllers: the drives' design on a string ([`setup`], [`lqr`]), the
//! measurement channels a drive reads through ([`channels`]), and drives of a user's own
//! ([`Controller`]). The drives' laws and `[drive]` sections are plug-ins in
//! [`crate::drives`], one file each; their types are re-exported here.

pub mod channels;
pub mod lqr;
pub mod setup;

pub use crate::drives::lqr::{LqrLaw, TwoModeTerms};
pub use crate::drives::motor_torque::MotorTorqueLaw;
pub use crate::drives::{
    limited_voltage, Drive, DriveInput, DriveOutput, Limits, Measurements, MAX_FILTERS,
};

/// Seeded Gaussian noise (xorshift64* and Box–Muller), so a run is reproducible.
#[derive(Clone, Debug)]
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    /// A generator with the given seed.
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

impl Limits {
    /// The limits of a validated parameter set's motor.
    pub fn of(p: &crate::model::Params) -> Self {
        let mo = p.motor();
        let limits = p.motor_limits();
        Limits {
            current_a: limits.current_a,
            voltage_v: limits.voltage_v,
            resistance: mo.resistance_ohm,
            torque_per_amp: mo.gear_ratio * mo.torque_constant_n_m_a,
            loop_gain: mo.inductance_h * mo.limit_loop_rad_s,
        }
    }
}

/// A drive of your own: it reads the sampled measurements at its update rate and returns the
/// motor voltage, held until its next update (a zero-order hold, like the built-in sampled
/// drives). It may keep state. Install it with [`crate::sim::Stepper::set_controller`] on a
/// scenario whose drive acts through the DC motor; the motor's current and voltage limits
/// (`[motor]`) still apply to what it returns. The simulation calls it through a trait
/// object once per update, never in the integrator's inner loop.
///
/// ```
/// use drillsim::controllers::{Controller, DriveInput, Measurements};
/// /// A proportional speed loop around a fixed voltage, at 50 Hz.
/// struct Speed { v0: f64, gain: f64 }
/// impl Controller for Speed {
///     fn period_s(&self) -> f64 { 0.02 }
///     fn command(&mut self, m: &Measurements, input: &DriveInput) -> Result<f64, String> {
///         Ok(self.v0 + self.gain * (input.omega_set - m.table_speed))
///     }
/// }
/// let mut s = drillsim::scenario::Scenario::default();
/// s.set("simulation.duration_s=2").unwrap();
/// s.set("simulation.metrics_window_s=1").unwrap();
/// let model = drillsim::model::Drillstring::new(&s).unwrap();
/// let mut run = drillsim::sim::Stepper::new(&model).unwrap();
/// run.set_controller(Box::new(Speed { v0: 650.0, gain: 20.0 })).unwrap();
/// run.advance_to(2.0, |_| {}).unwrap();
/// ```
pub trait Controller: Send {
    /// Update period (s), > 0.
    fn period_s(&self) -> f64;
    /// The motor voltage (V) for the measurements `m` (through the drive's channels:
    /// sampled, noisy, as `[measurement]` says) and the operation's set point `input`
    /// (speed ω_set and reference angle θ_ref) at the time `m.t`. An error (or a voltage
    /// that is not finite) stops the run with `SolveError::ControllerFailed` at that time.
    fn command(&mut self, m: &Measurements, input: &DriveInput) -> Result<f64, String>;
}
