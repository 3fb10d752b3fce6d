//! A recorded top drive: a rig's (or a laboratory's, or drillsim's own) record of the table
//! speed, the motor voltage or the surface torque, imposed on the model — "what the string
//! did under this top drive".
//!
//! - `imposes = "table_speed"` (the default): the rotary table follows the recorded speed.
//!   The plant is an ideal speed source ([`Plant::ImposedSpeed`]) that drives the top node
//!   through a critically damped coupling of bandwidth [`COUPLING_BANDWIDTH_RAD_S`]: the
//!   spring J_top ω_c² and the damper 2 J_top ω_c in parallel, the spring's wind-up being
//!   the source's angle less the table's (the reference angle, integrated consistently by
//!   the model). A load torque T moves the table off the record by T s / (J_top (s + ω_c)²):
//!   at a stick-slip period's frequencies, T/(J_top ω_c²) per second of the torque's change.
//!   No motor: the motor's fields, limits and the observer do not apply.
//! - `imposes = "voltage"`: the recorded armature voltage is applied to the DC motor model
//!   (through the drive limits, like any motor drive's command); the model's motor then
//!   turns the table.
//! - `imposes = "surface_torque"`: the recorded torque is the drive's torque on the rotary
//!   table ([`Plant::ImposedTorque`], an effort source; no motor), as a top drive's torque
//!   log is usually its motor torque. The string's own surface torque (the kelly's) then
//!   differs from it by the table's inertia and damping torque, J_top φ̈_rt + c_rt φ̇_rt.
//!   Open loop: nothing holds the mean speed, which goes where the torque balance takes it.
//!
//! The record is read once, when the scenario is validated, into a table
//! ([`crate::record::table`]) kept with the section for the design that follows, and
//! interpolated linearly at the model's time. The record must span the run: a run longer
//! than the record allows is refused by the validation, never extrapolated.

use super::{
    limited_voltage, DesignContext, DriveInput, DriveKind, DriveLaw, DriveOutput, FieldCheck,
    Limits, Measurements, Plant, RunSpan, MAX_FILTERS,
};
use crate::linalg::care::CareError;
use crate::record::table::{Cache, Imposed, Need, Source, SpanProblem};
use crate::record::RecordChannel;
use std::path::Path;
use std::sync::Arc;

/// The bandwidth ω_c of the coupling through which a recorded speed drives the table
/// (rad/s): well above the string's torsional modes of interest and the stick-slip's
/// harmonics, well below the rates the integrator already resolves (the bit on the rock
/// spring, about 4.6e3 1/s at 1/10/10).
pub const COUPLING_BANDWIDTH_RAD_S: f64 = 1000.0;

/// How far the record's table speed at the start may lie from the speed the run starts
/// with, relative to that speed (or to 1 rad/s, whichever is larger).
pub const START_SPEED_TOLERANCE: f64 = 1e-4;

/// Which recorded channel the drive imposes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Imposes {
    /// The table speed, through an ideal speed source.
    #[default]
    TableSpeed,
    /// The motor voltage, on the DC motor model.
    Voltage,
    /// The surface torque, as the drive's torque on the table (an effort source).
    SurfaceTorque,
}

impl Imposes {
    /// The record's channel.
    pub fn channel(self) -> RecordChannel {
        match self {
            Imposes::TableSpeed => RecordChannel::TableSpeed,
            Imposes::Voltage => RecordChannel::Voltage,
            Imposes::SurfaceTorque => RecordChannel::SurfaceTorque,
        }
    }
    /// `imposes = "…"`, for messages.
    pub fn by(self) -> &'static str {
        match self {
            Imposes::TableSpeed => "imposes = \"table_speed\"",
            Imposes::Voltage => "imposes = \"voltage\"",
            Imposes::SurfaceTorque => "imposes = \"surface_torque\"",
        }
    }
    /// A map entry for its channel, for messages.
    pub fn example(self) -> &'static str {
        match self {
            Imposes::TableSpeed => "table_speed=TopRPM:rpm",
            Imposes::Voltage => "voltage=MOTOR_V:V",
            Imposes::SurfaceTorque => "surface_torque=STOR:kN.m",
        }
    }
    /// The value of `drive.imposes` (and `--drive-from`) that names `name`, if any.
    pub fn from_name(name: &str) -> Option<Imposes> {
        [
            Imposes::TableSpeed,
            Imposes::Voltage,
            Imposes::SurfaceTorque,
        ]
        .into_iter()
        .find(|i| i.name() == name)
    }
    /// Its name as the scenario spells it.
    pub fn name(self) -> &'static str {
        self.channel().name()
    }
}

