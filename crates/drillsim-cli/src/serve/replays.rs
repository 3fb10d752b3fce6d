//! Replays: the library's `Replay` (the observer on a recorded log, docs/recorded-data.md)
//! on a record uploaded with the request. Each is a thread of its own, counted against the
//! running simulations' cap; it reads the record with the library's `RecordReader`, pushes
//! each sample through `Replay::push`, paces the updates to the record's time × a factor,
//! and shares every `stride`-th update and every detection with the streams, then the
//! library's `Summary`. The record is read through once before the replay starts, so a bad
//! line is refused with the request, by line and column, as `drillsim replay` refuses it.

use super::runs::{status_name, Registry, RunningSlot, Status};
use drillsim::model::Drillstring;
use drillsim::record::reader::RecordReader;
use drillsim::record::{Mapping, RecordChannel, Sample};
use drillsim::replay::{Replay, Window, COLUMNS, NCOL};
use drillsim::scenario::Scenario;
use drillsim::sim::Event;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// The columns of a replay's rows a page is sent (of `replay::COLUMNS`); with a recorded
/// bit speed, `bit_speed_rad_s` too.
pub const STREAMED: &[&str] = &[
    "time_s",
    "table_speed_rad_s",
    "surface_torque_n_m",
    "hook_load_n",
    "current_a",
    "bit_speed_est_rad_s",
    "bit_speed_lagged_rad_s",
    "lag_s",
    "tob_est_n_m",
    "wob_est_n",
    "stuck_est",
    "bouncing_est",
    "stuck_lagged",
    "bouncing_lagged",
    "input_age_s",
];

/// Updates kept and sent a replay: a longer record is sent every `stride`-th update (the
/// summary is over all of them).
pub const MAX_ROWS: u64 = 100_000;
/// Detections kept a replay (a chattering detector on a long record makes many).
pub const MAX_EVENTS: usize = 10_000;
/// Replays kept (finished ones are dropped oldest first beyond it).
const KEPT: usize = 64;

/// What a replay is asked to do.
pub struct Job {
    pub scenario: Scenario,
    pub mapping: Mapping,
    pub window: Window,
    /// The record's name, for messages.
    pub name: String,
    pub record: Vec<u8>,
    /// Record seconds per wall second; 0 = as fast as possible.
    pub speed: f64,
}

pub struct State {
    pub rows: Vec<[f64; NCOL]>,
    pub events: Vec<Event>,
    /// Observer updates made.
    pub updates: u64,
    pub status: Status,
    /// The library's summary, when done.
    pub summary: Option<Value>,
}

pub struct ReplayRun {
    pub id: u64,
    /// The record's name, the mapping read, the scenario's name.
    pub name: String,
    pub mapping: String,
    pub scenario: String,
    pub columns: Vec<&'static str>,
    /// The record's first and last times (s), and its samples.
    pub span: (f64, f64),
    pub samples: u64,
    pub stride: u64,
    pub observer_rate_hz: f64,
    pub speed: f64,
    pub state: Mutex<State>,
    pub changed: Condvar,
    pub cancel: AtomicBool,
    /// Streams open on the replay: when the last closes while it runs, it is cancelled.
    pub streams: AtomicUsize,
}

impl ReplayRun {
    pub fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The places in a row of the streamed columns.
    pub fn index(&self) -> Vec<usize> {
        self.columns
            .iter()
            .map(|c| {
                COLUMNS
                    .iter()
                    .position(|k| k == c)
                    .expect("a replay column")
            })
            .collect()
    }

    /// The replay as JSON, its state locked by the caller.
    pub fn describe_locked(&self, st: &State) -> Value {
        let mut v = json!({
            "id": self.id,
            "record": self.name,
            "mapping": self.mapping,
            "scenario": self.scenario,
            "status": status_name(&st.status),
            "time_s": st.rows.last().map_or(self.span.0, |r| r[0]),
            "start_s": self.span.0,
            "end_s": self.span.1,
            "samples": self.samples,
            "updates": st.updates,
            "rows": st.rows.len(),
            "stride": self.stride,
            "observer_rate_hz": self.observer_rate_hz,
            "speed": self.speed,
            "columns": self.columns,
        });
        if let Some(s) = &st.summary {
            v["summary"] = s.clone();
        }
        v
    }

    pub fn describe(&self) -> Value {
        let st = self.lock();
        self.describe_locked(&st)
    }
}

/// A refusal: the status and the message.
type Refused = (u16, String);

/// The replays of this server.
pub struct Replays {
    replays: Mutex<BTreeMap<u64, Arc<ReplayRun>>>,
    next: AtomicUsize,
}

impl Replays {
    pub fn new() -> Replays {
        Replays {
            replays: Mutex::new(BTreeMap::new()),
            next: AtomicUsize::new(1),
        }
    }

