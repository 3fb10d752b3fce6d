//! Live runs: each a thread with its own `Stepper`, watched row by row (`Stepper::watch`):
//! paced to real time × a factor, paused, steered by schedule entries and stopped there.
//! Its rows and events are shared with the streams that send them to pages.

use drillsim::model::Drillstring;
use drillsim::scenario::{Scenario, ScheduleEntry};
use drillsim::sim::{Event, Steer, Stepper, NCOL};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Runs kept (finished ones are dropped oldest first beyond it).
const KEPT: usize = 64;

/// What a page or a script changes in a running simulation.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteerRequest {
    /// Rotary-speed set point (rad/s).
    pub rotary_speed_rad_s: Option<f64>,
    /// Applied WOB (N).
    pub wob_n: Option<f64>,
    /// Ramp time to the new set points (s); 0 = a step.
    #[serde(default)]
    pub ramp_s: f64,
    /// Switch the drive (a drive through the DC motor, with its gains), e.g.
    /// `{"kind": "strs-motor", "stiffness_n_m_rad": 1300}`.
    pub drive: Option<drillsim::scenario::DriveSpec>,
    /// Pacing: simulated seconds per wall second; 0 = as fast as possible.
    pub speed: Option<f64>,
    /// Pause (true) or resume (false).
    pub paused: Option<bool>,
    /// Pause when the run reaches this time (s); a negative value clears it.
    pub pause_at_s: Option<f64>,
}

impl SteerRequest {
    /// The schedule entry of the set-point changes, if any.
    pub fn entry(&self) -> Option<ScheduleEntry> {
        if self.rotary_speed_rad_s.is_none() && self.wob_n.is_none() && self.drive.is_none() {
            return None;
        }
        Some(ScheduleEntry {
            at_s: 0.0,
            ramp_s: self.ramp_s,
            rotary_speed_rad_s: self.rotary_speed_rad_s,
            wob_n: self.wob_n,
            hook_speed_m_s: None,
            hook: None,
            mud_flow_m3_s: None,
            drive: self.drive.clone(),
            note: "live".into(),
        })
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    Paused,
    Done,
    Cancelled,
    Failed(String),
}

/// A finished run's files.
pub struct Files {
    pub files: Vec<(&'static str, Vec<u8>)>,
    pub scenario_as_run: String,
    pub metrics: serde_json::Value,
}

pub struct State {
    pub rows: Vec<[f64; NCOL]>,
    pub events: Vec<Event>,
    pub status: Status,
    pub speed: f64,
    pub paused: bool,
    pub pause_at_s: Option<f64>,
    /// Entries given to the simulation (time set), and when each was asked for.
    pub entries: Vec<ScheduleEntry>,
    /// Steering latency: from the request to the simulation's passing the entry (s, wall).
    pub latencies_s: Vec<f64>,
    pending: Vec<(ScheduleEntry, Instant)>,
    applied_wait: Vec<(f64, Instant)>,
    pub files: Option<Files>,
}

pub struct Run {
    pub id: u64,
    pub scenario: Scenario,
    pub state: Mutex<State>,
    pub changed: Condvar,
    pub cancel: AtomicBool,
    /// Streams open on the run: when the last closes while it runs, the run is cancelled.
    pub streams: AtomicUsize,
}

impl Run {
    pub fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The scenario with the entries the run was given (or would be, with `extra`).
    pub fn as_run(&self, entries: &[ScheduleEntry], extra: Option<&ScheduleEntry>) -> Scenario {
        let mut s = self.scenario.clone();
        s.schedule.extend(entries.iter().cloned());
        s.schedule.extend(extra.cloned());
        s.schedule.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        s
    }

    /// The time a change asked for now is applied: two output rows (and at least 20 ms)
    /// after the last row, on the output grid, so that the integrator meets it as an event
    /// (a run of the scenario as run applies it identically); rounded to a microsecond so
    /// that the TOML file carries the same number.
    pub fn next_entry_time(&self, last: f64) -> f64 {
        let dt = self.scenario.simulation.output_interval_s;
        let lead = (2.0 * dt).max(0.02);
        // Less a rounding: 40.00 + 0.02 is the 4002nd row, not the 4003rd.
        let at = ((last + lead) / dt - 1e-6).ceil() * dt;
        format!("{at:.6}").parse().unwrap_or(at)
    }

