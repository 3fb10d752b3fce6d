//! One channel of a record as a time/value table over the span a run needs, for what
//! imposes it on the model: the recorded top drive (`[drive] kind = "recorded"`) and the
//! recorded WOB (`[operation.wob_record]`).
//!
//! The record is read once, when the scenario is validated (the table kept with the
//! section, so the model built after reuses it): the time column and the channel's,
//! converted to SI by the record's reader, kept over the span asked for (one sample either
//! side), and evaluated by linear interpolation with a cursor (no allocation, no search in
//! the usual step). Missing values are left out (the interpolation bridges them).
//! Simulation time t is record time `start_s + t`; a run longer than the record allows is
//! refused, never extrapolated.

use super::{reader, Mapping, RecordChannel, Sample};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The widest moving average taken of an imposed channel (s): wider would smooth away the
/// string's own torsional periods.
pub const MAX_SMOOTHING_S: f64 = 10.0;

/// The fields a section names its record by (a recorded drive's, `[operation.wob_record]`).
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// The record: CSV, or Parquet where the build reads it (a relative path was made
    /// relative to the scenario file's folder when the scenario was read).
    pub record: &'a str,
    /// Its columns as channels, `CHANNEL=COLUMN:UNIT`; empty: drillsim's own columns.
    pub map: &'a [String],
    /// The record time (s) that is simulation time 0; None: the record's first time.
    pub start_s: Option<f64>,
    /// The width (s) of a centred moving average taken of the channel; None or 0: none.
    pub smoothing_s: Option<f64>,
}

/// A channel's table over the span a run needs.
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

/// The channel a section needs of its record, and for messages what needs it
/// (`imposes = "voltage"`) and a map entry for it (`voltage=MOTOR_V:V`).
#[derive(Clone, Copy, Debug)]
pub struct Need<'a> {
    /// The channel.
    pub channel: RecordChannel,
    /// What needs it.
    pub by: &'a str,
    /// A map entry for it.
    pub example: &'a str,
}

/// A field's failure, relative to the section (`record`, `map[1]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The field, after the section's prefix.
    pub field: String,
    /// Its value, as echoed.
    pub value: String,
    /// What is wrong.
    pub rule: String,
}

/// Why a table does not cover a run.
#[derive(Clone, Debug, PartialEq)]
pub enum SpanProblem {
    /// `start_s` lies outside the record: its value and the rule.
    Start(String, String),
    /// The run (`simulation.duration_s`) is longer than the record allows: the duration
    /// and the rule.
    Duration(String, String),
}