    pub fn get(&self, id: u64) -> Option<Arc<ReplayRun>> {
        self.replays
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&id)
            .cloned()
    }

    /// Starts a replay: refused (422) with the library's message when the scenario, the
    /// mapping or the record cannot be replayed, 503 when the server is busy.
    pub fn start(&self, runs: &Registry, job: Job) -> Result<Arc<ReplayRun>, Refused> {
        let unreplayable = |e: &dyn std::error::Error| (422, drillsim::error_chain(e));
        let model = Drillstring::new(&job.scenario).map_err(|e| unreplayable(&e))?;
        // The mapping read: the one given, or drillsim's own columns found in the header.
        let reader = RecordReader::new(job.name.clone(), &job.record[..], &job.mapping, None)
            .map_err(|e| unreplayable(&e))?;
        let mapping = reader.mapping().clone();
        let replay =
            Replay::new(model.params(), &mapping, job.window).map_err(|e| unreplayable(&e))?;
        let slot = runs.slot()?;
        let (samples, span) = read_through(reader).map_err(|e| unreplayable(&e))?;
        let updates = ((span.1 - span.0) / replay.period()).max(0.0) as u64 + 1;
        let mut columns = STREAMED.to_vec();
        if mapping.has(RecordChannel::BitSpeed) {
            columns.push("bit_speed_rad_s");
        }
        let id = self.next.fetch_add(1, Ordering::SeqCst) as u64;
        let run = Arc::new(ReplayRun {
            id,
            name: job.name.clone(),
            mapping: mapping.to_string(),
            scenario: job.scenario.name.clone(),
            columns,
            span,
            samples,
            stride: updates.div_ceil(MAX_ROWS).max(1),
            observer_rate_hz: 1.0 / replay.period(),
            speed: job.speed,
            state: Mutex::new(State {
                rows: vec![],
                events: vec![],
                updates: 0,
                status: Status::Running,
                summary: None,
            }),
            changed: Condvar::new(),
            cancel: AtomicBool::new(false),
            streams: AtomicUsize::new(0),
        });
        let r = run.clone();
        std::thread::Builder::new()
            .name(format!("replay-{id}"))
            .spawn(move || work(&r, replay, &job, &mapping, slot))
            .map_err(|e| (503, format!("busy: cannot start a thread: {e}")))?;
        let mut replays = self.replays.lock().unwrap_or_else(|p| p.into_inner());
        replays.insert(id, run.clone());
        while replays.len() > KEPT {
            let old = replays
                .iter()
                .find(|(_, r)| !matches!(r.lock().status, Status::Running));
            match old.map(|(k, _)| *k) {
                Some(k) => replays.remove(&k),
                None => break,
            };
        }
        Ok(run)
    }
}

/// The record read through once: its samples and its first and last times, or the first
/// line that cannot be read.
fn read_through(
    mut reader: RecordReader<&[u8]>,
) -> Result<(u64, (f64, f64)), drillsim::record::reader::RecordError> {
    let (mut n, mut first, mut last) = (0, f64::NAN, f64::NAN);
    let mut s = Sample::empty(0.0);
    while reader.next_sample(&mut s)? {
        if n == 0 {
            first = s.t;
        }
        last = s.t;
        n += 1;
    }
    Ok((n, (first, last)))
}

/// The replay's thread: each sample pushed, each update kept (every stride-th) and paced,
/// then the summary.
fn work(run: &ReplayRun, mut replay: Replay, job: &Job, mapping: &Mapping, slot: RunningSlot) {
    let outcome = (|| -> Result<Option<drillsim::replay::Summary>, String> {
        let mut reader = RecordReader::new(job.name.clone(), &job.record[..], mapping, None)
            .map_err(|e| drillsim::error_chain(&e))?;
        let mut pace: Option<(Instant, f64, f64)> = None;
        let mut sample = Sample::empty(0.0);
        while reader
            .next_sample(&mut sample)
            .map_err(|e| drillsim::error_chain(&e))?
        {
            replay
                .push(&sample, &mut |row, events| {
                    keep(run, row, events);
                    wait_until_due(run, &mut pace, row.values[0]);
                })
                .map_err(|e| drillsim::error_chain(&e))?;
            if run.cancel.load(Ordering::SeqCst) {
                return Ok(None);
            }
        }
        replay.finish().map(Some).map_err(|e| e.to_string())
    })();
    // The replay is over: its slot is free before its status says so.
    drop(slot);
    let mut st = run.lock();
    match outcome {
        Ok(Some(summary)) => {
            st.summary = Some(serde_json::to_value(&summary).unwrap_or_default());
            st.status = Status::Done;
        }
        Ok(None) => st.status = Status::Cancelled,
        Err(message) => st.status = Status::Failed(message),
    }
    drop(st);
    run.changed.notify_all();
}

/// One update: kept if it is a stride-th one or brings a detection.
fn keep(run: &ReplayRun, row: &drillsim::replay::Row, events: &[Event]) {
    let mut st = run.lock();
    if st.updates.is_multiple_of(run.stride) || !events.is_empty() {
        st.rows.push(row.values);
    }
    st.updates += 1;
    let room = MAX_EVENTS.saturating_sub(st.events.len());
    st.events.extend(events.iter().take(room).cloned());
    drop(st);
    run.changed.notify_all();
}

/// Waits until record time `t` is due at the replay's pace (record time × speed from the
/// first update), in pieces of at most 20 ms so that a cancel is seen at once.
/// Across a gap the observer restarts after (`replay::MAX_GAP_S`), the pace starts again:
/// a night between two logs is not waited for.
fn wait_until_due(run: &ReplayRun, pace: &mut Option<(Instant, f64, f64)>, t: f64) {
    if run.speed <= 0.0 {
        return;
    }
    if pace.is_some_and(|(_, _, last)| t - last > drillsim::replay::MAX_GAP_S) {
        *pace = None;
    }
    let (wall0, t0, _) = *pace.get_or_insert((Instant::now(), t, t));
    if let Some(p) = pace.as_mut() {
        p.2 = t;
    }
    let due = wall0 + Duration::from_secs_f64(((t - t0) / run.speed).clamp(0.0, 1e9));
    while !run.cancel.load(Ordering::SeqCst) {
        let now = Instant::now();
        if now >= due {
            return;
        }
        std::thread::sleep((due - now).min(Duration::from_millis(20)));
    }
}