/// `drive.kind = "recorded"`.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recorded {
    /// The record: a CSV or Parquet file (a relative path is relative to the scenario file's
    /// folder).
    #[serde(default)]
    pub record: String,
    /// Its columns as drillsim's channels, `CHANNEL=COLUMN:UNIT` (as `drillsim replay
    /// --map`); empty: drillsim's own record columns (`time_s`, `table_speed_rad_s`, …).
    #[serde(default)]
    pub map: Vec<String>,
    /// The channel imposed: `table_speed`, `voltage` or `surface_torque`.
    #[serde(default)]
    pub imposes: Imposes,
    /// The record time (s) that is simulation time 0; absent: the record's first time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
    /// The width (s) of a centred moving average taken of the imposed channel; absent or
    /// 0: the record as it is. A noisy record's first sample is where the run starts from
    /// steady drilling: averaging makes that start the record's level, not one noise draw
    /// (`drillsim calibrate` takes 0.2 s, docs/recorded-data.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing_s: Option<f64>,
    /// The table read by the validation, for the design.
    #[serde(skip)]
    loaded: Cache,
}

/// A field's failure, relative to the section (`record`, `map[1]`).
pub use crate::record::table::Problem;
/// A recorded channel as a table over the span a run needs.
pub use crate::record::table::Table;
/// Linear interpolation in a table, and the moving average a noisy record is taken through.
pub use crate::record::table::{interpolate, moving_average, MAX_SMOOTHING_S};

impl Recorded {
    /// The moving average's width (s), 0 for none.
    pub fn smoothing(&self) -> f64 {
        self.source().smoothing()
    }

    /// The fields that name the record.
    fn source(&self) -> Source<'_> {
        Source {
            record: &self.record,
            map: &self.map,
            start_s: self.start_s,
            smoothing_s: self.smoothing_s,
        }
    }

    /// The channel imposed, for the table's reader.
    fn need(&self) -> Need<'static> {
        Need {
            channel: self.imposes.channel(),
            by: self.imposes.by(),
            example: self.imposes.example(),
        }
    }

    /// Reads the record: the table over the simulation times `span` (with one sample either
    /// side), or the whole record.
    pub fn read(&self, span: Option<(f64, f64)>) -> Result<Table, Problem> {
        self.source().read(&self.need(), span)
    }

    /// The table for the simulation times `span` (None: the whole record): the one the
    /// validation read if it fits, else read now (and kept if none is).
    pub fn table(&self, span: Option<(f64, f64)>) -> Result<Arc<Table>, Problem> {
        self.loaded.table(&self.source(), &self.need(), span)
    }

    fn check_span(&self, c: &mut dyn FieldCheck, p: &str, run: &RunSpan) {
        let table = match self.table(Some((run.from_s, run.to_s))) {
            Ok(t) => t,
            Err(e) => {
                c.fail(&format!("{p}.{}", e.field), e.value, &e.rule);
                return;
            }
        };
        let src = self.source();
        match src.check_span(&table, self.imposes.channel(), p, run.from_s, run.to_s) {
            Ok(()) => {}
            Err(SpanProblem::Start(value, rule)) => {
                c.fail(&format!("{p}.start_s"), value, &rule);
                return;
            }
            Err(SpanProblem::Duration(value, rule)) => {
                c.fail("simulation.duration_s", value, &rule);
                return;
            }
        }
        let start_note = src.start_note(&table, p);
        if let (Imposes::TableSpeed, Some(w0)) = (self.imposes, run.start_speed_rad_s) {
            let w = interpolate(&table.t, &table.v, run.from_s, &mut 0);
            if (w - w0).abs() > START_SPEED_TOLERANCE * w0.abs().max(1.0) {
                let rule = if run.start_field == "initial.state" {
                    format!(
                        "starts the string at rest, but the recorded table speed at simulation time 0 ({start_note}) is {w} rad/s: start from steady drilling (initial.state = \"steady\", operation.rotary_speed_rad_s = {w}), or choose a {p}.start_s where the table is at rest"
                    )
                } else {
                    format!(
                        "must be the recorded table speed at simulation time 0 ({start_note}), {w} rad/s: the run starts from steady drilling at operation.rotary_speed_rad_s and the record is imposed from there; set operation.rotary_speed_rad_s = {w}, or choose a {p}.start_s where the table turns at {w0} rad/s"
                    )
                };
                let value = if run.start_field == "initial.state" {
                    "from rest".to_string()
                } else {
                    w0.to_string()
                };
                c.fail(run.start_field, value, &rule);
            }
        }
        if self.imposes == Imposes::TableSpeed && run.drive_rate_hz > 0.0 {
            c.fail(
                "measurement.drive_rate_hz",
                run.drive_rate_hz.to_string(),
                &format!("must be 0 with {p}.imposes = \"table_speed\": the recorded speed is imposed continuously (interpolated); a sampled drive would hold it in steps"),
            );
        }
    }
}

