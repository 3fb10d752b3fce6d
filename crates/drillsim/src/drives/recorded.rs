//! A recorded top drive: a rig's (or a laboratory's, or drillsim's own) record of the table
//! speed or of the motor voltage, imposed on the model — "what the string did under this
//! top drive".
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
//!
//! The record is read once, when the scenario is validated (the table kept with the
//! section, so the design that follows reuses it): the time column and the imposed
//! channel's, converted to SI by the record module's reader ([`crate::record::reader`]),
//! kept as a time/value table over the span the run needs, and evaluated by linear
//! interpolation with a cursor (no allocation, no search in the usual step). Missing values
//! are left out (the interpolation bridges them). Simulation time t is record time
//! `start_s + t`; the record must span the run: a run longer than the record allows is
//! refused by the validation, never extrapolated.

use super::{
    limited_voltage, DesignContext, DriveInput, DriveKind, DriveLaw, DriveOutput, FieldCheck,
    Limits, Measurements, Plant, RunSpan, MAX_FILTERS,
};
use crate::linalg::care::CareError;
use crate::record::{reader, Mapping, RecordChannel, Sample};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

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
}

impl Imposes {
    /// The record's channel.
    pub fn channel(self) -> RecordChannel {
        match self {
            Imposes::TableSpeed => RecordChannel::TableSpeed,
            Imposes::Voltage => RecordChannel::Voltage,
        }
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
    /// The record: a CSV file (a relative path is relative to the scenario file's folder).
    #[serde(default)]
    pub record: String,
    /// Its columns as drillsim's channels, `CHANNEL=COLUMN:UNIT` (as `drillsim replay
    /// --map`); empty: drillsim's own record columns (`time_s`, `table_speed_rad_s`, …).
    #[serde(default)]
    pub map: Vec<String>,
    /// The channel imposed: `table_speed` or `voltage`.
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
    loaded: Loaded,
}

/// A record's channel as a table over the span a run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Simulation times (record time less `start_s`), strictly increasing; at least two.
    pub t: Vec<f64>,
    /// The channel's values there (SI).
    pub v: Vec<f64>,
    /// The record time of simulation time 0 (s).
    pub start_s: f64,
    /// The record time of the channel's first valid sample (s).
    pub first_s: f64,
    /// The record time of the last valid sample read (s): the record's last unless
    /// `complete` is false.
    pub last_s: f64,
    /// Whether the whole record was read (else reading stopped one sample past the span
    /// asked for).
    pub complete: bool,
    /// The record's column of the channel.
    pub column: String,
}

/// What the table was read for: the fields and the span (simulation times).
#[derive(Clone, Debug, PartialEq)]
struct Key {
    record: String,
    map: Vec<String>,
    imposes: Imposes,
    start_s: Option<f64>,
    smoothing_s: Option<f64>,
    span: Option<(f64, f64)>,
}

/// The table the validation read (a cache: it takes no part in comparisons).
#[derive(Clone, Default)]
struct Loaded(OnceLock<(Key, Arc<Table>)>);

impl PartialEq for Loaded {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for Loaded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.get() {
            Some((_, t)) => write!(f, "Loaded({} samples)", t.t.len()),
            None => write!(f, "Loaded(none)"),
        }
    }
}

/// A field's failure, relative to the section (`record`, `map[1]`), or absolute.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The field, after the section's prefix.
    pub field: String,
    /// Its value, as echoed.
    pub value: String,
    /// What is wrong.
    pub rule: String,
}

impl Recorded {
    /// The moving average's width (s), 0 for none.
    pub fn smoothing(&self) -> f64 {
        self.smoothing_s.unwrap_or(0.0)
    }

    fn key(&self, span: Option<(f64, f64)>) -> Key {
        Key {
            record: self.record.clone(),
            map: self.map.clone(),
            imposes: self.imposes,
            start_s: self.start_s,
            smoothing_s: self.smoothing_s,
            span,
        }
    }

    /// The mapping, and for each of its entries what it maps (None: the time).
    fn mapping(&self) -> Result<(Mapping, Vec<Option<RecordChannel>>), Problem> {
        let mut m = Mapping::default();
        let mut what = vec![];
        for (k, entry) in self.map.iter().enumerate() {
            m.add(entry).map_err(|e| Problem {
                field: format!("map[{k}]"),
                value: entry.clone(),
                rule: e.message,
            })?;
            let name = entry.split_once('=').map_or("", |(n, _)| n.trim());
            what.push(RecordChannel::from_name(name));
        }
        Ok((m, what))
    }