    /// Applies a steering request: pacing at once, a set-point change queued for the
    /// simulation (checked first as the CLI checks a scenario). Answers the entry's time.
    pub fn steer(&self, req: &SteerRequest) -> Result<Option<f64>, String> {
        let mut st = self.lock();
        if !matches!(st.status, Status::Running | Status::Paused) {
            return Err(format!("the run is {}", status_name(&st.status)));
        }
        if let Some(v) = req.speed {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "speed = {v}: must be a number ≥ 0 (0 = as fast as possible)"
                ));
            }
            st.speed = v;
        }
        if let Some(p) = req.pause_at_s {
            st.pause_at_s = (p.is_finite() && p >= 0.0).then_some(p);
        }
        if let Some(p) = req.paused {
            st.paused = p;
        }
        if let Some(d) = req.drive.as_ref().filter(|d| d.reads_middle()) {
            // The run reads the mid-pipe only for the drives its scenario names.
            return Err(format!(
                "drive.kind = \"{}\" reads the mid-pipe, set up when a run starts: give it in the scenario's [[schedule]]",
                d.name()
            ));
        }
        let mut at = None;
        if let Some(mut e) = req.entry() {
            let last = st.rows.last().map_or(0.0, |r| r[0]);
            let after_pending = st.pending.last().map_or(f64::MIN, |(p, _)| p.at_s);
            e.at_s = self.next_entry_time(last).max(after_pending);
            let mut given = st.entries.clone();
            given.extend(st.pending.iter().map(|(p, _)| p.clone()));
            let candidate = self.as_run(&given, Some(&e));
            drillsim::scenario::validate(&candidate).map_err(|e| drillsim::error_chain(&e))?;
            at = Some(e.at_s);
            st.pending.push((e, Instant::now()));
        }
        drop(st);
        self.changed.notify_all();
        Ok(at)
    }
}

pub fn status_name(s: &Status) -> String {
    match s {
        Status::Running => "running".into(),
        Status::Paused => "paused".into(),
        Status::Done => "done".into(),
        Status::Cancelled => "cancelled".into(),
        Status::Failed(m) => format!("failed: {m}"),
    }
}

/// The runs of this server.
pub struct Registry {
    runs: Mutex<BTreeMap<u64, Arc<Run>>>,
    next: AtomicUsize,
    running: Arc<AtomicUsize>,
    pub max_running: usize,
}

/// Counts a running simulation (or replay) until dropped.
pub struct RunningSlot(Arc<AtomicUsize>);

impl Drop for RunningSlot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Registry {
    pub fn new(max_running: usize) -> Registry {
        Registry {
            runs: Mutex::new(BTreeMap::new()),
            next: AtomicUsize::new(1),
            running: Arc::new(AtomicUsize::new(0)),
            max_running,
        }
    }

    pub fn running(&self) -> usize {
        self.running.load(Ordering::SeqCst)
    }

    pub fn get(&self, id: u64) -> Option<Arc<Run>> {
        self.runs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&id)
            .cloned()
    }

    /// A place among the running simulations (replays count as one), held until dropped;
    /// Err 503 "busy" when they are all taken.
    pub fn slot(&self) -> Result<RunningSlot, (u16, String)> {
        let taken = self.running.fetch_add(1, Ordering::SeqCst);
        let slot = RunningSlot(self.running.clone());
        if taken >= self.max_running {
            return Err((
                503,
                format!(
                    "busy: {} simulations are running, the most this server runs at once; try again when one has ended",
                    self.max_running
                ),
            ));
        }
        Ok(slot)
    }

    /// Starts a run of `scenario` (validated): Err((status, message)) when busy or when
    /// the run cannot start (the library's refusal, e.g. the step budget).
    pub fn start(
        &self,
        scenario: Scenario,
        speed: f64,
        pause_at_s: Option<f64>,
    ) -> Result<Arc<Run>, (u16, String)> {
        let slot = self.slot()?;
        let id = self.next.fetch_add(1, Ordering::SeqCst) as u64;
        let run = Arc::new(Run {
            id,
            scenario,
            state: Mutex::new(State {
                rows: vec![],
                events: vec![],
                status: Status::Running,
                speed,
                paused: false,
                pause_at_s,
                entries: vec![],
                latencies_s: vec![],
                pending: vec![],
                applied_wait: vec![],
                files: None,
            }),
            changed: Condvar::new(),
            cancel: AtomicBool::new(false),
            streams: AtomicUsize::new(0),
        });
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let r = run.clone();
        std::thread::Builder::new()
            .name(format!("run-{id}"))
            .spawn(move || simulate(&r, ready_tx, slot))
            .map_err(|e| (503, format!("busy: cannot start a thread: {e}")))?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(message)) => return Err((422, message)),
            Err(_) => return Err((500, "the run's thread ended before it started".into())),
        }
        let mut runs = self.runs.lock().unwrap_or_else(|p| p.into_inner());
        runs.insert(id, run.clone());
        // Forget the oldest finished runs beyond the number kept.
        while runs.len() > KEPT {
            let old = runs
                .iter()
                .find(|(_, r)| !matches!(r.lock().status, Status::Running | Status::Paused));
            match old.map(|(k, _)| *k) {
                Some(k) => runs.remove(&k),
                None => break,
            };
        }
        Ok(run)
    }
}