impl DriveKind for Recorded {
    const NAME: &'static str = "recorded";
    const FIELDS: &'static [&'static str] = &["record", "map", "imposes", "start_s", "smoothing_s"];
    const SUMMARY: &'static str =
        "a recorded top drive: the record's table speed (an ideal speed source), motor voltage or surface torque (on the table) imposed on the model";
    type Law = RecordedLaw;

    fn check(&self, c: &mut dyn FieldCheck, p: &str) {
        if self.record.trim().is_empty() {
            c.fail(
                &format!("{p}.record"),
                String::new(),
                "required: the path of the record, a CSV or Parquet file with a time column and the imposed channel's (relative to the scenario file's folder)",
            );
        }
        if let Err(e) = self.source().mapping() {
            c.fail(&format!("{p}.{}", e.field), e.value, &e.rule);
        }
        if let Some(s) = self.start_s {
            c.finite(&format!("{p}.start_s"), s);
        }
        if let Some(w) = self.smoothing_s {
            c.range(&format!("{p}.smoothing_s"), w, 0.0, MAX_SMOOTHING_S);
        }
    }

    fn check_run(&self, c: &mut dyn FieldCheck, p: &str, run: &RunSpan) {
        let fine = !self.record.trim().is_empty()
            && self.source().mapping().is_ok()
            && self.start_s.is_none_or(f64::is_finite)
            && self
                .smoothing_s
                .is_none_or(|w| (0.0..=MAX_SMOOTHING_S).contains(&w))
            && run.from_s.is_finite()
            && run.to_s.is_finite()
            && run.from_s <= run.to_s;
        if fine {
            self.check_span(c, p, run);
        }
    }

    fn resolve_paths(&mut self, dir: &Path) {
        crate::resolve_relative(dir, &mut self.record);
    }

    fn has_set_point(&self) -> bool {
        false
    }

    fn plant(&self) -> Plant {
        match self.imposes {
            Imposes::TableSpeed => Plant::ImposedSpeed {
                bandwidth_rad_s: COUPLING_BANDWIDTH_RAD_S,
            },
            Imposes::Voltage => Plant::Motor,
            Imposes::SurfaceTorque => Plant::ImposedTorque,
        }
    }

    fn design(&self, _ctx: &dyn DesignContext) -> Result<RecordedLaw, CareError> {
        // The validation read the table (a model's scenario is validated); reading it here
        // fails only if the file changed in between.
        let table = self
            .table(None)
            .map_err(|e| CareError::Check(format!("drive.{}: {}", e.field, e.rule)))?;
        Ok(RecordedLaw {
            imposes: self.imposes,
            imposed: Imposed::new(table),
        })
    }
}

/// The designed drive: the recorded channel as a table, interpolated at the model's time.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedLaw {
    /// The channel imposed.
    pub imposes: Imposes,
    imposed: Imposed,
}