    /// The map entry at fault in a header error (a column the header lacks).
    fn entry_at_fault(&self, m: &Mapping, what: &[Option<RecordChannel>], message: &str) -> String {
        for (k, w) in what.iter().enumerate() {
            let fault = match w {
                Some(c) => m
                    .get(*c)
                    .is_some_and(|c| message.contains(&format!("no column `{}` for", c.column))),
                None => m
                    .time
                    .column
                    .as_ref()
                    .is_some_and(|c| message.contains(&format!("no time column `{c}`"))),
            };
            if fault {
                return format!("map[{k}]");
            }
        }
        if message.contains("no time column") || message.contains("no mapping given") {
            "map".into()
        } else {
            "record".into()
        }
    }

    /// Reads the record: the table over the simulation times `span` (with one sample either
    /// side), or the whole record.
    pub fn read(&self, span: Option<(f64, f64)>) -> Result<Table, Problem> {
        let (mapping, what) = self.mapping()?;
        let channel = self.imposes.channel();
        let name = channel.name();
        let given = !(mapping.channels.is_empty() && mapping.time.column.is_none());
        if given && !mapping.has(channel) {
            return Err(Problem {
                field: "map".into(),
                value: format!("{:?}", self.map),
                rule: format!(
                    "maps no {name} column, which imposes = \"{name}\" needs: add {name}=COLUMN:UNIT (e.g. {})",
                    match self.imposes {
                        Imposes::TableSpeed => "table_speed=TopRPM:rpm",
                        Imposes::Voltage => "voltage=MOTOR_V:V",
                    }
                ),
            });
        }
        let record_problem = |e: reader::RecordError| Problem {
            field: "record".into(),
            value: self.record.clone(),
            rule: e.to_string(),
        };
        let path = Path::new(&self.record);
        let mut r = reader::open(path, &mapping, None).map_err(|e| {
            let message = e.to_string();
            let field = match &e {
                reader::RecordError::Line { .. } => self.entry_at_fault(&mapping, &what, &message),
                reader::RecordError::Io { .. } => "record".into(),
            };
            let value = match field.strip_prefix("map[") {
                Some(k) => k
                    .trim_end_matches(']')
                    .parse::<usize>()
                    .ok()
                    .and_then(|k| self.map.get(k).cloned())
                    .unwrap_or_default(),
                None if field == "map" => format!("{:?}", self.map),
                None => self.record.clone(),
            };
            Problem {
                field,
                value,
                rule: message,
            }
        })?;
        let Some(column) = r.mapping().get(channel).map(|c| c.column.clone()) else {
            return Err(Problem {
                field: "map".into(),
                value: "[]".into(),
                rule: format!(
                    "{}: the header has drillsim's own columns but not `{}`, which imposes = \"{name}\" needs; map the record's {name} column (map = [\"time=TIME:s\", \"{name}=COLUMN:UNIT\"])",
                    self.record,
                    crate::record::own_column(channel)
                ),
            });
        };
        let k = channel.index();
        // The average at a span's edge needs the samples half a width beyond it.
        let half = 0.5 * self.smoothing();
        let span = span.map(|(a, b)| (a - half, b + half));
        let mut sample = Sample::empty(0.0);
        let (mut t, mut v) = (vec![], vec![]);
        let mut start = self.start_s;
        let (mut first, mut last) = (f64::NAN, f64::NAN);
        let mut before: Option<(f64, f64)> = None;
        let mut complete = true;
        while r.next_sample(&mut sample).map_err(record_problem)? {
            let x = sample.values[k];
            if x.is_nan() {
                continue;
            }
            if !x.is_finite() {
                return Err(Problem {
                    field: "record".into(),
                    value: self.record.clone(),
                    rule: format!(
                        "{}:{}, column `{column}`: {x} is not a finite {name}",
                        self.record,
                        r.line()
                    ),
                });
            }
            if first.is_nan() {
                first = sample.t;
            }
            last = sample.t;
            let ts = sample.t - *start.get_or_insert(sample.t);
            if let Some((a, b)) = span {
                if ts < a {
                    before = Some((ts, x));
                    continue;
                }
                if let Some((tb, xb)) = before.take() {
                    t.push(tb);
                    v.push(xb);
                }
                t.push(ts);
                v.push(x);
                if ts > b {
                    complete = false;
                    break;
                }
            } else {
                t.push(ts);
                v.push(x);
            }
        }
        if let Some((tb, xb)) = before {
            t.push(tb);
            v.push(xb);
        }
        if first.is_nan() || (complete && first == last) {
            return Err(Problem {
                field: "record".into(),
                value: self.record.clone(),
                rule: format!(
                    "{}: {} valid {name} sample{} in column `{column}`: a recorded drive needs at least two to interpolate",
                    self.record,
                    if first.is_nan() { 0 } else { 1 },
                    if first.is_nan() { "s" } else { "" }
                ),
            });
        }
        if half > 0.0 {
            v = moving_average(&t, &v, half);
        }
        Ok(Table {
            t,
            v,
            start_s: start.unwrap_or(first),
            first_s: first,
            last_s: last,
            complete,
            column,
        })
    }

