//! Top drives as plug-ins. A drive is one file of this folder holding three things:
//!
//! - its `[drive]` section, a [`DriveKind`]: the fields, their defaults and ranges, and the
//!   plant it acts through ([`Plant`]: the DC motor, or the STRS ideal speed source);
//! - its design from the string, through a [`DesignContext`] (the steady drilling state, the
//!   motor, the pipe's impedance, the reduced models of the LQR);
//! - its law, a [`DriveLaw`]: what the integrator calls at every evaluation.
//!
//! [`registry`] lists the drives, one line each; from that list it makes the
//! [`DriveSpec`] the scenario reads and the [`Drive`] the simulation runs, both enums, so the
//! integration loop dispatches by `match`, never through a trait object. A drive that
//! filters a measurement declares its filter states ([`DriveKind::filter_states`], at most
//! [`MAX_FILTERS`]) and the model adds them as integrators.
//!
//! This module sits below the scenario and the model: it knows neither, and the layers
//! above hand it what it needs (`docs/architecture.md`).

pub mod conventional;
pub mod lqr;
pub mod motor_torque;
pub mod recorded;
pub mod registry;
pub mod strs;
pub mod z_torque;

pub use registry::{Drive, DriveSpec};

use crate::linalg::care::CareError;

/// The most filter states a drive may declare.
pub const MAX_FILTERS: usize = 2;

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

/// The measurement channels, in their fixed order: the one place of their names and order
/// (`scenario::CHANNELS`, the `[measurement.<channel>]` tables, `Measurements::channel` and the
/// check of the observer's `inputs` read them from here).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ChannelId {
    /// Armature current (A).
    Current,
    /// Motor voltage (V).
    Voltage,
    /// Rotary table angle (rad).
    TableAngle,
    /// Rotary table speed (rad/s).
    TableSpeed,
    /// Surface (kelly) torque (N m).
    SurfaceTorque,
    /// Hook load (N).
    HookLoad,
    /// Bit angle (rad): downhole.
    BitAngle,
    /// Bit speed (rad/s): downhole.
    BitSpeed,
}

impl ChannelId {
    /// How many channels there are.
    pub const COUNT: usize = 8;
    /// Every channel, surface ones first.
    pub const ALL: [ChannelId; ChannelId::COUNT] = [
        ChannelId::Current,
        ChannelId::Voltage,
        ChannelId::TableAngle,
        ChannelId::TableSpeed,
        ChannelId::SurfaceTorque,
        ChannelId::HookLoad,
        ChannelId::BitAngle,
        ChannelId::BitSpeed,
    ];
    /// Their names, as scenario files spell them, in the order of `ALL`.
    pub const NAMES: [&'static str; ChannelId::COUNT] = {
        let mut names = [""; ChannelId::COUNT];
        let mut k = 0;
        while k < ChannelId::COUNT {
            names[k] = ChannelId::ALL[k].name();
            k += 1;
        }
        names
    };
    /// How many surface channels lead `ALL` (the downhole ones follow).
    pub const SURFACE: usize = 6;

    /// The name as scenario files spell it.
    pub const fn name(self) -> &'static str {
        match self {
            ChannelId::Current => "current",
            ChannelId::Voltage => "voltage",
            ChannelId::TableAngle => "table_angle",
            ChannelId::TableSpeed => "table_speed",
            ChannelId::SurfaceTorque => "surface_torque",
            ChannelId::HookLoad => "hook_load",
            ChannelId::BitAngle => "bit_angle",
            ChannelId::BitSpeed => "bit_speed",
        }
    }
    /// The channel called `name`, if one is.
    pub fn from_name(name: &str) -> Option<ChannelId> {
        ChannelId::ALL.into_iter().find(|c| c.name() == name)
    }
    /// Whether it is measured downhole (a memory or MWD tool), not at the surface.
    pub const fn is_downhole(self) -> bool {
        matches!(self, ChannelId::BitAngle | ChannelId::BitSpeed)
    }
}