/// The run's thread: the model and stepper are built here (a refusal goes back on
/// `ready`), then one `advance_to` over the whole run, watched.
fn simulate(run: &Arc<Run>, ready: mpsc::Sender<Result<(), String>>, slot: RunningSlot) {
    let s = &run.scenario;
    let started = Drillstring::new(s)
        .map_err(|e| drillsim::error_chain(&e))
        .and_then(|m| {
            let stepper = Stepper::new(&m).map_err(|e| drillsim::error_chain(&e))?;
            Ok((m, stepper))
        });
    let (_model, mut stepper) = match started {
        Ok(v) => v,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let _ = ready.send(Ok(()));
    let r = run.clone();
    let mut pacer = Pacer::new();
    let mut seen_events = 0;
    stepper.watch(Box::new(move |row, events| {
        watch(&r, &mut pacer, &mut seen_events, row, events)
    }));
    let outcome = stepper.advance_to(s.simulation.duration_s, |_| {});
    let entries = stepper.live_entries().to_vec();
    let cancelled = run.cancel.load(Ordering::SeqCst);
    let result = stepper.finish();
    // The simulation is over: its slot is free before its status says so.
    drop(slot);
    let mut st = run.lock();
    st.entries = entries.clone();
    st.status = match outcome {
        Err(_) if cancelled => Status::Cancelled,
        Err(e) => Status::Failed(drillsim::error_chain(&e)),
        Ok(()) => Status::Done,
    };
    if st.status == Status::Done {
        let as_run = run.as_run(&entries, None);
        let rendered = crate::output::run_files(&as_run, &result);
        let text = toml::to_string(&as_run).map_err(|e| e.to_string());
        match (rendered, text) {
            (Ok(files), Ok(text)) => {
                st.files = Some(Files {
                    files,
                    scenario_as_run: format!(
                        "# {} as run by drillsim serve: the changes made live are the [[schedule]] entries noted \"live\".\n{text}",
                        as_run.name
                    ),
                    metrics: serde_json::to_value(&result.metrics).unwrap_or_default(),
                })
            }
            (Err(e), _) => st.status = Status::Failed(format!("{e:#}")),
            (_, Err(e)) => st.status = Status::Failed(e),
        }
    }
    drop(st);
    run.changed.notify_all();
}

/// Real time × a factor: the wall time a simulated time is due at, reset at every change
/// of speed or pause.
struct Pacer {
    origin: Option<(Instant, f64, f64)>,
}

impl Pacer {
    fn new() -> Pacer {
        Pacer { origin: None }
    }
}

/// Called at each row: shares it, applies what was asked, paces and pauses.
fn watch(
    run: &Run,
    pacer: &mut Pacer,
    seen_events: &mut usize,
    row: &[f64; NCOL],
    events: &[Event],
) -> Steer {
    let t = row[0];
    let mut steer = Steer::default();
    let mut st = run.lock();
    st.rows.push(*row);
    if events.len() > *seen_events {
        st.events.extend_from_slice(&events[*seen_events..]);
        *seen_events = events.len();
    }
    // The latency of a change: its request to the first row at or past its time.
    let now = Instant::now();
    let mut passed = vec![];
    st.applied_wait.retain(|&(at, asked)| {
        if t >= at - 1e-9 {
            passed.push(now.duration_since(asked).as_secs_f64());
            false
        } else {
            true
        }
    });
    st.latencies_s.extend(passed);
    loop {
        if run.cancel.load(Ordering::SeqCst) {
            steer.stop = true;
            break;
        }
        // Changes asked for are handed over at once, also while paused.
        for (e, asked) in std::mem::take(&mut st.pending) {
            st.applied_wait.push((e.at_s, asked));
            st.entries.push(e.clone());
            steer.entries.push(e);
        }
        if st.pause_at_s.is_some_and(|p| t >= p - 1e-9) {
            st.pause_at_s = None;
            st.paused = true;
        }
        if st.paused {
            st.status = Status::Paused;
            pacer.origin = None;
            run.changed.notify_all();
            st = run
                .changed
                .wait_timeout(st, Duration::from_millis(100))
                .unwrap_or_else(|p| p.into_inner())
                .0;
            continue;
        }
        st.status = Status::Running;
        let speed = st.speed;
        if speed <= 0.0 {
            pacer.origin = None;
            break;
        }
        let (t0_wall, t0_sim, s0) = *pacer.origin.get_or_insert((Instant::now(), t, speed));
        if s0 != speed {
            pacer.origin = None;
            continue;
        }
        let due = t0_wall + Duration::from_secs_f64(((t - t0_sim) / speed).max(0.0));
        let now = Instant::now();
        if now >= due {
            break;
        }
        // Waits in short pieces, so that a change or a cancel is seen within them.
        st = run
            .changed
            .wait_timeout(st, (due - now).min(Duration::from_millis(20)))
            .unwrap_or_else(|p| p.into_inner())
            .0;
        if !st.pending.is_empty() {
            continue;
        }
        if Instant::now() >= due {
            break;
        }
    }
    drop(st);
    run.changed.notify_all();
    steer
}
