//! The WOB taken from a record (`[operation.wob_record]`): a rig's hook load or WOB log, or a
//! laboratory rig's load cell, sets the weight the held hook puts on the bit over the run.
//!
//! The recorded channel gives the static WOB W(t): the `wob` channel as it is, or the
//! driller's weight indicator from the `hook_load` channel, W = H₀ − H(t), with H₀ the
//! off-bottom hook load (`zero_hook_load_n`; absent: the recorded hook load at simulation
//! time 0 plus `operation.wob_n`, so that the record's changes are what is imposed). The
//! hook is held where its static WOB is W(t): its position relative to the hole bottom
//! moves at Ẇ/k_s, k_s the hook-to-rock stiffness the autodriller is tuned on, as a
//! schedule's WOB ramp moves it, so the hook follows the bit down as it drills. The bit's
//! own WOB is then the static WOB plus what the axial vibrations add (bit-bounce).
//! The run starts from steady drilling at `operation.wob_n`, which must be W(0).

use crate::record::table::{Cache, Imposed, Need, Problem, Source, SpanProblem, Table};
use crate::record::RecordChannel;
use std::path::Path;
use std::sync::Arc;

/// Which recorded channel gives the WOB.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WobChannel {
    /// The WOB itself (a downhole sub's, a laboratory load cell's, a rig's WOB column).
    #[default]
    Wob,
    /// The hook load, read as the driller's weight indicator.
    HookLoad,
}

impl WobChannel {
    /// The channel the record names `name` (its scenario spelling, `wob` or `hook_load`).
    pub fn from_name(name: &str) -> Option<WobChannel> {
        [WobChannel::Wob, WobChannel::HookLoad]
            .into_iter()
            .find(|c| c.channel().name() == name)
    }

    /// The record's channel.
    pub fn channel(self) -> RecordChannel {
        match self {
            WobChannel::Wob => RecordChannel::Wob,
            WobChannel::HookLoad => RecordChannel::HookLoad,
        }
    }
}

/// How far the recorded WOB at simulation time 0 may lie from `operation.wob_n`, relative
/// to it.
pub const START_WOB_TOLERANCE: f64 = 1e-4;

/// The largest static WOB (N) a record may give, either way: 10⁴ tonnes-force, beyond any
/// rig's hook.
pub const MAX_WOB_N: f64 = 1e8;

/// `[operation.wob_record]`. Its record, map, start and smoothing are a recorded drive's
/// fields, spelled out again: serde's `flatten` does not combine with `deny_unknown_fields`.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WobRecord {
    /// The record: a CSV or Parquet file (a relative path is relative to the scenario
    /// file's folder).
    #[serde(default)]
    pub record: String,
    /// Its columns as drillsim's channels, `CHANNEL=COLUMN:UNIT` (as `drillsim replay
    /// --map`); empty: drillsim's own record columns.
    #[serde(default)]
    pub map: Vec<String>,
    /// The channel that gives the WOB: `wob` or `hook_load`.
    #[serde(default)]
    pub channel: WobChannel,
    /// The record time (s) that is simulation time 0; absent: the record's first time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
    /// The width (s) of a centred moving average taken of the channel; absent or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing_s: Option<f64>,
    /// With `channel = "hook_load"`: the off-bottom hook load (N), the weight indicator's
    /// zero; absent: the recorded hook load at simulation time 0 plus `operation.wob_n`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zero_hook_load_n: Option<f64>,
    /// The table read by the validation, for the run.
    #[serde(skip)]
    loaded: Cache,
}

/// The section's prefix in messages.
const P: &str = "operation.wob_record";