impl Measurements {
    /// The value of channel `c`.
    #[inline]
    pub fn get(&self, c: ChannelId) -> f64 {
        match c {
            ChannelId::Current => self.current,
            ChannelId::Voltage => self.voltage,
            ChannelId::TableAngle => self.table_angle,
            ChannelId::TableSpeed => self.table_speed,
            ChannelId::SurfaceTorque => self.surface_torque,
            ChannelId::HookLoad => self.hook_load,
            ChannelId::BitAngle => self.bit_angle,
            ChannelId::BitSpeed => self.bit_speed,
        }
    }
    /// Sets channel `c`.
    #[inline]
    pub fn set(&mut self, c: ChannelId, v: f64) {
        let slot = match c {
            ChannelId::Current => &mut self.current,
            ChannelId::Voltage => &mut self.voltage,
            ChannelId::TableAngle => &mut self.table_angle,
            ChannelId::TableSpeed => &mut self.table_speed,
            ChannelId::SurfaceTorque => &mut self.surface_torque,
            ChannelId::HookLoad => &mut self.hook_load,
            ChannelId::BitAngle => &mut self.bit_angle,
            ChannelId::BitSpeed => &mut self.bit_speed,
        };
        *slot = v;
    }
    /// Channel k in the order of [`ChannelId::ALL`].
    #[inline]
    pub fn channel(&self, k: usize) -> f64 {
        self.get(ChannelId::ALL[k])
    }
    /// Sets channel k in the order of [`ChannelId::ALL`].
    #[inline]
    pub fn set_channel(&mut self, k: usize, v: f64) {
        self.set(ChannelId::ALL[k], v)
    }
}

/// What a drive reads besides the measurements: the operation's speed set point and the
/// drive's own states (states of the simulation, `model::StateIndex`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveInput {
    /// The operation's speed set point ω_set (rad/s).
    pub omega_set: f64,
    /// The drive's reference angle θ_ref (rad): ω_set integrated by the solver (slowed by
    /// the anti-windup while a limit cuts the command). It starts at the table angle plus
    /// the steady wind-up of the scenario's drive (0 for the conventional drive), so an
    /// angle-based law needs no integrator of its own.
    pub reference_angle: f64,
    /// The drive's filter states, as many as it declares (the rest 0).
    pub filters: [f64; MAX_FILTERS],
}

/// A drive's output: the command, the rates of its states, and whether a limit cut the
/// command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveOutput {
    /// Motor voltage (V), or for STRS the speed set point (rad/s).
    pub command: f64,
    /// ω_set, less the anti-windup correction while limited (rad/s).
    pub reference_rate: f64,
    /// Whether a current or voltage limit cut the command.
    pub limited: bool,
    /// Rates of the drive's filter states.
    pub filter_rates: [f64; MAX_FILTERS],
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

/// A voltage command through the limits; the reference angle moves at `rate`.
#[inline]
pub fn limited_voltage(v: f64, m: &Measurements, limits: &Limits, rate: f64) -> DriveOutput {
    let applied = limits.apply(v, m);
    DriveOutput {
        command: applied,
        reference_rate: rate,
        limited: applied != v,
        filter_rates: [0.0; MAX_FILTERS],
    }
}

/// What a drive acts through: the model builds the top of the string for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Plant {
    /// The DC motor (Eq. 12 rows 1, 3): the command is the armature voltage.
    Motor,
    /// The STRS of Fig. 8 d: an ideal speed source (the command) behind a virtual spring
    /// and damper in parallel; no motor.
    SpeedSource {
        /// The virtual spring (N m/rad).
        stiffness: f64,
        /// The virtual damper (N m s/rad).
        damping: f64,
    },
    /// An imposed table speed (the command): the source drives the rotary table through a
    /// critically damped coupling of bandwidth ω_c, the spring J_top ω_c² and the damper
    /// 2 J_top ω_c in parallel, J_top the top node's inertia (so the table follows the
    /// command within ω_c whatever the rig's size); no motor.
    ImposedSpeed {
        /// ω_c (rad/s).
        bandwidth_rad_s: f64,
    },
    /// An imposed torque on the rotary table (the command, N m): an effort source; no
    /// motor.
    ImposedTorque,
}

/// What a drive's check may know of the run it is in force over.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpan {
    /// Simulation time from which the drive is in force (s): 0, or a schedule entry's.
    pub from_s: f64,
    /// Simulation time at which the run ends (s): `simulation.duration_s`.
    pub to_s: f64,
    /// The table speed the run starts with, where the drive is in force from the start
    /// (rad/s): ω_d from steady drilling, 0 from rest; `None` for a schedule's drive.
    pub start_speed_rad_s: Option<f64>,
    /// The field the start speed comes from (`operation.rotary_speed_rad_s`, or
    /// `initial.state` from rest).
    pub start_field: &'static str,
    /// `measurement.drive_rate_hz`: > 0 when the drive is sampled.
    pub drive_rate_hz: f64,
}

