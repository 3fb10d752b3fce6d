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
    /// Time of the measurement (s).
    pub t: f64,
    /// Armature current (A) and the voltage last applied (V); 0 without a motor.
    pub current: f64,
    /// Motor voltage last applied (V).
    pub voltage: f64,
    /// Rotary table angle (rad) and speed (rad/s).
    pub table_angle: f64,
    /// Rotary table speed (rad/s).
    pub table_speed: f64,
    /// Surface torque (the kelly's torque, N m) and hook load (N).
    pub surface_torque: f64,
    /// Hook load (N).
    pub hook_load: f64,
    /// Downhole channel: bit angle (rad) and speed (rad/s), for drives that need them.
    pub bit_angle: f64,
    /// Bit speed (rad/s).
    pub bit_speed: f64,
    /// The pipe's middle: angle (rad) and speed (rad/s), for the two-mode LQR (an
    /// along-string sensor, or the observer's estimate); 0 for other drives.
    pub middle_angle: f64,
    /// Speed of the pipe's middle (rad/s).
    pub middle_speed: f64,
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
    /// Sets channel k in the order of `scenario::CHANNELS`.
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

/// The LQR law's fixed parts: V_c = V_ref − K (x − x_d) (Eq. 16, SPEC §5).
#[derive(Clone, Debug, PartialEq)]
pub struct LqrLaw {
    /// K₁…K₅ of Eq. 16.
    pub gains: [f64; 5],
    /// V_ref at the design speed `omega_d`; at another set point it scales with it.
    pub v_ref: f64,
    /// I_ss (A): the steady current at ω_d.
    pub current: f64,
    /// Δ_ss = T_ss / K_t (rad): the steady twist.
    pub twist: f64,
    /// The design speed ω_d (rad/s).
    pub omega_d: f64,
    /// The time the LQR takes over from the conventional law (s).
    pub switch_on_s: f64,
    /// Whether the LQR is on (else the conventional law holds).
    pub on: bool,
    /// The bit states come from the observer, not a downhole channel.
    pub observer_feedback: bool,
    /// The two-mode model: gains K₁…K₇ on [I, φ_rt, φ̇_rt, φ_rt − φ_m, φ̇_m, φ_m − φ_b,
    /// φ̇_b] (`gains` then holds K₁, K₂, K₃, K₆, K₇ in its slots 0–4: the one-mode law's
    /// table terms and, on the lower twist and the bit speed, its twist and bit terms).
    pub two_mode: Option<TwoModeTerms>,
}

/// The two-mode law's middle-node terms: K₄ on φ_rt − φ_m and K₅ on φ̇_m, and the
/// steady twists of the upper and (in `LqrLaw::twist`) the lower spring.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoModeTerms {
    /// K₄, on the upper twist φ_rt − φ_m.
    pub upper_twist_gain: f64,
    /// K₅, on the middle's speed φ̇_m.
    pub middle_speed_gain: f64,
    /// The upper spring's steady twist (rad).
    pub upper_twist: f64,
}

/// What a drive reads besides the measurements: the operation's speed set point and the
/// drive's own reference angle (a state of the simulation, `model::StateIndex`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveInput {
    /// The operation's speed set point ω_set (rad/s).
    pub omega_set: f64,
    /// The drive's reference angle θ_ref (rad): ω_set integrated by the solver (slowed by
    /// the anti-windup while a limit cuts the command). It starts at the table angle plus
    /// the steady wind-up of the scenario's drive (0 for the conventional drive), so an
    /// angle-based law needs no integrator of its own.
    pub reference_angle: f64,
}

/// A drive's output: the command, the rate of its reference angle, and whether a limit
/// cut the command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveOutput {
    /// Motor voltage (V), or for STRS the speed set point (rad/s).
    pub command: f64,
    /// ω_set, less the anti-windup correction while limited (rad/s).
    pub reference_rate: f64,
    /// Whether a current or voltage limit cut the command.
    pub limited: bool,
}

/// The top drive's current and voltage limits (SPEC §7; off by default).
///
/// The current limit acts as a current loop that takes over from the command: the voltage
/// is capped at V_max⁺ = R_m I_max + n K_m φ̇_rt + L ω_l (I_max − I), which makes
/// dI/dt = (R_m/L + ω_l)(I_max − I) whenever the command asks for more (and likewise
/// below −I_max); then the voltage is clamped to ±V_max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Armature current limit (A), if any.
    pub current_a: Option<f64>,
    /// Motor voltage limit (V), if any.
    pub voltage_v: Option<f64>,
    /// Armature resistance R_m (Ω).
    pub resistance: f64,
    /// n K_m (N m/A): table torque per ampere.
    pub torque_per_amp: f64,
    /// L ω_l (V/A): the limiter loop's gain.
    pub loop_gain: f64,
}