    /// The table for the simulation times `span` (None: the whole record): the one the
    /// validation read if it fits, else read now (and kept if none is).
    pub fn table(&self, span: Option<(f64, f64)>) -> Result<Arc<Table>, Problem> {
        let key = self.key(span);
        if let Some((k, table)) = self.loaded.0.get() {
            let same_fields = Key { span, ..k.clone() } == key;
            let covers = match (k.span, span) {
                (_, None) => true,
                (Some((a, b)), Some((c, d))) => a <= c && d <= b,
                (None, Some(_)) => true,
            };
            if same_fields && covers {
                return Ok(table.clone());
            }
        }
        let table = Arc::new(self.read(span)?);
        let _ = self.loaded.0.set((key, table.clone()));
        Ok(table)
    }

    fn check_span(&self, c: &mut dyn FieldCheck, p: &str, run: &RunSpan) {
        let table = match self.table(Some((run.from_s, run.to_s))) {
            Ok(t) => t,
            Err(e) => {
                c.fail(&format!("{p}.{}", e.field), e.value, &e.rule);
                return;
            }
        };
        let name = self.imposes.channel().name();
        let (first, last, start) = (table.first_s, table.last_s, table.start_s);
        let eps = |t: f64| 1e-9 * (1.0 + t.abs());
        let spans = format!(
            "its {name} (column `{}`) spans {first} to {last} s of record time ({} s)",
            table.column,
            last - first
        );
        let start_note = match self.start_s {
            Some(s) => format!("{p}.start_s = {s} s"),
            None => format!("the record's first time {start} s ({p}.start_s absent)"),
        };
        if let Some(s) = self.start_s {
            if s + run.from_s < first - eps(first) || (table.complete && s >= last) {
                c.fail(
                    &format!("{p}.start_s"),
                    s.to_string(),
                    &format!(
                        "must lie within the record, {}: {spans}",
                        if s + run.from_s < first {
                            "not before its first sample"
                        } else {
                            "before its last sample"
                        }
                    ),
                );
                return;
            }
        }
        let need = start + run.to_s;
        if table.complete && last < need - eps(need) {
            c.fail(
                "simulation.duration_s",
                run.to_s.to_string(),
                &format!(
                    "is longer than {p}.record allows: {spans}, and simulation time 0 is {start_note}, so the run can last at most {} s; shorten the run{} (a recorded drive is never extrapolated)",
                    last - start,
                    if start > first {
                        format!(" or choose an earlier {p}.start_s")
                    } else {
                        String::new()
                    }
                ),
            );
            return;
        }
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
        "a recorded top drive: the record's table speed (an ideal speed source) or motor voltage imposed on the model";
    type Law = RecordedLaw;

    fn check(&self, c: &mut dyn FieldCheck, p: &str) {
        if self.record.trim().is_empty() {
            c.fail(
                &format!("{p}.record"),
                String::new(),
                "required: the path of the record, a CSV file with a time column and the imposed channel's (relative to the scenario file's folder)",
            );
        }
        if let Err(e) = self.mapping() {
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
            && self.mapping().is_ok()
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
            table,
            cursor: Cursor::default(),
        })
    }
}

/// The widest moving average a recorded drive takes (s): wider would smooth away the
/// string's own torsional periods.
pub const MAX_SMOOTHING_S: f64 = 10.0;

