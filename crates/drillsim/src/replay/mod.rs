//! The observer on recorded data (docs/recorded-data.md): a rig's surface log in, the
//! bit's estimated motion, stick-slip and bounce out, from data alone.
//!
//! [`Replay`] takes a record's samples one at a time ([`Replay::push`]) and updates the
//! scenario's observer on its own clock (`observer.rate_hz`), with each channel held or
//! interpolated at the update times ([`crate::record::resample`]). An update falling within
//! a millionth of a period of a sample is taken at the sample's time, so a record at the
//! observer's rate (a run's own `record.csv`) is replayed at exactly its times, and the
//! estimates are the simulation's to rounding. Each update is emitted as soon as the
//! sample at or after its time has arrived: at most one sample of latency, no memory that
//! grows with the record (the live twin, `drillsim replay --follow`).
//!
//! Channels the observer needs and the record lacks are derived where the top drive's
//! equations allow it, and the summary says so: the motor voltage from the armature
//! equation V = R i + L di/dt + K n ω; the current from the surface torque through the
//! table's equation n K i = T_s + J ω̇ + C ω; the block's speed from its position or, while
//! drilling steadily, the rate of penetration.

use crate::drives::{ChannelId, Measurements};
use crate::model::Params;
use crate::observer::{Estimates, Observer};
use crate::record::resample::Resampler;
use crate::record::{Mapping, RecordChannel as R, Sample};
use crate::sim::columns::Event;
use serde::Serialize;
use std::collections::VecDeque;

/// Why a replay cannot start.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The scenario has no observer.
    #[error("the scenario has no observer: set observer.enabled = true (or use scenarios/fig10-observer.toml) to replay a record")]
    NoObserver,
    /// A channel the observer needs is neither mapped nor derivable.
    #[error("the record has no {what}: {hint}")]
    Missing {
        /// What is missing.
        what: &'static str,
        /// What to map.
        hint: &'static str,
    },
    /// The observer's design failed.
    #[error("observer design")]
    Design(#[from] crate::linalg::care::CareError),
    /// The record's clock cannot be followed: its times are so large that one observer
    /// period does not change them in floating point.
    #[error("time {t_s} s: one observer period ({period_s} s) does not change it in floating point; map the time column with its unit, or give times from the record's start")]
    Clock {
        /// The sample's time (s).
        t_s: f64,
        /// The observer's period (s).
        period_s: f64,
    },
    /// The scenario with the inputs a record implies does not validate.
    #[error("the observer with the record's inputs")]
    Derived(#[source] crate::scenario::ScenarioError),
    /// The window is not inside the record.
    #[error("window {start} … {end} s: {message}")]
    Window {
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
        /// What is wrong.
        message: String,
    },
}

/// Where an input of the observer comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// The record's channel.
    Recorded,
    /// The armature equation, from the current and the table speed.
    Armature,
    /// The table's equation, from the surface torque and the table speed.
    TableEquation,
    /// The surface torque from the current through the table's equation.
    FromCurrent,
    /// The block position's rate of change.
    BlockPosition,
    /// The rate of penetration (the block follows the bit while drilling steadily).
    Rop,
    /// Not recorded: zero.
    Zero,
}

/// How each input of the observer is obtained.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sources {
    /// Table speed: always recorded.
    pub table_speed: Source,
    /// Motor current.
    pub current: Source,
    /// Motor voltage.
    pub voltage: Source,
    /// Surface torque (read when the observer's inputs include it).
    pub surface_torque: Source,
    /// Hook load: always recorded.
    pub hook_load: Source,
    /// The block's speed.
    pub block_speed: Source,
}

/// The metrics window of a replay: the estimates' metrics and scores are over these times.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Window {
    /// Start (s, record time).
    pub start_s: f64,
    /// End (s; infinite: to the record's end).
    #[serde(serialize_with = "finite_or_null")]
    pub end_s: f64,
}

fn finite_or_null<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

impl Default for Window {
    fn default() -> Self {
        Window {
            start_s: f64::NEG_INFINITY,
            end_s: f64::INFINITY,
        }
    }
}