impl Limits {
    /// No limits.
    pub fn none() -> Self {
        Limits {
            current_a: None,
            voltage_v: None,
            resistance: 0.0,
            torque_per_amp: 1.0,
            loop_gain: 0.0,
        }
    }

    /// The limits of a motor's scenario section.
    pub fn of(mo: &crate::scenario::Motor) -> Self {
        Limits {
            current_a: (mo.current_limit_a > 0.0).then_some(mo.current_limit_a),
            voltage_v: (mo.voltage_limit_v > 0.0).then_some(mo.voltage_limit_v),
            resistance: mo.resistance_ohm,
            torque_per_amp: mo.gear_ratio * mo.torque_constant_n_m_a,
            loop_gain: mo.inductance_h * mo.limit_loop_rad_s,
        }
    }

    /// The voltage the limits let through for the command `v`.
    #[inline]
    pub fn apply(&self, v: f64, m: &Measurements) -> f64 {
        let mut v = v;
        if let Some(i_max) = self.current_a {
            let emf = self.torque_per_amp * m.table_speed;
            let hi = self.resistance * i_max + emf + self.loop_gain * (i_max - m.current);
            let lo = -self.resistance * i_max + emf + self.loop_gain * (-i_max - m.current);
            v = v.min(hi).max(lo);
        }
        if let Some(v_max) = self.voltage_v {
            v = v.clamp(-v_max, v_max);
        }
        v
    }
}

/// The drive of a simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Constant voltage for the set point: V_ref at the design speed ω_d (SPEC §5), scaled
    /// with ω_set/ω_d (the back-EMF of the new speed; the resistive part, 0.6 % of V_ref,
    /// scales along and leaves a speed error below R_m ΔI/(n K_m) ≈ 0.05 rad/s).
    Conventional {
        /// V_ref (V) at the design speed.
        v_ref: f64,
        /// The design speed ω_d (rad/s).
        omega_d: f64,
    },
    /// STRS: the speed set point of the ideal source behind the virtual spring–damper.
    Strs,
    /// LQR; conventional until switched on.
    Lqr {
        /// The law's gains and steady references.
        law: LqrLaw,
    },
    /// A virtual spring–damper (STRS through the motor, or the SoftSpeed PI) realised by the
    /// DC motor with a current loop.
    MotorTorque(MotorTorqueLaw),
}

/// T_v = K (θ_ref − φ_rt) + C (ω_set − φ̇_rt), made by the motor: the current command
/// I_c = T_v / (n K_m), and V = R_m I_c + n K_m φ̇_rt + L ω_c (I_c − I), so that
/// dI/dt = (R_m/L + ω_c)(I_c − I). θ_ref integrates ω_set and starts ahead of the table by
/// the wind-up θ₀ = n K_m I_ss / K that carries the steady load.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorTorqueLaw {
    /// K (N m/rad): the virtual spring.
    pub stiffness: f64,
    /// C (N m s/rad): the virtual damper.
    pub damping: f64,
    /// θ₀ (rad): the steady wind-up that carries the steady load.
    pub wind_up: f64,
    /// ω_c (rad/s): the current loop's bandwidth.
    pub current_loop: f64,
    /// n K_m, R_m, L.
    pub torque_per_amp: f64,
    /// R_m (Ω).
    pub resistance: f64,
    /// L (H).
    pub inductance: f64,
}

impl MotorTorqueLaw {
    /// The virtual torque T_v for the measurements `m` and the set point `inp`.
    pub fn virtual_torque(&self, m: &Measurements, inp: &DriveInput) -> f64 {
        self.stiffness * (inp.reference_angle - m.table_angle)
            + self.damping * (inp.omega_set - m.table_speed)
    }

    /// dV/dI_c: the volts one ampere of current command costs.
    fn volts_per_amp(&self) -> f64 {
        self.resistance + self.inductance * self.current_loop
    }
}