impl RecordedLaw {
    /// The recorded value at simulation time `t` (linear between samples).
    #[inline]
    pub fn value_at(&self, t: f64) -> f64 {
        self.imposed.value_at(t)
    }

    /// The table.
    pub fn table(&self) -> &Table {
        self.imposed.table()
    }
}

impl DriveLaw for RecordedLaw {
    #[inline]
    fn command(&self, m: &Measurements, _inp: &DriveInput, limits: &Limits) -> DriveOutput {
        let v = self.value_at(m.t);
        match self.imposes {
            Imposes::TableSpeed => DriveOutput {
                command: v,
                reference_rate: v,
                limited: false,
                filter_rates: [0.0; MAX_FILTERS],
            },
            Imposes::Voltage => limited_voltage(v, m, limits, m.table_speed),
            // The reference angle follows the table: an open-loop torque has no set point.
            Imposes::SurfaceTorque => DriveOutput {
                command: v,
                reference_rate: m.table_speed,
                limited: false,
                filter_rates: [0.0; MAX_FILTERS],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record in a temporary file.
    fn record(name: &str, text: &str) -> String {
        let dir = std::env::temp_dir().join(format!("drillsim-recorded-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }

    #[test]
    fn a_table_keeps_the_span_asked_for_and_one_sample_either_side() {
        let mut text = String::from("TIME,RPM,other\n");
        for k in 0..100 {
            let x = if k == 50 {
                String::new()
            } else {
                format!("{}", 10 * k)
            };
            text.push_str(&format!("{},{x},1\n", 100 + k));
        }
        let d = Recorded {
            record: record("span.csv", &text),
            map: vec!["time=TIME:s".into(), "table_speed=RPM:rpm".into()],
            start_s: Some(110.0),
            ..Default::default()
        };
        let t = d.read(Some((5.0, 20.0))).unwrap();
        assert_eq!(t.t.first(), Some(&4.0));
        assert_eq!(t.t.last(), Some(&21.0));
        assert!(!t.complete);
        let all = d.read(None).unwrap();
        // The missing sample at 150 s is left out.
        assert_eq!(all.t.len(), 99);
        assert!(all.complete && all.first_s == 100.0 && all.last_s == 199.0);
        assert!((all.v[1] - 10.0 * std::f64::consts::PI / 30.0).abs() < 1e-12);
        let law = RecordedLaw {
            imposes: Imposes::TableSpeed,
            imposed: Imposed::new(Arc::new(all)),
        };
        // 150 s is bridged from 149 s to 151 s.
        let rpm = 30.0 / std::f64::consts::PI;
        assert!((law.value_at(40.0) * rpm - 500.0).abs() < 1e-9);
        assert!((law.value_at(-10.0) * rpm - 0.0).abs() < 1e-9);
    }

    #[test]
    fn faults_name_the_field() {
        let path = record("faults.csv", "TIME,RPM\n0,1\n1,2\n");
        let fault = |map: &[&str], imposes: Imposes| {
            Recorded {
                record: path.clone(),
                map: map.iter().map(|s| s.to_string()).collect(),
                imposes,
                ..Default::default()
            }
            .read(None)
            .unwrap_err()
        };
        let e = fault(
            &["time=TIME:s", "table_speed=TopRPM:rpm"],
            Imposes::TableSpeed,
        );
        assert_eq!(e.field, "map[1]");
        assert!(e.rule.contains("no column `TopRPM`"), "{e:?}");
        let e = fault(&["time=T:s", "table_speed=RPM:rpm"], Imposes::TableSpeed);
        assert_eq!(e.field, "map[0]");
        let e = fault(
            &["time=TIME:s", "table_speed=RPM:kN.m"],
            Imposes::TableSpeed,
        );
        assert_eq!(e.field, "map[1]");
        let e = fault(&["time=TIME:s", "table_speed=RPM:rpm"], Imposes::Voltage);
        assert_eq!(e.field, "map");
        assert!(e.rule.contains("maps no voltage column"), "{e:?}");
        let e = fault(&[], Imposes::TableSpeed);
        assert_eq!(e.field, "map");
        assert!(e.rule.contains("not drillsim's own"), "{e:?}");
    }
}