impl Window {
    /// `START:END` in seconds of record time; either may be empty (from the record's start,
    /// to its end), e.g. `40:60`, `40:`, `:60`. The error says what is wrong, for the caller
    /// to prefix with where the text came from (`--window 40`).
    pub fn parse(text: &str) -> Result<Window, String> {
        let (a, b) = text.split_once(':').ok_or_else(|| {
            "expected START:END in seconds, e.g. 40:60 (either may be empty)".to_string()
        })?;
        let num = |v: &str, default: f64| -> Result<f64, String> {
            if v.trim().is_empty() {
                return Ok(default);
            }
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{v}` is not a number of seconds"))
        };
        let w = Window {
            start_s: num(a, f64::NEG_INFINITY)?,
            end_s: num(b, f64::INFINITY)?,
        };
        if w.end_s <= w.start_s {
            return Err("the end must be after the start".into());
        }
        Ok(w)
    }

    fn contains(&self, t: f64) -> bool {
        t >= self.start_s && t <= self.end_s
    }
}

/// The columns of a replay's rows, in order.
pub const COLUMNS: [&str; 24] = [
    "time_s",
    "table_speed_rad_s",
    "current_a",
    "voltage_v",
    "surface_torque_n_m",
    "hook_load_n",
    "block_speed_m_s",
    "input_age_s",
    "bit_speed_est_rad_s",
    "twist_est_rad",
    "tob_est_n_m",
    "wob_est_n",
    "bit_axial_velocity_est_m_s",
    "friction_mu0_est",
    "friction_alpha_est",
    "stuck_est",
    "bouncing_est",
    "bit_speed_lagged_rad_s",
    "tob_lagged_n_m",
    "wob_lagged_n",
    "lag_s",
    "stuck_lagged",
    "bouncing_lagged",
    "bit_speed_rad_s",
];

/// Number of columns.
pub const NCOL: usize = COLUMNS.len();

/// One update of the observer on the record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// The values of [`COLUMNS`]; the recorded bit speed is NaN where the record has none.
    pub values: [f64; NCOL],
    /// The observer's estimates after the update.
    pub estimates: Estimates,
}

/// The motor and table constants the derived channels use.
#[derive(Clone, Copy, Debug)]
struct Drive {
    resistance: f64,
    inductance: f64,
    /// K n: back-EMF per table speed (V s/rad), and table torque per ampere (N m/A).
    k_n: f64,
    table_inertia: f64,
    table_damping: f64,
    derrick: f64,
}

/// The observer's inputs at one update.
#[derive(Clone, Copy, Debug, Default)]
struct Inputs {
    t: f64,
    table_speed: f64,
    current: f64,
    voltage: f64,
    surface_torque: f64,
    hook_load: f64,
    block_speed: f64,
    /// The table's acceleration, low-passed (rad/s²).
    acceleration: f64,
    age: f64,
}

/// A gap in a record longer than this (s) restarts the observer after it.
pub const MAX_GAP_S: f64 = 10.0;

/// The recorded bit speed scores an update only while its last sample is at most this old
/// (s): a downhole tool that stops is not held as the truth.
pub const MAX_TRUTH_AGE_S: f64 = 0.5;

/// Time constant of the low-pass on a voltage derived from the armature equation (s).
pub const VOLTAGE_FILTER_S: f64 = 0.5;

/// Time constant of the low-pass on the table's acceleration (s), for the derived current
/// and surface torque: 5 observer periods at 100 Hz, short beside the torsional period.
pub const DERIVATIVE_FILTER_S: f64 = 0.05;

/// The observer replayed on a record.
#[derive(Debug)]
pub struct Replay {
    observer: Observer,
    resampler: Resampler,
    period: f64,
    /// Next update time; None before the start.
    next: Option<f64>,
    /// How each input is obtained.
    pub sources: Sources,
    drive: Drive,
    prev: Option<Inputs>,
    /// The channels that must hold a value before the observer starts.
    required: Vec<usize>,
    /// The channels whose age is reported (the recorded inputs).
    aged: Vec<usize>,
    score: Accumulator,
    window: Window,
    /// Samples read.
    pub samples: u64,
    /// Restarts of the observer after a gap in the record.
    pub restarts: u64,
    first_t: Option<f64>,
    last_t: f64,
    has_truth: bool,
}

impl Replay {
    /// A replay of a record mapped by `mapping` through the observer of `params`, its
    /// metrics over `window`.
    pub fn new(params: &Params, mapping: &Mapping, window: Window) -> Result<Self, ReplayError> {
        if !params.observer().enabled {
            return Err(ReplayError::NoObserver);
        }
        let reads_torque = params.observer_reads(ChannelId::SurfaceTorque);
        let has = |c: R| mapping.has(c);
        if !has(R::TableSpeed) {
            return Err(ReplayError::Missing {
                what: "table speed",
                hint: "map it, e.g. --map table_speed=TopRPM:rpm",
            });
        }
        if !has(R::HookLoad) {
            return Err(ReplayError::Missing {
                what: "hook load",
                hint: "map it, e.g. --map hook_load=HKLD:klbf (the axial observer reads it)",
            });
        }
        let current = if has(R::Current) {
            Source::Recorded
        } else if has(R::SurfaceTorque) {
            Source::TableEquation
        } else {
            return Err(ReplayError::Missing {
                what: "motor current or surface torque",
                hint: "map current=COLUMN:A, or surface_torque=COLUMN:kN.m (the current then follows from the table's equation)",
            });
        };
        let surface_torque = if has(R::SurfaceTorque) {
            Source::Recorded
        } else if reads_torque {
            return Err(ReplayError::Missing {
                what: "surface torque",
                hint: "the observer's inputs include surface_torque: map surface_torque=COLUMN:UNIT, or drop it from observer.inputs",
            });
        } else {
            Source::FromCurrent
        };
        let sources = Sources {
            table_speed: Source::Recorded,
            current,
            voltage: if has(R::Voltage) {
                Source::Recorded
            } else {
                Source::Armature
            },
            surface_torque,
            hook_load: Source::Recorded,
            block_speed: if has(R::BlockSpeed) {
                Source::Recorded
            } else if has(R::BlockPosition) {
                Source::BlockPosition
            } else if has(R::Rop) {
                Source::Rop
            } else {
                Source::Zero
            },
        };
        let recorded = |c: R, s: Source| (s == Source::Recorded).then_some(c.index());
        let required: Vec<usize> = [
            recorded(R::TableSpeed, Source::Recorded),
            recorded(R::HookLoad, Source::Recorded),
            recorded(R::Current, sources.current),
            recorded(R::Voltage, sources.voltage),
            recorded(R::SurfaceTorque, sources.surface_torque),
            match sources.current {
                Source::TableEquation => Some(R::SurfaceTorque.index()),
                _ => None,
            },
        ]
        .into_iter()
        .flatten()
        .collect();
        let mut aged = required.clone();
        aged.extend(
            [R::BlockSpeed, R::BlockPosition, R::Rop]
                .into_iter()
                .filter(|&c| has(c))
                .map(R::index),
        );
        let mo = params.motor();
        // A surface torque without the current: the observer reads the torque (its lagged
        // reconstruction and predictor then use it directly, as with a torque sub), and the
        // current it also reads is the table equation's.
        let observer = if current == Source::TableEquation && !reads_torque {
            let with_torque = params
                .changed(|s| {
                    s.observer
                        .inputs
                        .push(ChannelId::SurfaceTorque.name().into())
                })
                .map_err(ReplayError::Derived)?;
            Observer::new(&with_torque)?
        } else {
            Observer::new(params)?
        };
        Ok(Replay {
            period: observer.period,
            observer,
            resampler: Resampler::new(mapping),
            next: None,
            sources,
            drive: Drive {
                resistance: mo.resistance_ohm,
                inductance: mo.inductance_h,
                k_n: mo.torque_constant_n_m_a * mo.gear_ratio,
                table_inertia: mo.drive_inertia(),
                table_damping: mo.table_damping_n_m_s,
                derrick: params.rig().derrick_stiffness_n_m,
            },
            prev: None,
            required,
            aged,
            score: Accumulator::new(params.observer().stick_speed_rad_s),
            window,
            samples: 0,
            restarts: 0,
            first_t: None,
            last_t: f64::NAN,
            has_truth: mapping.has(R::BitSpeed),
        })
    }

    /// The observer's update period (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Takes the record's next sample; `out` receives every update it completes (the ones
    /// due before it and at it), with the events of each.
    pub fn push(
        &mut self,
        s: &Sample,
        out: &mut impl FnMut(&Row, &[Event]),
    ) -> Result<(), ReplayError> {
        self.samples += 1;
        self.first_t.get_or_insert(s.t);
        self.last_t = s.t;
        let snap = 1e-6 * self.period;
        if s.t + self.period == s.t {
            return Err(ReplayError::Clock {
                t_s: s.t,
                period_s: self.period,
            });
        }
        // A gap in the record longer than MAX_GAP_S: the observer restarts at this sample
        // (held values across it would be fiction, and a clock jump of days would mean
        // millions of updates).
        if self.next.is_some_and(|t| s.t - t > MAX_GAP_S) {
            self.next = None;
            self.prev = None;
            self.restarts += 1;
        }
        // The updates before this sample: the channels held (or interpolated towards it).
        while let Some(t) = self.next.filter(|&t| t < s.t - snap) {
            self.update(t, Some(s), out);
        }
        self.resampler.commit(s);
        match self.next {
            None => {
                if self.required.iter().all(|&k| self.resampler.has(k)) {
                    self.start(s.t, s, out);
                }
            }
            Some(t) if t <= s.t + snap => self.update(s.t, None, out),
            Some(_) => {}
        }
        Ok(())
    }

    fn inputs(&mut self, t: f64, ahead: Option<&Sample>) -> Inputs {
        let r = &self.resampler;
        let at = |c: R| r.at(c.index(), t, ahead).0;
        let age = self
            .aged
            .iter()
            .filter(|&&k| r.has(k))
            .map(|&k| r.at(k, t, ahead).1)
            .fold(0.0, f64::max);
        let d = self.drive;
        let prev = self.prev;
        let rate = |now: f64, before: Option<f64>| match (prev, before) {
            (Some(p), Some(b)) if t > p.t => (now - b) / (t - p.t),
            _ => 0.0,
        };
        let table_speed = at(R::TableSpeed);
        // The table's acceleration, low-passed: a difference of noisy speed samples over one
        // period, times the drive's inertia, would swamp the torque it corrects.
        let raw = if prev.is_some() {
            r.rate(R::TableSpeed.index())
        } else {
            0.0
        };
        let h = prev.map_or(0.0, |p| t - p.t);
        let acceleration = prev.map_or(0.0, |p| {
            p.acceleration + h / (DERIVATIVE_FILTER_S + h) * (raw - p.acceleration)
        });
        let surface_torque_rec = at(R::SurfaceTorque);
        let current = match self.sources.current {
            Source::Recorded => at(R::Current),
            _ => {
                (surface_torque_rec
                    + d.table_inertia * acceleration
                    + d.table_damping * table_speed)
                    / d.k_n
            }
        };
        let surface_torque = match self.sources.surface_torque {
            Source::Recorded => surface_torque_rec,
            _ => d.k_n * current - d.table_inertia * acceleration - d.table_damping * table_speed,
        };
        let voltage = match self.sources.voltage {
            Source::Recorded => at(R::Voltage),
            _ => {
                // Mostly back-EMF (R is small): the speed's noise times K n would drive the
                // chain observer harder than its current noise, so the armature equation's
                // voltage is low-passed.
                let raw = d.resistance * current
                    + d.inductance
                        * if self.sources.current == Source::Recorded {
                            r.rate(R::Current.index())
                        } else {
                            rate(current, prev.map(|p| p.current))
                        }
                    + d.k_n * table_speed;
                match prev {
                    Some(p) if h > 0.0 => {
                        p.voltage + h / (VOLTAGE_FILTER_S + h) * (raw - p.voltage)
                    }
                    _ => raw,
                }
            }
        };
        let block_speed = match self.sources.block_speed {
            Source::Recorded => at(R::BlockSpeed),
            // The position is up, the speed down.
            Source::BlockPosition => -r.rate(R::BlockPosition.index()),
            Source::Rop => at(R::Rop),
            _ => 0.0,
        };
        let block_speed = if block_speed.is_nan() {
            0.0
        } else {
            block_speed
        };
        Inputs {
            t,
            table_speed,
            current,
            voltage,
            surface_torque,
            hook_load: at(R::HookLoad),
            block_speed,
            acceleration,
            age,
        }
    }

    fn measurements(i: &Inputs) -> Measurements {
        Measurements {
            t: i.t,
            current: i.current,
            voltage: i.voltage,
            table_speed: i.table_speed,
            surface_torque: i.surface_torque,
            hook_load: i.hook_load,
            ..Default::default()
        }
    }

    fn start(&mut self, t: f64, s: &Sample, out: &mut impl FnMut(&Row, &[Event])) {
        let i = self.inputs(t, None);
        let m = Self::measurements(&i);
        self.observer.start(&m, self.drive.k_n, self.drive.derrick);
        self.prev = Some(i);
        self.next = Some(self.observer.next_update);
        let row = self.row(&i, s.get(R::BitSpeed));
        out(&row, &[]);
    }

    fn update(&mut self, t: f64, ahead: Option<&Sample>, out: &mut impl FnMut(&Row, &[Event])) {
        let i = self.inputs(t, ahead);
        let m = Self::measurements(&i);
        let before = self.observer.estimates;
        self.observer.update(&m, i.block_speed);
        self.next = Some(self.observer.next_update);
        self.prev = Some(i);
        // Empty (no allocation) unless a detection changed.
        let events: Vec<Event> =
            crate::sim::observer_events(t, &before, &self.observer.estimates).collect();
        // The recorded bit speed at the update, held like the other channels.
        let truth = match self.resampler.at(R::BitSpeed.index(), t, ahead) {
            (v, age) if self.has_truth && age <= MAX_TRUTH_AGE_S => v,
            _ => f64::NAN,
        };
        let row = self.row(&i, truth);
        if self.window.contains(t) {
            self.score.add(&row, &events);
        }
        self.score.remember_truth(t, truth);
        out(&row, &events);
    }

    fn row(&self, i: &Inputs, truth: f64) -> Row {
        let e = self.observer.estimates;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        let la = e.lagged;
        let lagged = |v: f64| if la.valid { v } else { f64::NAN };
        Row {
            values: [
                i.t,
                i.table_speed,
                i.current,
                i.voltage,
                i.surface_torque,
                i.hook_load,
                i.block_speed,
                i.age,
                e.bit_speed_rad_s,
                e.twist_rad,
                e.tob_n_m,
                e.wob_n,
                e.bit_axial_velocity_m_s,
                e.friction_mu0,
                e.friction_alpha,
                flag(e.stuck),
                flag(e.bouncing),
                lagged(la.bit_speed_rad_s),
                lagged(la.tob_n_m),
                lagged(la.wob_n),
                i.t - la.time_s,
                flag(la.valid && la.stuck),
                flag(la.valid && la.bouncing),
                truth,
            ],
            estimates: e,
        }
    }

    /// The summary at the end of the record.
    pub fn finish(&self) -> Result<Summary, ReplayError> {
        let (first, last) = (self.first_t.unwrap_or(f64::NAN), self.last_t);
        let w = self.window;
        let err = |message: String| ReplayError::Window {
            start: w.start_s,
            end: w.end_s,
            message,
        };
        if self.next.is_none() {
            return Err(err(format!(
                "the observer never started: no row of the record ({} read) holds every channel it needs",
                self.samples
            )));
        }
        if w.end_s.is_finite() && last < w.end_s - self.period {
            return Err(err(format!(
                "the record ends at {last} s, before the window's end: shorten the window or give a longer record"
            )));
        }
        if self.score.n == 0 {
            return Err(err(format!(
                "no observer update of the record ({first} … {last} s) falls in it"
            )));
        }
        if w.start_s.is_finite() && w.start_s < first - self.period {
            return Err(err(format!(
                "the record starts at {first} s, after the window's start"
            )));
        }
        Ok(Summary {
            samples: self.samples,
            restarts: self.restarts,
            start_s: first,
            end_s: last,
            observer_rate_hz: 1.0 / self.period,
            sources: self.sources,
            window: Window {
                start_s: w.start_s.max(first),
                end_s: w.end_s.min(last),
            },
            estimates: self.score.estimates(),
            score: self.has_truth.then(|| self.score.score()),
        })
    }
}

/// What a replay found.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Samples read.
    pub samples: u64,
    /// Restarts of the observer after a gap in the record.
    pub restarts: u64,
    /// The record's first and last times (s).
    pub start_s: f64,
    /// Last time (s).
    pub end_s: f64,
    /// The observer's update rate (Hz).
    pub observer_rate_hz: f64,
    /// How each input was obtained.
    pub sources: Sources,
    /// The metrics window.
    pub window: Window,
    /// The estimates' metrics over the window.
    pub estimates: EstimatedMetrics,
    /// Against the recorded bit speed, where the record has one.
    pub score: Option<Score>,
}

/// What the estimates say of the window.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EstimatedMetrics {
    /// Updates in the window.
    pub updates: u64,
    /// Mean table speed (rad/s).
    pub table_speed_mean_rad_s: f64,
    /// The real-time bit speed estimate's minimum, maximum and mean (rad/s).
    pub bit_speed_min_rad_s: f64,
    /// Maximum (rad/s).
    pub bit_speed_max_rad_s: f64,
    /// Mean (rad/s).
    pub bit_speed_mean_rad_s: f64,
    /// Stick-slip severity of the real-time estimate, (max − min)/(2 mean).
    pub ssi: f64,
    /// Stick-slip severity of the lagged estimate.
    pub ssi_lagged: f64,
    /// Whether the estimates say the bit stick-slips: a lagged stick phase in the window.
    pub stick_slip: bool,
    /// Fraction of updates the real-time estimate calls stuck.
    pub stuck_fraction: f64,
    /// Stick phases the lagged estimate found (their starts in the window).
    pub stick_phases_lagged: u64,
    /// Bounce episodes the lagged estimate found.
    pub bounce_episodes_lagged: u64,
    /// Oldest input over the window (s): a gap in the record shows here.
    pub max_input_age_s: f64,
}

/// The estimates against a recorded bit speed.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Score {
    /// RMS error of the real-time estimate (rad/s).
    pub bit_speed_rms_rad_s: f64,
    /// The same over the mean table speed.
    pub bit_speed_rms_over_table_speed: f64,
    /// RMS error of the lagged estimate against the recorded bit speed at the lag (rad/s).
    pub bit_speed_lagged_rms_rad_s: f64,
    /// The same over the mean table speed.
    pub bit_speed_lagged_rms_over_table_speed: f64,
    /// The real-time stick detection, sample-wise, against |ω_b| below the observer's
    /// stick speed: precision, recall, F1.
    pub stick_precision: Option<f64>,
    /// Recall.
    pub stick_recall: Option<f64>,
    /// F1.
    pub stick_f1: Option<f64>,
}

/// Streaming sums over the window (constant memory).
#[derive(Clone, Debug)]
struct Accumulator {
    stick_speed: f64,
    n: u64,
    table: f64,
    min: f64,
    max: f64,
    sum: f64,
    lag_min: f64,
    lag_max: f64,
    lag_sum: f64,
    lag_n: u64,
    stuck: u64,
    stick_phases: u64,
    bounces: u64,
    age: f64,
    err2: f64,
    err_n: u64,
    lag_err2: f64,
    lag_err_n: u64,
    tp: u64,
    predicted: u64,
    actual: u64,
    /// The recorded bit speed over the last lags, for the lagged score.
    truth: VecDeque<(f64, f64)>,
}

impl Accumulator {
    fn new(stick_speed: f64) -> Self {
        Accumulator {
            stick_speed,
            n: 0,
            table: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            sum: 0.0,
            lag_min: f64::INFINITY,
            lag_max: f64::NEG_INFINITY,
            lag_sum: 0.0,
            lag_n: 0,
            stuck: 0,
            stick_phases: 0,
            bounces: 0,
            age: 0.0,
            err2: 0.0,
            err_n: 0,
            lag_err2: 0.0,
            lag_err_n: 0,
            tp: 0,
            predicted: 0,
            actual: 0,
            truth: VecDeque::with_capacity(1024),
        }
    }

    fn remember_truth(&mut self, t: f64, v: f64) {
        if v.is_nan() {
            return;
        }
        self.truth.push_back((t, v));
        // The lagged estimate is at most a few seconds old: keep 10 s.
        while self.truth.front().is_some_and(|p| p.0 < t - 10.0) {
            self.truth.pop_front();
        }
    }

    fn truth_at(&self, t: f64) -> Option<f64> {
        let k = self.truth.partition_point(|p| p.0 < t);
        if k == 0 || k >= self.truth.len() {
            return None;
        }
        let (a, b) = (self.truth[k - 1], self.truth[k]);
        Some(a.1 + (t - a.0) / (b.0 - a.0) * (b.1 - a.1))
    }

    fn add(&mut self, row: &Row, events: &[Event]) {
        use crate::sim::columns::EventKind;
        let v = &row.values;
        let (est, truth) = (v[8], v[23]);
        self.n += 1;
        self.table += v[1];
        self.min = self.min.min(est);
        self.max = self.max.max(est);
        self.sum += est;
        if !v[17].is_nan() {
            self.lag_n += 1;
            self.lag_min = self.lag_min.min(v[17]);
            self.lag_max = self.lag_max.max(v[17]);
            self.lag_sum += v[17];
            if let Some(tv) = self.truth_at(v[0] - v[20]) {
                self.lag_err2 += (v[17] - tv).powi(2);
                self.lag_err_n += 1;
            }
        }
        self.stuck += (v[15] > 0.5) as u64;
        self.age = self.age.max(v[7]);
        for e in events {
            self.stick_phases += (e.kind == EventKind::StickDetectedLagged) as u64;
            self.bounces += (e.kind == EventKind::BounceDetectedLagged) as u64;
        }
        if !truth.is_nan() {
            self.err2 += (est - truth).powi(2);
            self.err_n += 1;
            let (said, was) = (v[15] > 0.5, truth.abs() < self.stick_speed);
            self.tp += (said && was) as u64;
            self.predicted += said as u64;
            self.actual += was as u64;
        }
    }

    fn estimates(&self) -> EstimatedMetrics {
        let n = self.n.max(1) as f64;
        let ssi = |min: f64, max: f64, mean: f64| (max - min) / (2.0 * mean.abs().max(1e-9));
        let mean = self.sum / n;
        let lag_mean = self.lag_sum / self.lag_n.max(1) as f64;
        EstimatedMetrics {
            updates: self.n,
            table_speed_mean_rad_s: self.table / n,
            bit_speed_min_rad_s: self.min,
            bit_speed_max_rad_s: self.max,
            bit_speed_mean_rad_s: mean,
            ssi: ssi(self.min, self.max, mean),
            ssi_lagged: if self.lag_n > 0 {
                ssi(self.lag_min, self.lag_max, lag_mean)
            } else {
                f64::NAN
            },
            stick_slip: self.stick_phases > 0,
            stuck_fraction: self.stuck as f64 / n,
            stick_phases_lagged: self.stick_phases,
            bounce_episodes_lagged: self.bounces,
            max_input_age_s: self.age,
        }
    }

    fn score(&self) -> Score {
        let omega = self.table / self.n.max(1) as f64;
        let rms = (self.err2 / self.err_n.max(1) as f64).sqrt();
        let lag_rms = if self.lag_err_n > 0 {
            (self.lag_err2 / self.lag_err_n as f64).sqrt()
        } else {
            f64::NAN
        };
        let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
        let (p, r) = (ratio(self.tp, self.predicted), ratio(self.tp, self.actual));
        let f1 = match (p, r) {
            (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
            (Some(_), Some(_)) => Some(0.0),
            _ => None,
        };
        Score {
            bit_speed_rms_rad_s: rms,
            bit_speed_rms_over_table_speed: rms / omega.abs().max(1e-9),
            bit_speed_lagged_rms_rad_s: lag_rms,
            bit_speed_lagged_rms_over_table_speed: lag_rms / omega.abs().max(1e-9),
            stick_precision: p,
            stick_recall: r,
            stick_f1: f1,
        }
    }
}