impl Drive {
    /// The command for the measurements `m`, cut by the limits, with the rate of the
    /// reference angle. Anti-windup by back-calculation (Åström & Hägglund): while limited
    /// the reference angle slows by ω_aw × (what the limit cut) / (the angle gain), with
    /// the tracking time 1/ω_aw equal to the law's integral time (its speed gain over its
    /// angle gain), so the angle error stays at what the limit can carry.
    #[inline]
    pub fn command(&self, m: &Measurements, inp: &DriveInput, limits: &Limits) -> DriveOutput {
        match self {
            Drive::Conventional { v_ref, omega_d } => {
                limited_voltage(v_ref * inp.omega_set / omega_d, m, limits, m.table_speed)
            }
            Drive::Strs => DriveOutput {
                command: inp.omega_set,
                reference_rate: inp.omega_set,
                limited: false,
            },
            Drive::MotorTorque(law) => {
                let i_cmd = law.virtual_torque(m, inp) / law.torque_per_amp;
                let v = law.resistance * i_cmd
                    + law.torque_per_amp * m.table_speed
                    + law.inductance * law.current_loop * (i_cmd - m.current);
                let mut out = limited_voltage(v, m, limits, inp.omega_set);
                if out.limited {
                    let cut_torque = law.torque_per_amp * (v - out.command) / law.volts_per_amp();
                    let omega_aw = if law.damping > 0.0 {
                        law.stiffness / law.damping
                    } else {
                        1.0
                    };
                    out.reference_rate -= omega_aw * cut_torque / law.stiffness;
                }
                out
            }
            Drive::Lqr { law } => {
                let v_ref = law.v_ref * inp.omega_set / law.omega_d;
                if !law.on {
                    return limited_voltage(v_ref, m, limits, m.table_speed);
                }
                let k = &law.gains;
                let w = inp.omega_set;
                let mut v = v_ref;
                let lower_twist = match &law.two_mode {
                    None => m.table_angle - m.bit_angle,
                    Some(t) => {
                        v -= t.upper_twist_gain
                            * ((m.table_angle - m.middle_angle) - t.upper_twist)
                            + t.middle_speed_gain * (m.middle_speed - w);
                        m.middle_angle - m.bit_angle
                    }
                };
                let err = [
                    m.current - law.current,
                    m.table_angle - inp.reference_angle,
                    m.table_speed - w,
                    lower_twist - law.twist,
                    m.bit_speed - w,
                ];
                v -= (0..5).map(|i| k[i] * err[i]).sum::<f64>();
                let mut out = limited_voltage(v, m, limits, w);
                if out.limited && k[1] > 0.0 {
                    let omega_aw = if k[2] > 0.0 { k[1] / k[2] } else { 1.0 };
                    out.reference_rate -= omega_aw * (v - out.command) / k[1];
                }
                out
            }
        }
    }

    /// The reference angle a drive starts from (or takes over with) at table angle `angle`,
    /// so that it commands the torque `motor_torque` the motor gives now (bumpless).
    pub fn initial_reference(&self, m: &Measurements, inp: &DriveInput, motor_torque: f64) -> f64 {
        match self {
            Drive::MotorTorque(law) => {
                m.table_angle
                    + (motor_torque - law.damping * (inp.omega_set - m.table_speed)) / law.stiffness
            }
            _ => m.table_angle,
        }
    }

    /// The reference angle at the start of a run, at table angle `table_angle`: ahead of
    /// the table by the wind-up that carries the steady load (motor-torque laws).
    pub fn start_reference(&self, table_angle: f64) -> f64 {
        match self {
            Drive::MotorTorque(law) => table_angle + law.wind_up,
            _ => table_angle,
        }
    }

    /// Whether the drive reads the observer's estimates of the bit states.
    pub fn reads_observer(&self) -> bool {
        matches!(self, Drive::Lqr { law } if law.observer_feedback)
    }

    /// Whether the drive reads the pipe's middle (the two-mode LQR).
    pub fn reads_middle(&self) -> bool {
        matches!(self, Drive::Lqr { law } if law.two_mode.is_some())
    }

    /// Time at which the drive changes its law (the LQR switch-on), if it is still ahead.
    pub fn switch_time(&self) -> Option<f64> {
        match self {
            Drive::Lqr { law } if !law.on => Some(law.switch_on_s),
            _ => None,
        }
    }

    /// Switches the law at its switch time (the caller starts the angle reference at the
    /// table angle).
    pub fn switch_on(&mut self) {
        if let Drive::Lqr { law } = self {
            law.on = true;
        }
    }

    /// The drive's name, as in the scenario's `drive.kind`.
    pub fn name(&self) -> &'static str {
        match self {
            Drive::Conventional { .. } => "conventional",
            Drive::Strs => "strs",
            Drive::Lqr { .. } => "lqr",
            Drive::MotorTorque(_) => "motor-torque",
        }
    }
}

/// A voltage command through the limits; the reference angle moves at `rate`.
#[inline]
pub(crate) fn limited_voltage(v: f64, m: &Measurements, limits: &Limits, rate: f64) -> DriveOutput {
    let applied = limits.apply(v, m);
    DriveOutput {
        command: applied,
        reference_rate: rate,
        limited: applied != v,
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