impl Source<'_> {
    /// The moving average's width (s), 0 for none.
    pub fn smoothing(&self) -> f64 {
        self.smoothing_s.unwrap_or(0.0)
    }

    /// The mapping, and for each of its entries what it maps (None: the time).
    pub fn mapping(&self) -> Result<(Mapping, Vec<Option<RecordChannel>>), Problem> {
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

    /// Reads the channel `need` names: the table over the simulation times `span` (with
    /// one sample either side), or the whole record.
    pub fn read(&self, need: &Need, span: Option<(f64, f64)>) -> Result<Table, Problem> {
        let (channel, by, example) = (need.channel, need.by, need.example);
        let (mapping, what) = self.mapping()?;
        let name = channel.name();
        let given = !(mapping.channels.is_empty() && mapping.time.column.is_none());
        if given && !mapping.has(channel) {
            return Err(Problem {
                field: "map".into(),
                value: format!("{:?}", self.map),
                rule: format!("maps no {name} column, which {by} needs: add {name}=COLUMN:UNIT (e.g. {example})"),
            });
        }
        let record_problem = |e: reader::RecordError| Problem {
            field: "record".into(),
            value: self.record.to_string(),
            rule: e.to_string(),
        };
        let mut r = super::open_any(Path::new(self.record), &mapping).map_err(|e| {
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
                None => self.record.to_string(),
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
                    "{}: the header has drillsim's own columns but not `{}`, which {by} needs; map the record's {name} column (map = [\"time=TIME:s\", \"{name}=COLUMN:UNIT\"])",
                    self.record,
                    super::own_column(channel)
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
            // Simulation time 0 is the record's first row (whatever this channel holds
            // there), so two channels of one record share their times.
            let origin = *start.get_or_insert(sample.t);
            let x = sample.values[k];
            if x.is_nan() {
                continue;
            }
            if !x.is_finite() {
                return Err(Problem {
                    field: "record".into(),
                    value: self.record.to_string(),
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
            let ts = sample.t - origin;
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
                value: self.record.to_string(),
                rule: format!(
                    "{}: {} valid {name} sample{} in column `{column}`: a recorded channel needs at least two to interpolate",
                    self.record,
                    if first.is_nan() { 0 } else { 1 },
                    if first.is_nan() { "s" } else { "" }
                ),
            });
        }
        if t.len() < 2 {
            // Every valid sample lies before the span asked for: one is kept, none to
            // interpolate to.
            return Err(Problem {
                field: "start_s".into(),
                value: self.start_s.map_or_else(|| "absent".into(), |s| s.to_string()),
                rule: format!(
                    "{}: the {name} (column `{column}`) has no valid sample after {last} s of record time, before the span the run needs: choose an earlier start_s or a record that spans the run",
                    self.record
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

    /// Whether `table` (of `channel`, read from this source) covers the run from
    /// simulation time `from_s` to `to_s`; `p` is the section's prefix, for the messages.
    pub fn check_span(
        &self,
        table: &Table,
        channel: RecordChannel,
        p: &str,
        from_s: f64,
        to_s: f64,
    ) -> Result<(), SpanProblem> {
        let name = channel.name();
        let (first, last, start) = (table.first_s, table.last_s, table.start_s);
        let eps = |t: f64| 1e-9 * (1.0 + t.abs());
        let spans = format!(
            "its {name} (column `{}`) spans {first} to {last} s of record time ({} s)",
            table.column,
            last - first
        );
        let start_note = self.start_note(table, p);
        if let Some(s) = self.start_s {
            if s + from_s < first - eps(first) || (table.complete && s >= last) {
                return Err(SpanProblem::Start(
                    s.to_string(),
                    format!(
                        "must lie within the record, {}: {spans}",
                        if s + from_s < first {
                            "not before its first sample"
                        } else {
                            "before its last sample"
                        }
                    ),
                ));
            }
        }
        if self.start_s.is_none() && start + from_s < first - eps(first) {
            return Err(SpanProblem::Start(
                "absent".into(),
                format!(
                    "must be given: simulation time 0 is then the record's first row, {start} s, but {spans}; set start_s to {first} or later (a recorded channel is never extrapolated)"
                ),
            ));
        }
        let need = start + to_s;
        if table.complete && last < need - eps(need) {
            return Err(SpanProblem::Duration(
                to_s.to_string(),
                format!(
                    "is longer than {p}.record allows: {spans}, and simulation time 0 is {start_note}, so the run can last at most {} s; shorten the run{} (a recorded channel is never extrapolated)",
                    last - start,
                    if start > first {
                        format!(" or choose an earlier {p}.start_s")
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        Ok(())
    }

    /// A note of where simulation time 0 lies in the record, for messages.
    pub fn start_note(&self, table: &Table, p: &str) -> String {
        match self.start_s {
            Some(s) => format!("{p}.start_s = {s} s"),
            None => format!(
                "the record's first time {} s ({p}.start_s absent)",
                table.start_s
            ),
        }
    }
}

/// What a table was read for: the fields, the channel and the span (simulation times).
#[derive(Clone, Debug, PartialEq)]
struct Key {
    record: String,
    map: Vec<String>,
    channel: RecordChannel,
    start_s: Option<f64>,
    smoothing_s: Option<f64>,
    span: Option<(f64, f64)>,
}

impl Key {
    fn of(src: &Source, channel: RecordChannel, span: Option<(f64, f64)>) -> Key {
        Key {
            record: src.record.to_string(),
            map: src.map.to_vec(),
            channel,
            start_s: src.start_s,
            smoothing_s: src.smoothing_s,
            span,
        }
    }
}

/// The table a section's validation read, kept for the model built after it (a cache:
/// it takes no part in comparisons).
#[derive(Clone, Default)]
pub struct Cache(OnceLock<(Key, Arc<Table>)>);

impl PartialEq for Cache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for Cache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.get() {
            Some((_, t)) => write!(f, "Cache({} samples)", t.t.len()),
            None => write!(f, "Cache(none)"),
        }
    }
}

impl Cache {
    /// The table of `channel` for the simulation times `span` (None: the whole record):
    /// the one kept if it fits, else read now (and kept if none is).
    pub fn table(
        &self,
        src: &Source,
        need: &Need,
        span: Option<(f64, f64)>,
    ) -> Result<Arc<Table>, Problem> {
        let key = Key::of(src, need.channel, span);
        if let Some((k, table)) = self.0.get() {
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
        let table = Arc::new(src.read(need, span)?);
        let _ = self.0.set((key, table.clone()));
        Ok(table)
    }
}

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
/// neighbouring intervals are tried before a binary search; held at the ends (a table of
/// one value holds it, of none gives NaN).
#[inline]
pub fn interpolate(t: &[f64], v: &[f64], x: f64, i: &mut usize) -> f64 {
    if t.len() < 2 {
        return v.first().copied().unwrap_or(f64::NAN);
    }
    let k = locate(t, x, i);
    let f = ((x - t[k]) / (t[k + 1] - t[k])).clamp(0.0, 1.0);
    v[k] + f * (v[k + 1] - v[k])
}

/// The slope of the linear interpolation in (t, v) at `x` (0 outside the table, where the
/// value is held), from the interval `*i` on (updated).
#[inline]
pub fn slope(t: &[f64], v: &[f64], x: f64, i: &mut usize) -> f64 {
    if t.len() < 2 {
        return 0.0;
    }
    let k = locate(t, x, i);
    if x < t[0] || x >= t[t.len() - 1] {
        return 0.0;
    }
    (v[k + 1] - v[k]) / (t[k + 1] - t[k])
}

/// The interval k of `t` (t[k] <= x < t[k + 1], clamped to the table) from `*i` on; `t`
/// has at least two times.
#[inline]
fn locate(t: &[f64], x: f64, i: &mut usize) -> usize {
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
    k
}

/// A table and where the last evaluation fell in it (the integrator's times move forward,
/// with small steps back for rejected steps and located events).
#[derive(Clone, Debug, PartialEq)]
pub struct Imposed {
    table: Arc<Table>,
    cursor: Cursor,
}

impl Imposed {
    /// The table, evaluated from its start.
    pub fn new(table: Arc<Table>) -> Imposed {
        Imposed {
            table,
            cursor: Cursor::default(),
        }
    }

    /// The recorded value at simulation time `t` (linear between samples).
    #[inline]
    pub fn value_at(&self, t: f64) -> f64 {
        let mut i = self.cursor.0.load(Ordering::Relaxed);
        let v = interpolate(&self.table.t, &self.table.v, t, &mut i);
        self.cursor.0.store(i, Ordering::Relaxed);
        v
    }

    /// The slope of the recorded value at simulation time `t` (0 outside the table).
    #[inline]
    pub fn slope_at(&self, t: f64) -> f64 {
        let mut i = self.cursor.0.load(Ordering::Relaxed);
        let v = slope(&self.table.t, &self.table.v, t, &mut i);
        self.cursor.0.store(i, Ordering::Relaxed);
        v
    }

    /// The table.
    pub fn table(&self) -> &Table {
        &self.table
    }
}

/// The cursor: an atomic so that the evaluation through `&self` may move it.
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
        for (x, want, want_slope) in [
            (0.5, 5.0, 10.0),
            (1.0, 10.0, 0.0),
            (3.0, 20.0, 10.0),
            (0.25, 2.5, 10.0),
            (4.0, 30.0, 0.0),
            (5.0, 30.0, 0.0),
            (-1.0, 0.0, 0.0),
            (3.5, 25.0, 10.0),
            (1.5, 10.0, 0.0),
        ] {
            assert_eq!(interpolate(&t, &v, x, &mut i), want, "at {x}");
            assert_eq!(slope(&t, &v, x, &mut i), want_slope, "slope at {x}");
        }
    }
}