/// The checks a drive's fields go through; the scenario's validation implements it, so a
/// failure reads like any other field's (the field, its value, the allowed range).
pub trait FieldCheck {
    /// Records a failure of `field` at `value`.
    fn fail(&mut self, field: &str, value: String, rule: &str);
    /// `v` must be finite and in [lo, hi].
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64);
    /// `v` must be finite and ≥ 0.
    fn non_negative(&mut self, field: &str, v: f64);
    /// `v` must be finite.
    fn finite(&mut self, field: &str, v: f64);
}

/// Steady drilling at the design point, as a drive's design needs it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SteadyPoint {
    /// The design speed ω_d (rad/s): the scenario's operating point.
    pub omega_d: f64,
    /// Motor voltage V_ref (V).
    pub voltage_v: f64,
    /// Motor current I_ss (A).
    pub current_a: f64,
    /// Torque on bit T_ss (N m).
    pub tob_n_m: f64,
    /// The kelly's (surface) torque (N m).
    pub surface_torque_n_m: f64,
}

/// The motor's constants (SPEC §5).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorConstants {
    /// n K_m (N m/A): table torque per ampere.
    pub torque_per_amp: f64,
    /// R_m (Ω).
    pub resistance: f64,
    /// L (H).
    pub inductance: f64,
    /// The top drive's inertia at the table, motor and gearbox included (kg m²).
    pub top_inertia: f64,
}

/// An LQR design on one of the reduced models, with the reduced model's constants the
/// law's steady references need.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LqrDesign {
    /// The gains: five (one-mode) or seven (two-mode).
    pub gains: Vec<f64>,
    /// One-mode: the string's stiffness K_t; two-mode: the lower spring's.
    pub stiffness: f64,
    /// Two-mode: the upper spring's stiffness (0 for one-mode).
    pub upper_stiffness: f64,
    /// Two-mode: the bottom inertia's mud damping (0 for one-mode).
    pub bottom_damping: f64,
}

/// What a drive's design may ask of the string; the layers above the drives implement it
/// on the model (`controllers::setup`).
pub trait DesignContext {
    /// Steady drilling at the design point.
    fn steady(&self) -> SteadyPoint;
    /// The motor's constants.
    fn motor(&self) -> MotorConstants;
    /// The drill pipe's torsional characteristic impedance J_p √(G ρ) (N m s/rad).
    fn pipe_impedance(&self) -> f64;
    /// Σ of every segment's mud torque coefficient (N m s/rad): the mud's share of the
    /// steady torque is this times ω_d.
    fn mud_torque_per_speed(&self) -> f64;
    /// The SoftSpeed tuning (P, I) on this string.
    fn soft_speed_gains(&self) -> (f64, f64);
    /// The LQR designed on the reduced model `model` with the paper's weights.
    fn lqr_design(&self, model: lqr::LqrModel) -> Result<LqrDesign, CareError>;
    /// The reduced model's constants for `model` without a design (for given gains).
    fn lqr_model(&self, model: lqr::LqrModel) -> LqrDesign;
}

/// A drive's `[drive]` section: the fields a file gives, checked, and the design that turns
/// them into a law on a string. The registry reads files through it.
pub trait DriveKind:
    Clone + std::fmt::Debug + PartialEq + Default + serde::Serialize + serde::de::DeserializeOwned
{
    /// The `drive.kind` that chooses it.
    const NAME: &'static str;
    /// The fields it takes (besides `kind`), as the file spells them.
    const FIELDS: &'static [&'static str];
    /// One line for `--help` and the docs.
    const SUMMARY: &'static str;
    /// Its law.
    type Law: DriveLaw;
    /// Checks the fields (named `{prefix}.{field}`).
    fn check(&self, c: &mut dyn FieldCheck, prefix: &str);
    /// Checks what depends on the run (a recorded drive's record must span it); called
    /// after [`check`](Self::check).
    fn check_run(&self, _c: &mut dyn FieldCheck, _prefix: &str, _run: &RunSpan) {}
    /// Makes the drive's relative paths relative to the scenario file's folder `dir`.
    fn resolve_paths(&mut self, _dir: &std::path::Path) {}
    /// Whether it follows the operation's speed set point (`operation.rotary_speed_rad_s`,
    /// the schedule's): a recorded drive imposes its record instead.
    fn has_set_point(&self) -> bool {
        true
    }
    /// What it acts through.
    fn plant(&self) -> Plant {
        Plant::Motor
    }
    /// How many filter states it keeps.
    fn filter_states(&self) -> usize {
        0
    }
    /// Whether it reads the observer's estimates of the bit.
    fn reads_observer(&self) -> bool {
        false
    }
    /// Whether it reads the pipe's middle (an along-string sensor or the observer).
    fn reads_middle(&self) -> bool {
        false
    }
    /// The name tables and titles show (the LQR's tells its feedback and model apart).
    fn label(&self) -> &'static str {
        Self::NAME
    }
    /// The law for the string described by `ctx`.
    fn design(&self, ctx: &dyn DesignContext) -> Result<Self::Law, CareError>;
}

