//! The list of drives: one line each. From it, [`DriveSpec`] (a `[drive]` section as the
//! scenario holds it) and [`Drive`] (the designed law the simulation runs), both enums with
//! a variant per drive, so the integrator's hot path is a `match`, not a trait object.
//!
//! To add a drive: write its file beside the others (a [`DriveKind`] and its
//! [`DriveLaw`]), add `pub mod` for it in `drives/mod.rs` and its line below, and document
//! it in docs/controllers.md.

use super::{
    DesignContext, DriveInput, DriveKind, DriveLaw, DriveOutput, FieldCheck, Limits, Measurements,
    Plant, RunSpan, MAX_FILTERS,
};
use crate::linalg::care::CareError;

macro_rules! registry {
    ($($(#[$doc:meta])* $variant:ident = $name:literal => $kind:ty),* $(,)?) => {
        /// A `[drive]` section: the drive's `kind` and its fields, each drive's own type.
        #[derive(Clone, Debug, PartialEq, serde::Serialize)]
        #[serde(tag = "kind")]
        #[non_exhaustive]
        pub enum DriveSpec {
            $($(#[$doc])* #[serde(rename = $name)] $variant($kind),)*
        }

        /// A drive designed for a string: the law the simulation runs.
        #[derive(Clone, Debug, PartialEq)]
        #[non_exhaustive]
        pub enum Drive {
            $($(#[$doc])* $variant(<$kind as DriveKind>::Law),)*
        }

        impl DriveSpec {
            /// Every drive's `kind`, in the registry's order.
            pub const KINDS: &'static [&'static str] = &[$($name),*];

            /// The drive's `kind` as the scenario spells it.
            pub fn name(&self) -> &'static str {
                match self { $(DriveSpec::$variant(_) => $name,)* }
            }
            /// The drives that act through the DC motor, at their defaults, comma-separated
            /// (for messages).
            pub fn motor_kinds() -> String {
                let kinds: Vec<&str> = [$(DriveSpec::$variant(<$kind>::default())),*]
                    .iter()
                    .filter(|d| d.uses_motor())
                    .map(|d| d.name())
                    .collect();
                kinds.join(", ")
            }
            /// Whether any drive has the field `field`.
            pub fn any_fields(field: &str) -> bool {
                false $(|| <$kind as DriveKind>::FIELDS.contains(&field))*
            }
            /// The fields of the drive `kind` (besides `kind`), if it is one.
            pub fn fields_of(kind: &str) -> Option<&'static [&'static str]> {
                match kind { $($name => Some(<$kind as DriveKind>::FIELDS),)* _ => None }
            }
            /// One line on the drive `kind`, if it is one.
            pub fn summary_of(kind: &str) -> Option<&'static str> {
                match kind { $($name => Some(<$kind as DriveKind>::SUMMARY),)* _ => None }
            }
            /// The drive `kind` with its defaults, if it is one.
            pub fn default_of(kind: &str) -> Option<DriveSpec> {
                match kind { $($name => Some(DriveSpec::$variant(<$kind>::default())),)* _ => None }
            }
            /// The name tables and titles show: for the LQR, `lqr`, `lqr-observer`,
            /// `lqr-two-mode`, `lqr-two-mode-observer` (the names `drillsim threshold
            /// --drives` takes).
            pub fn label(&self) -> &'static str {
                match self { $(DriveSpec::$variant(k) => k.label(),)* }
            }
            /// Checks the fields, named `{prefix}.{field}`.
            pub fn check(&self, c: &mut dyn FieldCheck, prefix: &str) {
                match self { $(DriveSpec::$variant(k) => k.check(c, prefix),)* }
            }
            /// Checks what depends on the run (a record's span), named `{prefix}.{field}`.
            pub fn check_run(&self, c: &mut dyn FieldCheck, prefix: &str, run: &RunSpan) {
                match self { $(DriveSpec::$variant(k) => k.check_run(c, prefix, run),)* }
            }
            /// Makes the drive's relative paths (a record) relative to the folder `dir`.
            pub fn resolve_paths(&mut self, dir: &std::path::Path) {
                match self { $(DriveSpec::$variant(k) => k.resolve_paths(dir),)* }
            }
            /// Whether the drive follows the operation's speed set point.
            pub fn has_set_point(&self) -> bool {
                match self { $(DriveSpec::$variant(k) => k.has_set_point(),)* }
            }
            /// What the drive acts through.
            pub fn plant(&self) -> Plant {
                match self { $(DriveSpec::$variant(k) => k.plant(),)* }
            }
            /// Whether the drive acts through the DC motor (else through a speed source:
            /// the STRS's, or a recorded speed).
            pub fn uses_motor(&self) -> bool {
                self.plant() == Plant::Motor
            }
            /// How many filter states the drive keeps.
            pub fn filter_states(&self) -> usize {
                match self { $(DriveSpec::$variant(k) => k.filter_states(),)* }
            }
            /// Whether the drive reads the observer's estimates of the bit.
            pub fn reads_observer(&self) -> bool {
                match self { $(DriveSpec::$variant(k) => k.reads_observer(),)* }
            }
            /// Whether the drive reads the pipe's middle.
            pub fn reads_middle(&self) -> bool {
                match self { $(DriveSpec::$variant(k) => k.reads_middle(),)* }
            }
            /// The drive designed for the string `ctx` describes.
            pub fn design(&self, ctx: &dyn DesignContext) -> Result<Drive, CareError> {
                Ok(match self { $(DriveSpec::$variant(k) => Drive::$variant(k.design(ctx)?),)* })
            }
            fn from_table(kind: &str, table: toml::Table) -> Result<DriveSpec, String> {
                match kind {
                    $($name => toml::Value::Table(table.clone())
                        .try_into::<$kind>()
                        .map(DriveSpec::$variant)
                        .map_err(|e| failing_field::<$kind>(&table, e.message())),)*
                    _ => unreachable!("kinds are checked first"),
                }
            }
        }

        impl Drive {
            /// The drive's name, as in the scenario's `drive.kind`.
            pub fn name(&self) -> &'static str {
                match self { $(Drive::$variant(_) => $name,)* }
            }
            /// The command for the measurements `m`, cut by the limits, with the rates of
            /// the drive's states.
            #[inline]
            pub fn command(&self, m: &Measurements, inp: &DriveInput, limits: &Limits) -> DriveOutput {
                match self { $(Drive::$variant(l) => l.command(m, inp, limits),)* }
            }
            /// The reference angle a drive takes over with, so that it commands the torque
            /// `motor_torque` the motor gives now (bumpless).
            pub fn initial_reference(&self, m: &Measurements, inp: &DriveInput, motor_torque: f64) -> f64 {
                match self { $(Drive::$variant(l) => l.initial_reference(m, inp, motor_torque),)* }
            }
            /// The reference angle at the start of a run, at table angle `table_angle`.
            pub fn start_reference(&self, table_angle: f64) -> f64 {
                match self { $(Drive::$variant(l) => l.start_reference(table_angle),)* }
            }
            /// The filter states at the start of a run.
            pub fn start_filters(&self) -> [f64; MAX_FILTERS] {
                match self { $(Drive::$variant(l) => l.start_filters(),)* }
            }
            /// The filter states a drive takes over with (bumpless).
            pub fn initial_filters(&self, m: &Measurements) -> [f64; MAX_FILTERS] {
                match self { $(Drive::$variant(l) => l.initial_filters(m),)* }
            }
            /// Whether the drive reads the observer's estimates of the bit states.
            pub fn reads_observer(&self) -> bool {
                match self { $(Drive::$variant(l) => l.reads_observer(),)* }
            }
            /// Whether the drive reads the pipe's middle (the two-mode LQR).
            pub fn reads_middle(&self) -> bool {
                match self { $(Drive::$variant(l) => l.reads_middle(),)* }
            }
            /// Time at which the drive changes its law (the LQR switch-on), if still ahead.
            pub fn switch_time(&self) -> Option<f64> {
                match self { $(Drive::$variant(l) => l.switch_time(),)* }
            }
            /// Switches the law at its switch time.
            pub fn switch_on(&mut self) {
                match self { $(Drive::$variant(l) => l.switch_on(),)* }
            }
        }
    };
}

