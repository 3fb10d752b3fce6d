//! Scenario files: every model parameter with its default (SPEC.md), loading from TOML,
//! named presets, `--set path=value` overrides and validation.
//!
//! Order of application: built-in defaults ← scenario file ← preset ← `--set`.

mod observer;
mod operations;
mod string;
mod validate;
mod well;
mod wob_record;

pub use observer::{ObserverDesign, ObserverSpec, SURFACE_CHANNELS};
pub use operations::{Autodriller, HookMode, RockLayer, ScheduleEntry};
use serde::{Deserialize, Serialize};
use std::path::Path;
pub use string::{
    MaterialName, PipeSection, ResolvedSection, Section, SectionKind, StringSection, StringSpec,
    DEFAULT_SECTION_SEGMENTS,
};

pub use validate::{field_rules, validate};
pub use well::{HoleSection, Well};

/// Errors of scenario loading; each names the field and what is allowed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    #[error("cannot read scenario file '{path}'")]
    /// The scenario file cannot be read.
    Read {
        /// The file's path.
        path: String,
        /// The reason.
        source: std::io::Error,
    },
    #[error("scenario file '{path}' is not valid: {message}")]
    /// The scenario text is not valid TOML or does not fit the scenario's fields.
    Parse {
        /// The file's path (or the text's origin).
        path: String,
        /// What is wrong, and where.
        message: String,
    },
    #[error("--set '{arg}': {message}")]
    /// A `--set path=value` override is malformed or names no field.
    Set {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    #[error("unknown preset '{0}'; known presets: {1}")]
    /// No preset of that name: the name and the known presets.
    Preset(String, String),
    #[error("{field} = {value}: {rule}")]
    /// A field's value breaks its rule.
    Invalid {
        /// The field's dotted path.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        rule: String,
    },
    /// Every problem `validate` found, when there is more than one.
    #[error("{} problems in the scenario:{}", .0.len(), .0.iter().map(|e| format!("\n  - {e}")).collect::<String>())]
    Problems(Vec<ScenarioError>),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The string's steel.
pub struct Material {
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Shear modulus G (Pa).
    pub shear_modulus_pa: f64,
    /// Density ρ (kg/m³).
    pub density_kg_m3: f64,
    /// Kelvin–Voigt damping ratio ζ_s on the `paper-text` segment of each section (SPEC §3).
    pub damping_ratio: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            youngs_modulus_pa: 207e9,
            shear_modulus_pa: 80e9,
            density_kg_m3: 7800.0,
            damping_ratio: 0.1,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The rig above the rotary table.
pub struct Rig {
    /// Cable and derrick spring k_d (N/m).
    pub derrick_stiffness_n_m: f64,
    /// Swivel and derrick mass M_s (kg), on the top node with the kelly.
    pub swivel_mass_kg: f64,
}

impl Default for Rig {
    fn default() -> Self {
        Rig {
            derrick_stiffness_n_m: 9.3e6,
            swivel_mass_kg: 7031.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The bit.
pub struct Bit {
    /// Bit diameter (m).
    pub diameter_m: f64,
    /// Bit mass m_b (kg).
    pub mass_kg: f64,
    /// Polar inertia J_b (kg m²); 0 means ½ m_b r_b².
    pub polar_inertia_kg_m2: f64,
    /// Viscous mud torque coefficient on the bit node (N m s/rad); B4 has none for the bit.
    pub mud_torque_n_m_s: f64,
}

impl Default for Bit {
    fn default() -> Self {
        Bit {
            diameter_m: 0.2,
            mass_kg: 65.0,
            polar_inertia_kg_m2: 0.0,
            mud_torque_n_m_s: 0.0,
        }
    }
}

impl Bit {
    /// Polar inertia J_b (kg m²): the given one, or ½ m_b r_b².
    pub fn inertia(&self) -> f64 {
        if self.polar_inertia_kg_m2 > 0.0 {
            self.polar_inertia_kg_m2
        } else {
            0.5 * self.mass_kg * (0.5 * self.diameter_m).powi(2)
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The rock and the bit–rock law (Eqs. 1–10, or the regenerative law: `law`).
pub struct Rock {
    /// The bit–rock law: "yigit-christoforou" (the paper's, Eqs. 3–10: the `friction_*`,
    /// `cutting_xi`, `rop_*` and `threshold_force_n` fields) or "rgd" (Richard, Germay &
    /// Detournay 2007: the `rgd_*` fields). The contact, surface and stick-band fields
    /// serve both.
    pub law: LawName,
    /// With `law = "user"`: the name a law of the user's was registered under
    /// (`drillsim::bitlaws::user::register`, or `drillsim.register_bit_law` in Python).
    pub user_law: String,
    /// k_c (N/m), Eq. 1.
    pub contact_stiffness_n_m: f64,
    /// c_c (N s/m).
    pub contact_damping_n_s_m: f64,
    /// s_0 (m), Eq. 2.
    pub surface_amplitude_m: f64,
    /// b, Eq. 2.
    pub bit_factor: f64,
    /// W_fs (N), Eqs. 3–4.
    pub threshold_force_n: f64,
    /// μ_0, α, β, γ, ν of Eq. 8.
    pub friction_mu0: f64,
    /// α of Eq. 8.
    pub friction_alpha: f64,
    /// β of Eq. 8.
    pub friction_beta: f64,
    /// γ of Eq. 8.
    pub friction_gamma: f64,
    /// ν of Eq. 8.
    pub friction_nu: f64,
    /// ξ of Eq. 7.
    pub cutting_xi: f64,
    /// C_1 (m/(s N rad^½)) and C_2 (m/s) of Eq. 10.
    pub rop_c1: f64,
    /// C_2 (m/s) of Eq. 10.
    pub rop_c2: f64,
    /// ω_stick (rad/s): least half-width of the stick band (SPEC §4).
    pub stick_speed_rad_s: f64,
    /// RGD: the bit's blades n; the depth of cut is the drilled depth over the last 2π/n.
    pub rgd_blades: f64,
    /// RGD: the rock's intrinsic specific energy ε (Pa).
    pub rgd_intrinsic_energy_pa: f64,
    /// RGD: ζ, the ratio of the cutting force's axial to tangential component.
    pub rgd_cutting_ratio: f64,
    /// RGD: the contact strength σ under the wear flats (Pa).
    pub rgd_contact_strength_pa: f64,
    /// RGD: the wear flats' total length ℓ (m).
    pub rgd_wear_flat_length_m: f64,
    /// RGD: μγ, the flats' friction coefficient times the bit's geometry factor.
    pub rgd_friction_mu_gamma: f64,
    /// RGD: c_p (N s/m), the viscous rate of the face's advance: ROP = (WOB − a ζ ε d −
    /// a ℓ σ) / c_p while positive (RGD's rigid-plastic advance is the limit c_p → 0).
    pub rgd_yield_damping_n_s_m: f64,
    /// Formation layers below the start depth, each overriding some of the fields above.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub layer: Vec<RockLayer>,
}

impl Default for Rock {
    fn default() -> Self {
        Rock {
            law: LawName::YigitChristoforou,
            user_law: String::new(),
            contact_stiffness_n_m: 1.16e9,
            contact_damping_n_s_m: 1.5e5,
            surface_amplitude_m: 0.001,
            bit_factor: 1.0,
            threshold_force_n: 10e3,
            friction_mu0: 0.06,
            friction_alpha: 2.0,
            friction_beta: 1.0,
            friction_gamma: 1.0,
            friction_nu: 0.01,
            cutting_xi: 1.0,
            rop_c1: 1.35e-8,
            rop_c2: -1.9e-4,
            stick_speed_rad_s: 0.05,
            rgd_blades: 4.0,
            rgd_intrinsic_energy_pa: 740e6,
            rgd_cutting_ratio: 0.6,
            rgd_contact_strength_pa: 60e6,
            rgd_wear_flat_length_m: 1.2e-3,
            rgd_friction_mu_gamma: 0.6,
            rgd_yield_damping_n_s_m: 3e4,
            layer: vec![],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The drilling mud.
pub struct Mud {
    /// Mud density ρ_m (kg/m³).
    pub density_kg_m3: f64,
    /// Q_m (m³/s).
    pub flow_mean_m3_s: f64,
    /// Q_a (m³/s): pump pulsation amplitude (SPEC §2: 10 % of Q_m).
    pub flow_amplitude_m3_s: f64,
    /// ω_Q (rad/s).
    pub flow_frequency_rad_s: f64,
    /// μ_e (Pa s), B4.
    pub viscosity_pa_s: f64,
    /// Darcy–Weisbach factors α_a (annulus) and α_p (bore).
    pub friction_factor_annulus: f64,
    /// α_p, the bore's Darcy–Weisbach factor.
    pub friction_factor_bore: f64,
}

impl Default for Mud {
    fn default() -> Self {
        Mud {
            density_kg_m3: 1198.0,
            flow_mean_m3_s: 0.022,
            flow_amplitude_m3_s: 0.0022,
            flow_frequency_rad_s: 25.13,
            viscosity_pa_s: 0.03,
            friction_factor_annulus: 0.045,
            friction_factor_bore: 0.035,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The DC top-drive motor and the rotary table.
pub struct Motor {
    /// Armature inductance L (H).
    pub inductance_h: f64,
    /// Armature resistance R_m (Ω).
    pub resistance_ohm: f64,
    /// K_m (V s/rad = N m/A).
    pub torque_constant_n_m_a: f64,
    /// Gearbox ratio n (motor speed / table speed).
    pub gear_ratio: f64,
    /// Rotor inertia J_m (kg m²).
    pub rotor_inertia_kg_m2: f64,
    /// Rotary table inertia J_rt (kg m²).
    pub table_inertia_kg_m2: f64,
    /// C_rt (N m s/rad): viscous damping of the table to ground.
    pub table_damping_n_m_s: f64,
    /// Armature current limit (A), both directions; 0 = none (SPEC §7: off by default).
    /// The table torque at the limit is n K_m times it.
    pub current_limit_a: f64,
    /// Motor voltage limit (V), both directions; 0 = none.
    pub voltage_limit_v: f64,
    /// Bandwidth (rad/s) of the current limiter's loop.
    pub limit_loop_rad_s: f64,
}

impl Motor {
    /// The polar inertia the drive adds to the table node: the rotary table and the motor's
    /// rotor through the gear, J_rt + n² J_m (kg m²).
    pub fn drive_inertia(&self) -> f64 {
        self.table_inertia_kg_m2 + self.gear_ratio * self.gear_ratio * self.rotor_inertia_kg_m2
    }
}

impl Default for Motor {
    fn default() -> Self {
        Motor {
            inductance_h: 0.005,
            resistance_ohm: 0.01,
            torque_constant_n_m_a: 6.0,
            gear_ratio: 7.2,
            rotor_inertia_kg_m2: 23.0,
            table_inertia_kg_m2: 930.0,
            table_damping_n_m_s: 425.0,
            current_limit_a: 0.0,
            voltage_limit_v: 0.0,
            limit_loop_rad_s: 200.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The operating point: rotary speed and WOB.
pub struct Operation {
    /// ω_d (rad/s): desired rotary table speed.
    pub rotary_speed_rad_s: f64,
    /// Applied (static) weight on bit (N).
    pub wob_n: f64,
    /// The static WOB over the run from a record (`[operation.wob_record]`); absent: the
    /// hook held at `wob_n`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wob_record: Option<WobRecord>,
}

/// `[operation.wob_record]`: the WOB (or hook load) of a record imposed over the run.
pub use wob_record::{WobChannel, WobRecord};

/// Revolutions per minute in rad/s.
pub const RPM: f64 = std::f64::consts::PI / 30.0;

/// `[operation]` with the rotary speed in rad/s or, as an engineer gives it, in rpm
/// (`rotary_speed_rpm`): one of the two, not both; missing fields keep their defaults.
fn operation_with_rpm<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Operation, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Partial {
        rotary_speed_rad_s: Option<f64>,
        rotary_speed_rpm: Option<f64>,
        wob_n: Option<f64>,
        wob_record: Option<WobRecord>,
    }
    let p = Partial::deserialize(d)?;
    let def = Operation::default();
    let omega = match (p.rotary_speed_rad_s, p.rotary_speed_rpm) {
        (Some(_), Some(_)) => {
            return Err(serde::de::Error::custom(
                "give the rotary speed once: rotary_speed_rad_s or rotary_speed_rpm, not both",
            ))
        }
        (Some(w), None) => w,
        (None, Some(rpm)) => rpm * RPM,
        (None, None) => def.rotary_speed_rad_s,
    };
    Ok(Operation {
        rotary_speed_rad_s: omega,
        wob_n: p.wob_n.unwrap_or(def.wob_n),
        wob_record: p.wob_record,
    })
}

impl Default for Operation {
    fn default() -> Self {
        Operation {
            rotary_speed_rad_s: 15.0,
            wob_n: 175e3,
            wob_record: None,
        }
    }
}

/// The bit–rock law `rock.law` names.
pub use crate::bitlaws::LawName;
/// The LQR's feedback and reduced model.
pub use crate::drives::lqr::{Feedback, LqrModel};
/// The measurement channels (their names and order).
pub use crate::drives::ChannelId;
/// The top drive (SPEC §5): each drive's section is its own type, listed in
/// [`crate::drives::registry`]; `kind` defaults to conventional, and a field the chosen
/// drive does not use is an error naming the drive and its fields.
pub use crate::drives::DriveSpec;

/// One measured channel: seeded Gaussian noise (standard deviation, in the channel's unit)
/// and its own sample rate (zero-order hold; 0 = continuous).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Channel {
    /// Noise standard deviation (the channel's unit).
    pub noise: f64,
    /// Sample rate (Hz); 0 = continuous.
    pub sample_rate_hz: f64,
    /// Transport delay (s): a sample taken at t is seen from t + delay_s (sampled channels).
    pub delay_s: f64,
}

/// What the drive measures (SPEC §5). A channel with a sample rate is sampled and held at
/// it (a downhole channel sent by mud-pulse telemetry, say, at 1 Hz); a drive with
/// `drive_rate_hz` > 0 updates its command at that rate and holds it. Noise is drawn once per
/// sample, so a noisy channel needs its own rate or a sampled drive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Measurement {
    /// Drive update rate (Hz); 0 = continuous.
    pub drive_rate_hz: f64,
    /// Seed of the noise generator: the same seed gives the same run.
    pub seed: u64,
    /// Armature current (A).
    pub current: Channel,
    /// Motor voltage (V).
    pub voltage: Channel,
    /// Rotary table angle (rad) and speed (rad/s).
    pub table_angle: Channel,
    /// Rotary table speed (rad/s).
    pub table_speed: Channel,
    /// Surface (kelly) torque (N m) and hook load (N).
    pub surface_torque: Channel,
    /// Hook load (N).
    pub hook_load: Channel,
    /// The downhole channel: bit angle (rad) and speed (rad/s).
    pub bit_angle: Channel,
    /// Bit speed (rad/s).
    pub bit_speed: Channel,
}

/// The channels' names in their fixed order (`drives::ChannelId`, the one place of both).
pub const CHANNELS: [&str; ChannelId::COUNT] = ChannelId::NAMES;

impl Measurement {
    /// The table of channel `c`.
    pub fn get(&self, c: ChannelId) -> Channel {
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
    /// The channels in the order of [`ChannelId::ALL`].
    pub fn channels(&self) -> [Channel; ChannelId::COUNT] {
        ChannelId::ALL.map(|c| self.get(c))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
/// How a run starts.
pub enum InitialKind {
    /// Steady drilling at ω_d.
    #[default]
    Steady,
    /// Axial equilibrium, string at rest and untwisted; the set point ramps up.
    Static,
    /// At rest with the bit `off_bottom_m` above the hole bottom, the hook holding the
    /// whole string; the set point ramps up.
    OffBottom,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The initial state (SPEC §7).
pub struct Initial {
    /// Steady drilling, static on bottom, or off bottom.
    pub state: InitialKind,
    /// Set-point ramp from rest (s), `static` and `off-bottom`; 0 = a step.
    pub ramp_s: f64,
    /// Height of the bit above the hole bottom (m), `off-bottom` only.
    pub off_bottom_m: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Initial {
            state: InitialKind::Steady,
            ramp_s: 5.0,
            off_bottom_m: 0.5,
        }
    }
}

impl InitialKind {
    /// Whether the run starts from rest (the drive's set point ramps up from 0).
    pub fn from_rest(self) -> bool {
        self != InitialKind::Steady
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The integration settings and the outputs.
pub struct Simulation {
    /// Simulated time (s).
    pub duration_s: f64,
    /// Integration method: "auto" (the default: bs3 up to 120 states unless the Jacobian's
    /// fastest rate exceeds 2e4 1/s, ros34pw2 otherwise; see docs/solver.md), "bs3",
    /// "dopri5" or "ros34pw2".
    pub method: crate::solver::Method,
    /// Interval of the rows of timeseries.csv (s).
    pub output_interval_s: f64,
    /// Relative tolerance of the integrator.
    pub rtol: f64,
    /// Absolute tolerance, relative to each state's nominal magnitude.
    pub atol: f64,
    /// Largest step (s); unset, the method's own: 1 ms for bs3 and dopri5, 5 ms for
    /// ros34pw2.
    pub max_step_s: Option<f64>,
    /// Metrics are evaluated over the last `metrics_window_s` of the run.
    pub metrics_window_s: f64,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            duration_s: 100.0,
            method: crate::solver::Method::default(),
            output_interval_s: 0.01,
            rtol: 1e-5,
            atol: 1e-5,
            max_step_s: None,
            metrics_window_s: 20.0,
        }
    }
}

/// A complete scenario. The default is the paper's Fig. 10 case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// The scenario's name: the output folder and the titles.
    pub name: String,
    /// What the scenario shows.
    pub description: String,
    /// The string.
    pub string: StringSpec,
    /// The string's steel.
    pub material: Material,
    /// The well.
    pub well: Well,
    /// The rig.
    pub rig: Rig,
    /// The bit.
    pub bit: Bit,
    /// The rock and its layers.
    pub rock: Rock,
    /// The mud.
    pub mud: Mud,
    /// The top-drive motor.
    pub motor: Motor,
    /// The operating point.
    #[serde(deserialize_with = "operation_with_rpm")]
    pub operation: Operation,
    /// The top drive's controller.
    pub drive: DriveSpec,
    /// What the drive measures.
    pub measurement: Measurement,
    /// The initial state.
    pub initial: Initial,
    /// Integration and output.
    pub simulation: Simulation,
    /// The autodriller.
    pub autodriller: Autodriller,
    /// The observer.
    pub observer: ObserverSpec,
    /// The record this scenario is replayed through or calibrated to (`drillsim replay`,
    /// `drillsim calibrate`), named once instead of on every command line.
    #[serde(skip_serializing_if = "RecordSpec::is_empty")]
    pub record: RecordSpec,
    /// Set-point changes over time, in order of time.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ScheduleEntry>,
}

/// `[record]`: a rig's log and how its columns map to drillsim's channels, for the commands
/// that read one (docs/recorded-data.md). Their command-line arguments win: a record given
/// on the command line replaces `file`, any `--map` replaces the whole `map`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordSpec {
    /// The record: a CSV (or, for `replay`, Parquet) file; a relative path is relative to
    /// the scenario file's folder. Empty: none (the command line names it).
    pub file: String,
    /// Its columns as drillsim's channels, `CHANNEL=COLUMN:UNIT[:FILL]` each, as
    /// `drillsim replay --map` (`time=COLUMN:UNIT` names the time column). Empty:
    /// drillsim's own record columns (`time_s`, `table_speed_rad_s`, …).
    pub map: Vec<String>,
}

impl RecordSpec {
    /// Neither a file nor a mapping.
    pub fn is_empty(&self) -> bool {
        self.file.is_empty() && self.map.is_empty()
    }

    fn resolve_paths(&mut self, dir: &Path) {
        crate::resolve_relative(dir, &mut self.file);
    }
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "fig10".into(),
            description: "Paper Fig. 10: 4200 m, 15 rad/s, 175 kN WOB, conventional drive".into(),
            string: StringSpec::default(),
            material: Material::default(),
            well: Well::default(),
            rig: Rig::default(),
            bit: Bit::default(),
            rock: Rock::default(),
            mud: Mud::default(),
            motor: Motor::default(),
            operation: Operation::default(),
            drive: DriveSpec::default(),
            measurement: Measurement::default(),
            initial: Initial::default(),
            simulation: Simulation::default(),
            autodriller: Autodriller::default(),
            observer: ObserverSpec::default(),
            record: RecordSpec::default(),
            schedule: vec![],
        }
    }
}

/// A preset: its name, its description and its `--set`-style overrides.
pub type Preset = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

/// Named presets.
pub const PRESETS: &[Preset] = &[
    (
        "paper-text",
        "segments 1/10/10 as the paper's text says",
        &[
            ("string.kelly.segments", "1"),
            ("string.pipe.segments", "10"),
            ("string.collar.segments", "10"),
        ],
    ),
    (
        "paper-frequencies",
        "segments 1/20/20, which reproduce the paper's natural frequencies",
        &[
            ("string.kelly.segments", "1"),
            ("string.pipe.segments", "20"),
            ("string.collar.segments", "20"),
        ],
    ),
];

/// At most 120 characters of a user's text in an error message (a 100 000-element list is
/// not echoed whole).
pub(crate) fn clip(text: &str) -> String {
    clip_to(text, 120)
}

/// At most `n` characters of `text`, saying how long it was.
fn clip_to(text: &str, n: usize) -> String {
    match text.char_indices().nth(n) {
        Some((i, _)) => format!("{}… ({} characters)", &text[..i], text.chars().count()),
        None => text.to_string(),
    }
}

/// The largest scenario file read (1 MiB; the fully commented default is 12 kB).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

impl Scenario {
    /// Reads a scenario file; missing fields take their defaults, unknown ones are errors.
    ///
    /// A file larger than [`MAX_SCENARIO_BYTES`] (`/dev/zero`, a log by mistake), one that is
    /// not UTF-8 and an empty one are errors: an empty file is more likely a mistake than a
    /// request for the defaults, which running without a file gives.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        use std::io::Read;
        let name = path.display().to_string();
        let read = |source| ScenarioError::Read {
            path: name.clone(),
            source,
        };
        let mut bytes = vec![];
        std::fs::File::open(path)
            .map_err(read)?
            .take(MAX_SCENARIO_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(read)?;
        let parse = |message: String| ScenarioError::Parse {
            path: name.clone(),
            message,
        };
        if bytes.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(parse(format!(
                "larger than {MAX_SCENARIO_BYTES} bytes; a scenario file is a short TOML file"
            )));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            parse(format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ))
        })?;
        if text.trim().is_empty() {
            return Err(parse(
                "the file is empty; to run the built-in default (the paper's Fig. 10 case) give no file, and `drillsim show > my.toml` writes it out to edit".into(),
            ));
        }
        let mut s = Self::from_toml(&text, &name)?;
        if let Some(dir) = path.parent() {
            s.well.resolve_paths(dir);
            s.record.resolve_paths(dir);
            if let Some(w) = &mut s.operation.wob_record {
                w.resolve_paths(dir);
            }
            // A recorded drive's record, as the survey file.
            s.drive.resolve_paths(dir);
            for e in &mut s.schedule {
                if let Some(d) = &mut e.drive {
                    d.resolve_paths(dir);
                }
            }
        }
        Ok(s)
    }

    /// Parses a scenario from TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        parse_toml(text).map_err(|message| ScenarioError::Parse {
            path: origin.into(),
            message,
        })
    }

    /// Applies a named preset on top of the scenario.
    pub fn apply_preset(&mut self, name: &str) -> Result<(), ScenarioError> {
        let Some((_, _, sets)) = PRESETS.iter().find(|p| p.0 == name) else {
            let known: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
            return Err(ScenarioError::Preset(name.into(), known.join(", ")));
        };
        for (k, v) in sets.iter() {
            self.set(&format!("{k}={v}"))?;
        }
        Ok(())
    }

    /// Applies one `path.to.field=value` override. The path must name an existing field;
    /// the value is read as TOML (number, bool, string; a bare word is a string).
    pub fn set(&mut self, arg: &str) -> Result<(), ScenarioError> {
        self.set_all(&[arg])
    }

    /// Applies `path=value` overrides together, as `--set` does: the order does not matter
    /// (`drive.stiffness_n_m_rad` before `drive.kind`), and the result is checked once.
    pub fn set_all<S: AsRef<str>>(&mut self, args: &[S]) -> Result<(), ScenarioError> {
        let mut root = toml::Value::try_from(&*self).map_err(|e| ScenarioError::Set {
            arg: String::new(),
            message: e.to_string(),
        })?;
        let mut assignments = vec![];
        for arg in args {
            let arg = arg.as_ref();
            let (path, value) = parse_assignment(arg)?;
            apply(&mut root, &path, value.clone()).map_err(|message| ScenarioError::Set {
                arg: clip(arg),
                message,
            })?;
            assignments.push((path, value));
        }
        let all: Vec<&str> = args.iter().map(|a| a.as_ref()).collect();
        *self = root
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Set {
                arg: clip(&all.join(" ")),
                message: explain_choice(&root, &assignments, e.message()),
            })?;
        Ok(())
    }

    /// Sets several typed values together (order-free, checked once), as [`Self::set_all`].
    pub fn set_values(&mut self, values: &[(String, toml::Value)]) -> Result<(), ScenarioError> {
        let describe = || {
            clip(
                &values
                    .iter()
                    .map(|(p, v)| format!("{p}={v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        };
        let mut root = toml::Value::try_from(&*self).map_err(|e| ScenarioError::Set {
            arg: describe(),
            message: e.to_string(),
        })?;
        for (path, value) in values {
            apply(&mut root, path, value.clone()).map_err(|message| ScenarioError::Set {
                arg: clip(&format!("{path}={value}")),
                message,
            })?;
        }
        *self = root
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Set {
                arg: describe(),
                message: explain_choice(&root, values, e.message()),
            })?;
        Ok(())
    }

    /// Sets the field at the dotted `path` (`operation.wob_n`, `schedule[0].wob_n`) to a
    /// typed value: the form for programs (sweeps, bindings), which never goes through
    /// text. An integer for a float field is converted.
    pub fn set_value(&mut self, path: &str, value: toml::Value) -> Result<(), ScenarioError> {
        let arg = clip(&format!("{path}={value}"));
        let err = |message: String| ScenarioError::Set {
            arg: arg.clone(),
            message,
        };
        let mut root = toml::Value::try_from(&*self).map_err(|e| err(e.to_string()))?;
        apply(&mut root, path, value.clone()).map_err(err)?;
        *self = root.clone().try_into().map_err(|e: toml::de::Error| {
            err(explain_choice(
                &root,
                &[(path.to_string(), value)],
                e.message(),
            ))
        })?;
        Ok(())
    }

    /// Whether a drive of the run (the initial one or a scheduled one) reads the observer's
    /// estimates (`feedback = "observer"`).
    pub fn observer_feeds_drive(&self) -> bool {
        let fed = |d: &DriveSpec| d.reads_observer();
        fed(&self.drive)
            || self
                .schedule
                .iter()
                .any(|e| e.drive.as_ref().is_some_and(fed))
    }

    /// The `[rock]` of layer k (0-based in `rock.layer`): the scenario's `[rock]` with the
    /// layer's fields put in. Every key must be a `[rock]` field, and the contact
    /// stiffness stays: it is the contact model's penalty stiffness (SPEC §2), compiled into
    /// the graph, not a formation property.
    pub fn layer_rock(&self, k: usize) -> Result<Rock, ScenarioError> {
        let layer = &self.rock.layer[k];
        let field = |key: &str| format!("rock.layer[{k}].{key}");
        let mut base = self.rock.clone();
        base.layer.clear();
        let toml::Value::Table(mut table) = toml::Value::try_from(&base).expect("rock serialises")
        else {
            unreachable!("a struct serialises to a table")
        };
        for (key, value) in &layer.overrides {
            let Some(old) = table.get(key) else {
                let mut known: Vec<&String> = table.keys().collect();
                known.sort();
                let known: Vec<&str> = known.iter().map(|s| s.as_str()).collect();
                return Err(ScenarioError::Invalid {
                    field: field(key),
                    value: clip(&value.to_string()),
                    rule: format!(
                        "unknown field; a layer takes name, top_m or at_s and any [rock] field: {}",
                        known.join(", ")
                    ),
                });
            };
            if key == "rgd_blades" {
                return Err(ScenarioError::Invalid {
                    field: field(key),
                    value: clip(&value.to_string()),
                    rule: "is the bit's, not the formation's: set it in [rock]".into(),
                });
            }
            if key == "contact_stiffness_n_m" {
                return Err(ScenarioError::Invalid {
                    field: field(key),
                    value: clip(&value.to_string()),
                    rule: "is the same for every layer: it is the contact model's penalty stiffness (SPEC §2), set it in [rock]".into(),
                });
            }
            let value = match (old, value) {
                (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
                (toml::Value::Float(_), toml::Value::Float(_)) => value.clone(),
                (toml::Value::String(_), toml::Value::String(_)) => value.clone(),
                _ => {
                    return Err(ScenarioError::Invalid {
                        field: field(key),
                        value: clip(&value.to_string()),
                        rule: if old.is_str() {
                            format!("must be a name: one of {}", LawName::NAMES.join(", "))
                        } else {
                            "must be a number".into()
                        },
                    })
                }
            };
            table.insert(key.clone(), value);
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Invalid {
                field: format!("rock.layer[{k}]"),
                value: String::new(),
                rule: e.message().to_string(),
            })
    }

    /// The scenario as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("scenario serialises")
    }
}

/// `path=value` from a `--set` argument: the value read as TOML (a bare word is a string).
/// serde's message for a number or a list given to a field of named choices
/// (`initial.state = [1]`: "invalid type: unit variant, expected string only") names neither
/// the field nor the choices. This finds the assignment at fault and asks the field for its
/// choices by trying a name that is none of them.
fn explain_choice(
    root: &toml::Value,
    assignments: &[(String, toml::Value)],
    message: &str,
) -> String {
    if !message.contains("variant") {
        return message.to_string();
    }
    for (path, _) in assignments.iter().filter(|(_, v)| !v.is_str()) {
        let mut probe = root.clone();
        if apply(&mut probe, path, toml::Value::String("?".into())).is_err() {
            continue;
        }
        if let Err(e) = probe.try_into::<Scenario>() {
            if let Some(i) = e.message().find("expected one of") {
                return format!("{path} takes a name: {}", &e.message()[i..]);
            }
        }
    }
    message.to_string()
}

fn parse_assignment(arg: &str) -> Result<(String, toml::Value), ScenarioError> {
    let err = |message: String| ScenarioError::Set {
        arg: clip(arg),
        message,
    };
    let (path, raw) = arg
        .split_once('=')
        .ok_or_else(|| err("expected path.to.field=value".into()))?;
    let (path, raw) = (path.trim(), raw.trim());
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
    {
        Some(v) => v,
        // A number TOML cannot hold (1e400) is an error, not a string.
        None if raw.parse::<f64>().is_ok() => {
            return Err(err(format!(
                "'{}' is not a finite number (doubles reach ±1.8e308)",
                clip(raw)
            )))
        }
        None => toml::Value::String(raw.to_string()),
    };
    Ok((path.to_string(), value))
}

/// The fields outside arrays and drives that a scenario may leave unset (`Option`): absent
/// from its TOML tree until set.
const OPTIONAL_FIELDS: &[&str] = &[
    "simulation.max_step_s",
    "string.section",
    "well.survey",
    "well.survey_file",
    "well.static_friction_factor",
    "well.hole",
    "operation.wob_record",
    "operation.wob_record.start_s",
    "operation.wob_record.smoothing_s",
    "operation.wob_record.zero_hook_load_n",
];

/// Sets `path` in the scenario's TOML tree to `value`; the path must name an existing field
/// (or an optional one: of an array entry, or of a drive). The rotary speed may be given in
/// rpm (`operation.rotary_speed_rpm`), as in a file.
fn apply(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    if path == "operation.rotary_speed_rpm" {
        let rpm = value
            .as_float()
            .or(value.as_integer().map(|i| i as f64))
            .ok_or_else(|| "expected a number of rpm".to_string())?;
        return apply(
            root,
            "operation.rotary_speed_rad_s",
            toml::Value::Float(rpm * RPM),
        );
    }
    let err = |message: String| message;
    let keys: Vec<&str> = path.split('.').collect();
    // `[record]` is left out of the tree while empty; its fields are set all the same.
    if keys[0] == "record" {
        if let Some(t) = root.as_table_mut() {
            t.entry("record")
                .or_insert_with(|| toml::Value::try_from(RecordSpec::default()).expect("a table"));
        }
    }
    // So is `[operation.wob_record]` while absent, when one of its fields is set.
    if keys.len() > 2 && keys[0] == "operation" && keys[1] == "wob_record" {
        if let Some(op) = root.get_mut("operation").and_then(|o| o.as_table_mut()) {
            op.entry("wob_record")
                .or_insert_with(|| toml::Value::try_from(WobRecord::default()).expect("a table"));
        }
    }
    let mut node = root;
    // A field absent until set takes the value as given: an integer stays one (a
    // segment count), and a float field reads an integer as well.
    let mut inserted = false;
    for (i, key) in keys.iter().enumerate() {
        let at = if i == 0 {
            "the scenario".to_string()
        } else {
            format!("'{}'", keys[..i].join("."))
        };
        // `name[k]`: entry k of an array of tables (schedule[0], rock.layer[1]).
        let (name, index) = match key.split_once('[') {
            Some((name, rest)) => {
                let k = rest
                    .strip_suffix(']')
                    .and_then(|k| k.trim().parse::<usize>().ok())
                    .ok_or_else(|| err(format!("'{key}': expected name[index]")))?;
                (name, Some(k))
            }
            None => (*key, None),
        };
        let in_array_entry = i > 0 && keys[i - 1].ends_with(']');
        let table = node
            .as_table_mut()
            .ok_or_else(|| err(format!("'{}' is not a table", keys[..i].join("."))))?;
        if !table.contains_key(name) {
            // Optional fields of an array entry are absent until set.
            // So are array-entry fields, and the fields of a drive kind that a later
            // `--set drive.kind=…` chooses (the order of --set does not matter).
            let drive_field = i == 1 && keys[0] == "drive" && keys.len() == 2;
            // Optional fields are absent while unset.
            let optional = OPTIONAL_FIELDS.contains(&path);
            if (in_array_entry || drive_field || optional) && index.is_none() && i + 1 == keys.len()
            {
                table.insert(name.to_string(), value.clone());
                inserted = true;
            } else {
                let mut known: Vec<&String> = table.keys().collect();
                known.sort();
                let known: Vec<&str> = known.iter().map(|s| s.as_str()).collect();
                return Err(err(format!(
                    "unknown key '{name}' in {at}; known keys: {}",
                    known.join(", ")
                )));
            }
        }
        node = table.get_mut(name).expect("key checked above");
        if let Some(k) = index {
            let array = node
                .as_array_mut()
                .ok_or_else(|| err(format!("'{name}' in {at} is not a list")))?;
            let len = array.len();
            node = array.get_mut(k).ok_or_else(|| {
                err(format!(
                    "'{name}' in {at} has {len} entries; index {k} is past its end"
                ))
            })?;
        }
    }
    // Integers given for float fields and vice versa are converted.
    let value = match (&*node, value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) if !inserted => {
            toml::Value::Float(i as f64)
        }
        (_, v) => v,
    };
    *node = value;
    Ok(())
}

/// A drive's section is read in two steps (its `kind` chooses the fields' types), so TOML
/// places a field's error at the section; the drive names the field (`drive.{key}: …`),
/// and this finds the field's line after the section's start.
fn drive_field_error(text: &str, path: &str, e: &toml::de::Error) -> Option<String> {
    let rest = e.message().strip_prefix("drive.")?;
    let (key, message) = rest.split_once(": ")?;
    let start = e.span()?.start;
    let first = text[..start.min(text.len())].matches('\n').count();
    let assigns = |line: &str| {
        line.match_indices(key).any(|(i, _)| {
            let before = line[..i].chars().last();
            let after = line[i + key.len()..].trim_start();
            before.is_none_or(|c| !(c.is_alphanumeric() || c == '_')) && after.starts_with('=')
        })
    };
    let (n, line) = text
        .lines()
        .enumerate()
        .skip(first)
        .take_while(|(n, l)| *n == first || !l.trim_start().starts_with('['))
        .find(|(_, l)| assigns(l))?;
    Some(format!(
        "TOML parse error at line {}\n  |\n{} | {}\n{path}.{key}: {}",
        n + 1,
        n + 1,
        clip(line),
        clip(message)
    ))
}

/// Deserializes a TOML document; the error names the dotted path of the field that failed
/// (serde_path_to_error: the TOML error alone gives only its line) and quotes the line,
/// clipped (a 100 000-element list is cut short).
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    let clipped = |e: &toml::de::Error| {
        e.to_string()
            .lines()
            .map(clip)
            .collect::<Vec<_>>()
            .join("\n")
    };
    let de = toml::Deserializer::parse(text).map_err(|e| clipped(&e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        if let Some(located) = drive_field_error(text, &field, &inner) {
            return located;
        }
        if field.is_empty() || field == "." {
            clipped(&inner)
        } else {
            format!("field {field}: {}", clipped(&inner))
        }
    })
}