/// A drive's law: the command for the measurements, once per evaluation of the model (or
/// per update of a sampled drive). Implementations keep to arithmetic: no allocation.
pub trait DriveLaw: Clone + std::fmt::Debug + PartialEq {
    /// The command for the measurements `m`, cut by the limits, with the rates of the
    /// drive's states.
    fn command(&self, m: &Measurements, inp: &DriveInput, limits: &Limits) -> DriveOutput;
    /// The reference angle a drive takes over with at the table angle `m.table_angle`, so
    /// that it commands the torque `motor_torque` the motor gives now (bumpless).
    fn initial_reference(&self, m: &Measurements, _inp: &DriveInput, _motor_torque: f64) -> f64 {
        m.table_angle
    }
    /// The reference angle at the start of a run, at table angle `table_angle` (from
    /// steady drilling).
    fn start_reference(&self, table_angle: f64) -> f64 {
        table_angle
    }
    /// The filter states at the start of a run (from steady drilling).
    fn start_filters(&self) -> [f64; MAX_FILTERS] {
        [0.0; MAX_FILTERS]
    }
    /// The filter states a drive takes over with, from the measurements now (bumpless).
    fn initial_filters(&self, _m: &Measurements) -> [f64; MAX_FILTERS] {
        [0.0; MAX_FILTERS]
    }
    /// Whether it reads the observer's estimates of the bit states.
    fn reads_observer(&self) -> bool {
        false
    }
    /// Whether it reads the pipe's middle.
    fn reads_middle(&self) -> bool {
        false
    }
    /// The time at which it changes its law (the LQR's switch-on), if still ahead.
    fn switch_time(&self) -> Option<f64> {
        None
    }
    /// Switches the law at its switch time.
    fn switch_on(&mut self) {}
}

/// The shared check of a virtual spring–damper's fields.
pub(crate) fn check_spring_damper(c: &mut dyn FieldCheck, p: &str, stiffness: f64, damping: f64) {
    c.range(
        &format!("{p}.stiffness_n_m_rad"),
        stiffness,
        1e-3,
        MAX_DRIVE_STIFFNESS,
    );
    c.range(
        &format!("{p}.damping_n_m_s_rad"),
        damping,
        0.0,
        MAX_DRIVE_DAMPING,
    );
}

/// The shared check of a current loop's bandwidth.
pub(crate) fn check_current_loop(c: &mut dyn FieldCheck, p: &str, current_loop: f64) {
    c.range(&format!("{p}.current_loop_rad_s"), current_loop, 1e-3, 1e5);
}

/// The stiffest virtual spring a drive may ask for (N m/rad).
pub const MAX_DRIVE_STIFFNESS: f64 = 1e7;
/// The largest virtual damper (N m s/rad).
pub const MAX_DRIVE_DAMPING: f64 = 1e6;
/// The current loop's default bandwidth (rad/s).
pub(crate) fn default_current_loop() -> f64 {
    200.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order and the names agree, the surface channels lead, and a name reads back.
    #[test]
    fn channels_have_one_order() {
        for (k, c) in ChannelId::ALL.into_iter().enumerate() {
            assert_eq!(ChannelId::NAMES[k], c.name());
            assert_eq!(ChannelId::from_name(c.name()), Some(c));
            assert_eq!(c.is_downhole(), k >= ChannelId::SURFACE, "{c:?}");
            let mut m = Measurements::default();
            m.set_channel(k, 1.0 + k as f64);
            assert_eq!(m.get(c), 1.0 + k as f64);
            assert_eq!(m.channel(k), 1.0 + k as f64);
        }
        assert_eq!(ChannelId::from_name("torque"), None);
    }
}