registry! {
    /// Constant motor voltage V_ref for ω_d: a stiff speed source.
    Conventional = "conventional" => super::conventional::Conventional,
    /// The soft-torque rotary system of Fig. 8 c–d: an ideal speed source behind a virtual
    /// spring–damper; no motor.
    Strs = "strs" => super::strs::Strs,
    /// The STRS spring–damper made by the DC motor with a current loop.
    StrsMotor = "strs-motor" => super::motor_torque::StrsMotor,
    /// The SoftSpeed-tuned PI speed controller through the DC motor.
    SoftSpeed = "soft-speed" => super::motor_torque::SoftSpeed,
    /// The LQR of Sec. III through the DC motor.
    Lqr = "lqr" => super::lqr::Lqr,
    /// Z-Torque: a stiff speed loop whose set point the string torque over the pipe's
    /// impedance corrects, so the top absorbs the torsional wave.
    ZTorque = "z-torque" => super::z_torque::ZTorque,
    /// A recorded top drive: the record's table speed (through an ideal speed source) or
    /// motor voltage imposed on the model.
    Recorded = "recorded" => super::recorded::Recorded,
}

/// The error of a section that did not read, naming the field: the one that fails alone
/// (`drive.{field}: …`, which the scenario's parser places at the field's line).
fn failing_field<K: DriveKind>(table: &toml::Table, message: &str) -> String {
    for (key, value) in table {
        let alone: toml::Table = [(key.clone(), value.clone())].into_iter().collect();
        if toml::Value::Table(alone).try_into::<K>().is_err() {
            return format!("drive.{key}: {message}");
        }
    }
    message.to_string()
}