impl WobRecord {
    fn source(&self) -> Source<'_> {
        Source {
            record: &self.record,
            map: &self.map,
            start_s: self.start_s,
            smoothing_s: self.smoothing_s,
        }
    }

    fn need(&self) -> Need<'static> {
        match self.channel {
            WobChannel::Wob => Need {
                channel: RecordChannel::Wob,
                by: "operation.wob_record.channel = \"wob\"",
                example: "wob=WOB:kN",
            },
            WobChannel::HookLoad => Need {
                channel: RecordChannel::HookLoad,
                by: "operation.wob_record.channel = \"hook_load\"",
                example: "hook_load=HKLD:klbf",
            },
        }
    }

    /// The recorded channel's table over the simulation times `span` (None: the whole
    /// record): the one the validation read if it fits.
    pub fn table(&self, span: Option<(f64, f64)>) -> Result<Arc<Table>, Problem> {
        self.loaded.table(&self.source(), &self.need(), span)
    }

    /// Makes a relative record path relative to `dir` (the scenario file's folder).
    pub fn resolve_paths(&mut self, dir: &Path) {
        crate::resolve_relative(dir, &mut self.record);
    }

    /// The static WOB over the run (N) from the recorded table, given `operation.wob_n`.
    pub fn wob_table(&self, table: &Table, wob_n: f64) -> Table {
        let mut w = table.clone();
        if self.channel == WobChannel::HookLoad {
            let zero = self.zero_hook_load_n.unwrap_or_else(|| {
                let mut i = 0;
                crate::record::table::interpolate(&table.t, &table.v, 0.0, &mut i) + wob_n
            });
            for v in &mut w.v {
                *v = zero - *v;
            }
        }
        w
    }

    /// The imposed static WOB over the run, for the operation.
    pub fn imposed(&self, duration_s: f64, wob_n: f64) -> Result<Imposed, Problem> {
        let table = self.table(Some((0.0, duration_s)))?;
        Ok(Imposed::new(Arc::new(self.wob_table(&table, wob_n))))
    }

    /// The section's faults, each as (field, value, rule): its fields; with a run of
    /// `duration_s`, the record's span and the WOB at the start against `wob_n`.
    pub fn check(&self, duration_s: Option<f64>, wob_n: f64) -> Vec<(String, String, String)> {
        let mut out = vec![];
        fn fail(out: &mut Vec<(String, String, String)>, f: &str, v: String, r: String) {
            out.push((f.to_string(), v, r));
        }
        if self.record.trim().is_empty() {
            fail(
                &mut out,
                &format!("{P}.record"),
                String::new(),
                "required: the path of the record, a CSV or Parquet file with a time column and the WOB's or hook load's".into(),
            );
        }
        let mapping_ok = match self.source().mapping() {
            Ok(_) => true,
            Err(e) => {
                fail(&mut out, &format!("{P}.{}", e.field), e.value, e.rule);
                false
            }
        };
        if let Some(s) = self.start_s.filter(|s| !s.is_finite()) {
            fail(
                &mut out,
                &format!("{P}.start_s"),
                s.to_string(),
                "must be a finite number".into(),
            );
        }
        let max = crate::record::table::MAX_SMOOTHING_S;
        if let Some(w) = self.smoothing_s.filter(|w| !(0.0..=max).contains(w)) {
            fail(
                &mut out,
                &format!("{P}.smoothing_s"),
                w.to_string(),
                format!("must lie in [0, {max}]"),
            );
        }
        match (self.channel, self.zero_hook_load_n) {
            (WobChannel::Wob, Some(z)) => fail(
                &mut out,
                &format!("{P}.zero_hook_load_n"),
                z.to_string(),
                "is the weight indicator's zero of a hook load: it needs channel = \"hook_load\""
                    .into(),
            ),
            (WobChannel::HookLoad, Some(z)) if !(z.is_finite() && z > 0.0) => fail(
                &mut out,
                &format!("{P}.zero_hook_load_n"),
                z.to_string(),
                "must be a finite number > 0 (N)".into(),
            ),
            _ => {}
        }
        let Some(duration) = duration_s else {
            return out;
        };
        if !out.is_empty() || !mapping_ok {
            return out;
        }
        let table = match self.table(Some((0.0, duration))) {
            Ok(t) => t,
            Err(e) => {
                fail(&mut out, &format!("{P}.{}", e.field), e.value, e.rule);
                return out;
            }
        };
        let src = self.source();
        match src.check_span(&table, self.channel.channel(), P, 0.0, duration) {
            Ok(()) => {}
            Err(SpanProblem::Start(v, r)) => {
                fail(&mut out, &format!("{P}.start_s"), v, r);
                return out;
            }
            Err(SpanProblem::Duration(v, r)) => {
                fail(&mut out, "simulation.duration_s", v, r);
                return out;
            }
        }
        let w = self.wob_table(&table, wob_n);
        if let Some((k, x)) =
            w.v.iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && x.abs() <= MAX_WOB_N))
        {
            fail(
                &mut out,
                &format!("{P}.record"),
                self.record.clone(),
                format!(
                    "the WOB it gives at {} s of record time is {x} N: it must lie within ±{MAX_WOB_N:e} N",
                    w.t[k] + w.start_s
                ),
            );
            return out;
        }
        let mut i = 0;
        let w0 = crate::record::table::interpolate(&w.t, &w.v, 0.0, &mut i);
        if (w0 - wob_n).abs() > START_WOB_TOLERANCE * wob_n.abs().max(1.0) {
            let note = src.start_note(&table, P);
            let what = match self.channel {
                WobChannel::Wob => "the recorded WOB".to_string(),
                WobChannel::HookLoad => format!(
                    "the WOB the recorded hook load indicates ({P}.zero_hook_load_n less the hook load)"
                ),
            };
            fail(
                &mut out,
                "operation.wob_n",
                wob_n.to_string(),
                format!("must be {what} at simulation time 0 ({note}), {w0} N: the run starts from steady drilling at operation.wob_n and the record is imposed from there; set operation.wob_n = {w0}"),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(name: &str, text: &str) -> String {
        let dir = std::env::temp_dir().join(format!("drillsim-wob-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }

    #[test]
    fn a_hook_load_is_read_as_the_weight_indicator() {
        // 1000 kN off bottom less 100 kN at the start, then 20 kN more slacked off.
        let path = record("hkld.csv", "t,HKLD\n0,900\n1,900\n2,880\n");
        let mut w = WobRecord {
            record: path,
            map: vec!["time=t:s".into(), "hook_load=HKLD:kN".into()],
            channel: WobChannel::HookLoad,
            ..Default::default()
        };
        let t = w.table(None).unwrap();
        let from_start = w.wob_table(&t, 100e3);
        assert_eq!(from_start.v, vec![100e3, 100e3, 120e3]);
        w.zero_hook_load_n = Some(1.0e6);
        let zeroed = w.wob_table(&t, 5.0);
        assert_eq!(zeroed.v, vec![100e3, 100e3, 120e3]);
        assert!(w.check(Some(2.0), 100e3).is_empty());
        let wrong = w.check(Some(2.0), 90e3);
        assert_eq!(wrong.len(), 1);
        assert_eq!(wrong[0].0, "operation.wob_n");
        assert!(
            wrong[0].2.contains("set operation.wob_n = 100000"),
            "{}",
            wrong[0].2
        );
        let long = w.check(Some(3.0), 100e3);
        assert_eq!(long[0].0, "simulation.duration_s");
    }

    #[test]
    fn faults_name_the_field() {
        let path = record("faults.csv", "t,W\n0,1\n1,2\n");
        let fields = |w: WobRecord| -> Vec<String> {
            w.check(Some(1.0), 1e3).into_iter().map(|f| f.0).collect()
        };
        assert_eq!(
            fields(WobRecord::default()),
            ["operation.wob_record.record"]
        );
        let base = WobRecord {
            record: path,
            map: vec!["time=t:s".into(), "wob=W:kN".into()],
            ..Default::default()
        };
        assert!(fields(base.clone()).is_empty());
        let f = fields(WobRecord {
            map: vec!["time=t:s".into(), "wob=W:rpm".into()],
            ..base.clone()
        });
        assert_eq!(f, ["operation.wob_record.map[1]"]);
        let f = fields(WobRecord {
            map: vec!["time=t:s".into(), "wob=X:kN".into()],
            ..base.clone()
        });
        assert_eq!(f, ["operation.wob_record.map[1]"]);
        let f = fields(WobRecord {
            channel: WobChannel::HookLoad,
            ..base.clone()
        });
        assert_eq!(f, ["operation.wob_record.map"]);
        let f = fields(WobRecord {
            zero_hook_load_n: Some(1e6),
            ..base.clone()
        });
        assert_eq!(f, ["operation.wob_record.zero_hook_load_n"]);
        let f = fields(WobRecord {
            smoothing_s: Some(1e9),
            start_s: Some(f64::NAN),
            ..base.clone()
        });
        assert_eq!(
            f,
            [
                "operation.wob_record.start_s",
                "operation.wob_record.smoothing_s"
            ]
        );
        let f = fields(WobRecord {
            start_s: Some(5.0),
            ..base
        });
        assert_eq!(f, ["operation.wob_record.start_s"]);
    }
}