/// The mean of the samples within `half` of each sample's time (fewer at the ends), by
/// running sums: O(n) for any width.
pub fn moving_average(t: &[f64], v: &[f64], half: f64) -> Vec<f64> {
    let mut sums = Vec::with_capacity(v.len() + 1);
    sums.push(0.0);
    for x in v {
        sums.push(sums.last().copied().unwrap_or(0.0) + x);
    }
    let (mut lo, mut hi) = (0, 0);
    t.iter()
        .map(|&ti| {
            while t[lo] < ti - half {
                lo += 1;
            }
            while hi < t.len() && t[hi] <= ti + half {
                hi += 1;
            }
            (sums[hi] - sums[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Linear interpolation in (t, v) at `x`, from the interval `*i` on (updated): the
/// neighbouring intervals are tried before a binary search; held at the ends.
#[inline]
pub fn interpolate(t: &[f64], v: &[f64], x: f64, i: &mut usize) -> f64 {
    let n = t.len();
    let mut k = (*i).min(n - 2);
    if !(t[k] <= x && x < t[k + 1]) {
        if k + 2 < n && t[k + 1] <= x && x < t[k + 2] {
            k += 1;
        } else if k > 0 && t[k - 1] <= x && x < t[k] {
            k -= 1;
        } else {
            k = t.partition_point(|&s| s <= x).clamp(1, n - 1) - 1;
        }
        *i = k;
    }
    let f = ((x - t[k]) / (t[k + 1] - t[k])).clamp(0.0, 1.0);
    v[k] + f * (v[k + 1] - v[k])
}

/// Where the last evaluation fell in the table (the integrator's times move forward, with
/// small steps back for rejected steps and located events).
#[derive(Default)]
struct Cursor(AtomicUsize);

impl Clone for Cursor {
    fn clone(&self) -> Self {
        Cursor(AtomicUsize::new(self.0.load(Ordering::Relaxed)))
    }
}

impl PartialEq for Cursor {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for Cursor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Cursor({})", self.0.load(Ordering::Relaxed))
    }
}

/// The designed drive: the recorded channel as a table, interpolated at the model's time.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedLaw {
    /// The channel imposed.
    pub imposes: Imposes,
    table: Arc<Table>,
    cursor: Cursor,
}

impl RecordedLaw {
    /// The recorded value at simulation time `t` (linear between samples).
    #[inline]
    pub fn value_at(&self, t: f64) -> f64 {
        let mut i = self.cursor.0.load(Ordering::Relaxed);
        let v = interpolate(&self.table.t, &self.table.v, t, &mut i);
        self.cursor.0.store(i, Ordering::Relaxed);
        v
    }

    /// The table.
    pub fn table(&self) -> &Table {
        &self.table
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
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_moving_average_keeps_a_ramp_inside_and_averages_noise() {
        let t: Vec<f64> = (0..101).map(|i| i as f64 * 0.01).collect();
        let ramp: Vec<f64> = t.iter().map(|t| 3.0 + 2.0 * t).collect();
        let m = moving_average(&t, &ramp, 0.1 + 1e-9);
        for k in 10..91 {
            assert!(
                (m[k] - ramp[k]).abs() < 1e-12,
                "{k}: {} vs {}",
                m[k],
                ramp[k]
            );
        }
        // At the start only the samples after it: the mean of t in [0, 0.1].
        assert!((m[0] - (3.0 + 2.0 * 0.05)).abs() < 1e-12);
        let alternating: Vec<f64> = (0..101)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let a = moving_average(&t, &alternating, 0.1 + 1e-9);
        assert!(a[50].abs() <= 1.0 / 21.0 + 1e-12, "{}", a[50]);
        let same = moving_average(&t, &ramp, 0.0);
        assert!(same.iter().zip(&ramp).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn interpolation_follows_the_table_and_holds_at_the_ends() {
        let t = [0.0, 1.0, 2.0, 4.0];
        let v = [0.0, 10.0, 10.0, 30.0];
        let mut i = 0;
        for (x, want) in [
            (0.5, 5.0),
            (1.0, 10.0),
            (3.0, 20.0),
            (0.25, 2.5),
            (4.0, 30.0),
            (5.0, 30.0),
            (-1.0, 0.0),
            (3.5, 25.0),
            (1.5, 10.0),
        ] {
            assert_eq!(interpolate(&t, &v, x, &mut i), want, "at {x}");
        }
    }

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
            table: Arc::new(all),
            cursor: Cursor::default(),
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