impl Default for DriveSpec {
    fn default() -> Self {
        DriveSpec::Conventional(Default::default())
    }
}

/// `[drive]` as written: `kind` (conventional when absent) chooses the drive, and a field
/// the chosen drive does not use is an error naming the drive and its fields.
impl<'de> serde::Deserialize<'de> for DriveSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let kind = match table.remove("kind") {
            None => "conventional".to_string(),
            Some(toml::Value::String(k)) => k,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "drive.kind = {other}: expected a drive's name; known: {}",
                    DriveSpec::KINDS.join(", ")
                )))
            }
        };
        let Some(fields) = DriveSpec::fields_of(&kind) else {
            return Err(D::Error::custom(format!(
                "drive.kind = \"{kind}\": unknown drive; known: {}",
                DriveSpec::KINDS.join(", ")
            )));
        };
        // In the order the drive lists its fields, so the message does not depend on the
        // file's order.
        let mut given: Vec<&String> = table.keys().collect();
        given.sort();
        if let Some(f) = given.iter().find(|f| !fields.contains(&f.as_str())) {
            let list = if fields.is_empty() {
                "none".to_string()
            } else {
                fields.join(", ")
            };
            // A field of another drive is a choice; one of none, a typo.
            let message = if DriveSpec::any_fields(f) {
                format!("the {kind} drive does not use it (its fields: {list})")
            } else {
                format!("unknown field `{f}` of the {kind} drive (its fields: {list})")
            };
            return Err(D::Error::custom(format!("drive.{f}: {message}")));
        }
        DriveSpec::from_table(&kind, table).map_err(D::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each drive's declared fields are the ones its section serializes (with every
    /// optional field given), and a default section reads back as itself.
    #[test]
    fn declared_fields_match_the_sections() {
        for kind in DriveSpec::KINDS {
            let spec = DriveSpec::default_of(kind).unwrap();
            let text = toml::to_string(&spec).unwrap();
            let back: DriveSpec = toml::from_str(&text).unwrap();
            assert_eq!(back, spec, "{kind}: {text}");
            let table: toml::Table = toml::from_str(&text).unwrap();
            let fields = DriveSpec::fields_of(kind).unwrap();
            for key in table.keys().filter(|k| *k != "kind") {
                assert!(fields.contains(&key.as_str()), "{kind}: {key} undeclared");
            }
            assert!(DriveSpec::summary_of(kind).is_some_and(|s| !s.is_empty()));
        }
    }

    #[test]
    fn unknown_kinds_and_fields_are_named() {
        let e = toml::from_str::<DriveSpec>("kind = \"turbo\"").unwrap_err();
        assert!(
            e.message()
                .contains("unknown drive; known: conventional, strs"),
            "{e}"
        );
        let e = toml::from_str::<DriveSpec>("kind = \"strs\"\ngains = []").unwrap_err();
        assert!(
            e.message()
                .contains("drive.gains: the strs drive does not use it (its fields: stiffness_n_m_rad, damping_n_m_s_rad)"),
            "{e}"
        );
    }
}
