//! Calibration: the values of chosen scenario fields that make the model, driven by a
//! record's inputs, reproduce the record's other channels (`drillsim calibrate`,
//! docs/recorded-data.md).
//!
//! The data flow: a [`Setup`] (the scenario, the record, the fields to fit with their
//! bounds, the channels to match) is prepared into a [`Problem`]: the scenario's drive
//! becomes a recorded drive imposing the record's table speed (or motor voltage) from the
//! window's start, and the matched channels are read once. [`Problem::residuals`] runs the
//! model at a point and compares it with the record; [`search::calibrate`] finds the point
//! (a global search, then a local refinement over growing windows) and
//! [`uncertainty`] says how well each value is determined by the data.

pub mod features;
pub mod search;
pub mod uncertainty;

use crate::drives::recorded::Imposes;
use crate::model::{Drillstring, Params};
use crate::record::{reader, Mapping, RecordChannel, Sample};
use crate::scenario::Scenario;
use crate::scenario::WobChannel;
use crate::sim::{Column, RunResult};
use std::path::PathBuf;

pub use search::{
    calibrate, AbandonedRefinement, Calibration, Objective, Options, Progress, ABANDON_FACTOR,
};

/// A field to fit, with its bounds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitField {
    /// The scenario field's dotted path (`rock.friction_mu0`).
    pub field: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl FitField {
    /// `FIELD:LO:HI` (the field may itself hold `:` nowhere; the bounds are read from the
    /// right).
    pub fn parse(text: &str) -> Result<FitField, CalibrateError> {
        let bad = |message: String| CalibrateError::Argument {
            flag: "--fit",
            value: text.into(),
            message,
        };
        let mut parts = text.rsplitn(3, ':');
        let (hi, lo, field) = match (parts.next(), parts.next(), parts.next()) {
            (Some(hi), Some(lo), Some(field)) => (hi, lo, field),
            _ => {
                return Err(bad(
                    "expected FIELD:LO:HI, e.g. rock.friction_mu0:0.02:0.2".into()
                ))
            }
        };
        let num = |v: &str, what: &str| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("the {what} bound `{v}` is not a finite number")))
        };
        let (lo, hi) = (num(lo, "lower")?, num(hi, "upper")?);
        if lo >= hi {
            return Err(bad(format!(
                "the lower bound {lo} must be below the upper bound {hi}"
            )));
        }
        Ok(FitField {
            field: field.trim().to_string(),
            lo,
            hi,
        })
    }
}

/// A channel of the record the model must reproduce, with its weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Match {
    /// The channel.
    pub channel: RecordChannel,
    /// Its weight in the misfit (> 0).
    pub weight: f64,
}

impl Match {
    /// `CHANNEL[:WEIGHT]`.
    pub fn parse(text: &str) -> Result<Match, CalibrateError> {
        let bad = |message: String| CalibrateError::Argument {
            flag: "--match",
            value: text.into(),
            message,
        };
        let (name, weight) = match text.split_once(':') {
            Some((n, w)) => (
                n.trim(),
                w.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|w| w.is_finite() && *w > 0.0 && *w <= 1e6)
                    .ok_or_else(|| bad(format!("the weight `{w}` must be a number in (0, 1e6]")))?,
            ),
            None => (text.trim(), 1.0),
        };
        let channel = RecordChannel::from_name(name).ok_or_else(|| {
            bad(format!(
                "`{name}` is not a channel; one of {}",
                RecordChannel::names()
            ))
        })?;
        Ok(Match { channel, weight })
    }
}

/// What a calibration is asked to do.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The scenario: the string, the well, the operation; its values of the fitted fields
    /// are the start.
    pub scenario: Scenario,
    /// The record (CSV).
    pub record: PathBuf,
    /// Its columns as channels (`CHANNEL=COLUMN:UNIT[:FILL]`); empty: drillsim's own.
    pub map: Vec<String>,
    /// The fields to fit.
    pub fit: Vec<FitField>,
    /// The channels to match.
    pub matches: Vec<Match>,
    /// The record times (s) of the window; the model starts at the first.
    pub window: (f64, f64),
    /// The recorded channel that drives the model.
    pub drive_from: Imposes,
    /// The recorded channel that sets the WOB over the window (`[operation.wob_record]`);
    /// None: the scenario's operation.
    pub wob_from: Option<WobChannel>,
    /// The moving average (s) taken of the driving channel ([`DEFAULT_SMOOTHING_S`]).
    pub smoothing_s: f64,
    /// Compare the stick-slip part of each matched channel by its features (mean, peak,
    /// trough, period) instead of sample by sample ([`features::Cycles`]).
    pub features: bool,
}

/// The moving average taken of the driving channel by default (s). A record's noise,
/// imposed on the model, is a torque noise that an unstable steady drilling amplifies:
/// on the Fig. 10 record (docs/recorded-data.md) the model at the true values misfits the
/// torque over 0–50 s by 5.4 kN·m RMS as recorded, 2.0 kN·m averaged over 0.2 s and
/// 0.59 kN·m over 1 s. A 1 s average passes the stick-slip's and the first torsional
/// mode's frequencies (0.07–0.13 Hz there) at 97 % or more; its first zero is at 1 Hz.
pub const DEFAULT_SMOOTHING_S: f64 = 1.0;

/// Failures of a calibration's setup or search.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrateError {
    /// A command-line or API argument.
    #[error("{flag} {value}: {message}")]
    Argument {
        /// The flag or argument.
        flag: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        message: String,
    },
    /// The record.
    #[error("{0}")]
    Record(#[from] reader::RecordError),
    /// The scenario, at the start or at a bound.
    #[error("{0}")]
    Scenario(String),
    /// The checkpoint file cannot be read or written.
    #[error("checkpoint '{}': {cause}", path.display())]
    CheckpointIo {
        /// The checkpoint file.
        path: std::path::PathBuf,
        /// The failure.
        cause: std::io::Error,
    },
    /// The checkpoint file is not a checkpoint this version reads.
    #[error("checkpoint '{}' cannot be read ({cause}): remove it to start afresh", path.display())]
    CheckpointUnreadable {
        /// The checkpoint file.
        path: std::path::PathBuf,
        /// What the reader found.
        cause: serde_json::Error,
    },
    /// The checkpoint belongs to another calibration.
    #[error("checkpoint '{}' is of another calibration (other scenario, record, fields, window or search options): start afresh (drillsim calibrate --fresh, or remove the file), or choose another output folder", path.display())]
    CheckpointOfAnother {
        /// The checkpoint file.
        path: std::path::PathBuf,
    },
    /// The progress callback stopped the search.
    #[error("stopped; the state is kept in the checkpoint, and the same command resumes")]
    Stopped,
}

/// A matched channel's samples over the window.
#[derive(Clone, Debug)]
pub struct Series {
    /// The channel.
    pub channel: RecordChannel,
    /// The model's column for it.
    pub column: Column,
    /// Simulation times (record time less the window's start), increasing.
    pub t: Vec<f64>,
    /// The record's values (SI).
    pub v: Vec<f64>,
    /// The normalisation: the record's standard deviation over the window (or a floor).
    pub scale: f64,
    /// The weight.
    pub weight: f64,
    /// With features: where the record's stick-slip begins (simulation time) and its
    /// levels; samples after it are compared by their features.
    pub cycles: Option<features::Cycles>,
}

/// A prepared calibration: the base scenario driven by the record, the matched series.
#[derive(Clone, Debug)]
pub struct Problem {
    base: Scenario,
    /// The fields fitted.
    pub fit: Vec<FitField>,
    /// The matched series.
    pub series: Vec<Series>,
    /// The window (record times, s).
    pub window: (f64, f64),
    /// The scenario's values of the fitted fields.
    pub start: Vec<f64>,
    /// What identifies the problem (for a checkpoint).
    pub fingerprint: u64,
    /// The times the stick-slip features are taken over (the string's).
    pub time_scale: features::TimeScale,
    /// The model's evaluations per simulated second at the start values over the whole
    /// window (`None` where that run fails): the measure of a run's budget.
    start_rate: std::sync::OnceLock<Option<f64>>,
}

/// A run may make this many times the model evaluations the start values make over the
/// same time, and is stopped as soon as it crawls at a pace that would spend more
/// ([`crate::solver::CRAWL_FACTOR`]): a parameter point where the model crawls (a bit
/// creeping along the stick band's edge at microsecond steps, say) counts as a failed run
/// instead of taking minutes. Thirty: a start without stick-slip makes a sixth of the
/// evaluations of the same model in stick-slip (the laboratory rig under ROS34PW2), a
/// crawl a hundred times and more (docs/recorded-data.md).
pub const RUN_BUDGET: f64 = 30.0;

/// The least budget of a run: a short window's start-up.
const RUN_BUDGET_FLOOR: f64 = 50_000.0;

/// The model's column for a record channel, if the model has one under the drive.
fn model_column(c: RecordChannel, drive: Imposes) -> Result<Column, String> {
    use RecordChannel as R;
    Ok(match c {
        R::TableSpeed => Column::TableSpeedRadS,
        R::Current | R::Voltage if drive != Imposes::Voltage => {
            return Err(format!(
                "{}: the model has no motor when the record's {} drives it; match surface_torque or table_speed, or drive the model by the voltage (--drive-from voltage)",
                c.name(),
                drive.name()
            ))
        }
        R::Current => Column::MotorCurrentA,
        R::Voltage => Column::MotorVoltageV,
        R::SurfaceTorque => Column::SurfaceTorqueNM,
        R::HookLoad => Column::HookLoadN,
        R::Wob => Column::WobN,
        R::Rop => Column::RopMS,
        R::BitSpeed => Column::BitSpeedRadS,
        R::BitAngle => Column::BitAngleRad,
        R::BlockSpeed | R::BlockPosition => {
            return Err(format!(
                "{}: the model's block follows the scenario's operation, it is not an output to match",
                c.name()
            ))
        }
    })
}

/// The smallest normalisation of a channel, relative to its mean level: a channel that is
/// constant over the window is compared at 0.1 % of its level.
const SCALE_FLOOR: f64 = 1e-3;

impl Problem {
    /// Reads the record's matched channels over the window and sets the scenario's drive
    /// to the record.
    pub fn new(setup: &Setup) -> Result<Problem, CalibrateError> {
        let arg = |flag: &'static str, value: String, message: String| CalibrateError::Argument {
            flag,
            value,
            message,
        };
        if setup.fit.is_empty() {
            return Err(arg(
                "--fit",
                String::new(),
                "give at least one FIELD:LO:HI".into(),
            ));
        }
        if setup.matches.is_empty() {
            return Err(arg(
                "--match",
                String::new(),
                "give at least one channel to match, e.g. --match surface_torque".into(),
            ));
        }
        let (a, b) = setup.window;
        if !(a.is_finite() && b.is_finite() && b > a) {
            return Err(arg(
                "--window",
                format!("{a}:{b}"),
                "needs a finite start and an end after it".into(),
            ));
        }
        if !(0.0..=crate::drives::recorded::MAX_SMOOTHING_S).contains(&setup.smoothing_s) {
            return Err(arg(
                "--smoothing",
                setup.smoothing_s.to_string(),
                format!(
                    "must lie in [0, {}] s",
                    crate::drives::recorded::MAX_SMOOTHING_S
                ),
            ));
        }
        for (k, f) in setup.fit.iter().enumerate() {
            if setup.fit[..k].iter().any(|g| g.field == f.field) {
                return Err(arg("--fit", f.field.clone(), "is given twice".into()));
            }
            if f.field.starts_with("operation.wob_record") {
                return Err(arg(
                    "--fit",
                    f.field.clone(),
                    "is the recorded WOB's: the record sets it in a calibration; fit the string's, the rock's or the rig's fields".into(),
                ));
            }
            if f.field == "drive" || f.field.starts_with("drive.") {
                return Err(arg(
                    "--fit",
                    f.field.clone(),
                    "is the drive's: the record drives the model in a calibration; fit the string's, the rock's or the rig's fields".into(),
                ));
            }
        }
        let mut seen = vec![];
        for m in &setup.matches {
            if seen.contains(&m.channel) {
                return Err(arg(
                    "--match",
                    m.channel.name().into(),
                    "is given twice".into(),
                ));
            }
            seen.push(m.channel);
            if m.channel == setup.drive_from.channel() {
                return Err(arg(
                    "--match",
                    m.channel.name().into(),
                    format!(
                        "drives the model (--drive-from {}): the model reproduces it by construction; match another channel",
                        m.channel.name()
                    ),
                ));
            }
            if setup.wob_from.map(|w| w.channel()) == Some(m.channel) {
                return Err(arg(
                    "--match",
                    m.channel.name().into(),
                    format!(
                        "sets the WOB (--wob-from {}): match another channel",
                        m.channel.name()
                    ),
                ));
            }
            model_column(m.channel, setup.drive_from)
                .map_err(|e| arg("--match", m.channel.name().into(), e))?;
        }
        let time_scale = time_scale(&setup.scenario);
        let series = read_series(setup, time_scale)?;
        let base = driven_scenario(setup)?;
        let start = setup
            .fit
            .iter()
            .map(|f| field_value(&base, &f.field))
            .collect::<Result<Vec<f64>, String>>()
            .map_err(CalibrateError::Scenario)?;
        for (f, x) in setup.fit.iter().zip(&start) {
            if !(f.lo..=f.hi).contains(x) {
                return Err(arg(
                    "--fit",
                    format!("{}:{}:{}", f.field, f.lo, f.hi),
                    format!(
                        "the scenario's value {x} (the start) lies outside the bounds; widen them or --set {}=VALUE inside",
                        f.field
                    ),
                ));
            }
        }
        let mut p = Problem {
            base,
            fit: setup.fit.clone(),
            series,
            window: setup.window,
            start,
            fingerprint: 0,
            time_scale,
            start_rate: std::sync::OnceLock::new(),
        };
        // Each bound must give a scenario the model takes, the others at their start.
        for (k, f) in setup.fit.iter().enumerate() {
            for bound in [f.lo, f.hi] {
                let mut x = p.start.clone();
                x[k] = bound;
                p.scenario_at(&x).map_err(|e| {
                    arg(
                        "--fit",
                        format!("{}:{}:{}", f.field, f.lo, f.hi),
                        format!("at {bound} the scenario is refused: {e}"),
                    )
                })?;
            }
        }
        p.fingerprint = crate::sweep::fnv1a(
            format!(
                "{}\n{:?}\n{:?}\n{:?}\n{:?}",
                p.base.to_toml(),
                p.fit,
                setup.matches,
                p.window,
                p.series.iter().map(|s| s.v.len()).collect::<Vec<_>>()
            )
            .as_bytes(),
        );
        Ok(p)
    }

    /// The number of fitted fields.
    pub fn dim(&self) -> usize {
        self.fit.len()
    }

    /// The window's length (s).
    pub fn duration(&self) -> f64 {
        self.window.1 - self.window.0
    }

    /// The scenario at the values `x` of the fitted fields (validated), driven by the
    /// record, simulating the whole window.
    pub fn scenario_at(&self, x: &[f64]) -> Result<Scenario, String> {
        let s = self.changed(x)?;
        crate::scenario::validate(&s).map_err(|e| crate::error_chain(&e))?;
        Ok(s)
    }

    /// The base scenario with the values `x`, not validated.
    fn changed(&self, x: &[f64]) -> Result<Scenario, String> {
        let mut s = self.base.clone();
        let values: Vec<(String, toml::Value)> = self
            .fit
            .iter()
            .zip(x)
            .map(|(f, v)| (f.field.clone(), toml::Value::Float(*v)))
            .collect();
        s.set_values(&values).map_err(|e| crate::error_chain(&e))?;
        // `set_values` goes through TOML, which drops the record's tables the recorded
        // drive and the recorded WOB read at the setup; no fitted field is theirs
        // (`Problem::new`), so the base's, tables and all, are the ones: the record is
        // read once, not at every run.
        s.drive = self.base.drive.clone();
        s.operation.wob_record = self.base.operation.wob_record.clone();
        Ok(s)
    }

    /// Runs the model at `x` for `until` seconds of the window (validated once, by
    /// `Params::new`).
    /// The run is stopped, as a failure, beyond its budget ([`Self::budget`]); the start
    /// values over the whole window, the budget's measure, never are.
    pub fn run(&self, x: &[f64], until: f64) -> Result<RunResult, String> {
        if self.is_start(x) && until >= self.duration() {
            return self.run_unbounded(x, until);
        }
        self.run_within(x, until, self.budget(until))
    }

    /// [`Self::run`] without a budget: for the points a search stands on, which it must
    /// evaluate however long that takes. The start values' run over the whole window is
    /// kept as the budget's measure.
    pub fn run_unbounded(&self, x: &[f64], until: f64) -> Result<RunResult, String> {
        let run = self.run_within(x, until, u64::MAX);
        if self.is_start(x) && until >= self.duration() {
            let _ = self
                .start_rate
                .set(run.as_ref().ok().map(|r| self.rate_of(r)));
        }
        run
    }

    fn is_start(&self, x: &[f64]) -> bool {
        x.len() == self.start.len()
            && x.iter()
                .zip(&self.start)
                .all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs())
    }

    /// The model evaluations a run over the first `until` seconds of the window may make:
    /// [`RUN_BUDGET`] times the start values' per second over that time (the start run
    /// once if no run has measured it yet), and at least 50 000.
    pub fn budget(&self, until: f64) -> u64 {
        let rate = self.start_rate.get_or_init(|| {
            // Not `run_unbounded`, which would set the cell being initialised.
            self.run_within(&self.start, self.duration(), u64::MAX)
                .ok()
                .map(|r| self.rate_of(&r))
        });
        match rate {
            Some(rate) => {
                let until = until.min(self.duration());
                (RUN_BUDGET * rate * until).max(RUN_BUDGET_FLOOR) as u64
            }
            None => u64::MAX,
        }
    }

    fn rate_of(&self, run: &RunResult) -> f64 {
        run.solver.rhs_evals as f64 / self.duration()
    }

    fn run_within(&self, x: &[f64], until: f64, budget: u64) -> Result<RunResult, String> {
        let mut s = self.changed(x)?;
        let until = until.min(self.duration());
        s.simulation.duration_s = until;
        s.simulation.metrics_window_s = s.simulation.metrics_window_s.min(until);
        let params = Params::new(s).map_err(|e| crate::error_chain(&e))?;
        let model = Drillstring::from_params(params).map_err(|e| crate::error_chain(&e))?;
        crate::sim::run_within(&model, budget, |_| {}).map_err(|e| crate::error_chain(&e))
    }

    /// The weighted, normalised residuals at `x` over the first `until` seconds of the
    /// window: for each matched channel c and sample i, √(w_c / (W n_c)) (model − record)
    /// / σ_c, so that their sum of squares is the misfit² — the weighted mean over the
    /// channels of the mean square error in units of the record's own variance.
    pub fn residuals(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String> {
        let run = self.run(x, until)?;
        Ok(self.residuals_of(&run, until))
    }

    /// The residuals of a run (as [`Self::residuals`]).
    pub fn residuals_of(&self, run: &RunResult, until: f64) -> Vec<f64> {
        let total: f64 = self.series.iter().map(|s| s.weight).sum();
        let mut out = vec![];
        for s in &self.series {
            let n = s.t.partition_point(|&t| t <= until);
            if n == 0 {
                continue;
            }
            let model = sample_rows(run, s.column, &s.t[..n]);
            let synchronous = match &s.cycles {
                Some(c) => s.t[..n].partition_point(|&t| t <= c.onset_s),
                None => n,
            };
            let f = (s.weight / (total * synchronous.max(1) as f64)).sqrt() / s.scale;
            out.extend(
                model[..synchronous]
                    .iter()
                    .zip(&s.v[..synchronous])
                    .map(|(m, v)| f * (m - v)),
            );
            if let Some(c) = &s.cycles {
                let g = (s.weight / total).sqrt();
                out.extend(
                    c.residuals(&s.t[..n], &s.v[..n], &model, s.scale)
                        .into_iter()
                        .map(|r| g * r),
                );
            }
        }
        out
    }

    /// The RMS difference (SI) of each matched channel over the window, and the model's
    /// values at the record's times.
    pub fn channel_fits(&self, run: &RunResult) -> Vec<(f64, Vec<f64>)> {
        self.series
            .iter()
            .map(|s| {
                let model = sample_rows(run, s.column, &s.t);
                let n = s.t.len().max(1) as f64;
                let sq: f64 = model.iter().zip(&s.v).map(|(m, v)| (m - v).powi(2)).sum();
                ((sq / n).sqrt(), model)
            })
            .collect()
    }
}

impl Objective for Problem {
    fn fields(&self) -> &[FitField] {
        &self.fit
    }
    fn start(&self) -> &[f64] {
        &self.start
    }
    fn duration(&self) -> f64 {
        Problem::duration(self)
    }
    fn fingerprint(&self) -> u64 {
        self.fingerprint
    }
    fn residuals(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String> {
        Problem::residuals(self, x, until)
    }
    fn residuals_unbounded(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String> {
        let run = self.run_unbounded(x, until)?;
        Ok(self.residuals_of(&run, until))
    }
}

/// The misfit of a residual vector: its Euclidean norm.
pub fn misfit(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A run's column at the times `t` (linear interpolation between the output rows, held at
/// the ends).
pub fn sample_rows(run: &RunResult, column: Column, t: &[f64]) -> Vec<f64> {
    let (tc, k) = (Column::TimeS.index(), column.index());
    let rows = &run.rows;
    let mut j = 0;
    t.iter()
        .map(|&x| {
            if rows.is_empty() {
                return f64::NAN;
            }
            while j + 1 < rows.len() && rows[j + 1][tc] <= x {
                j += 1;
            }
            if j + 1 >= rows.len() || x <= rows[j][tc] {
                return rows[j][k];
            }
            let (t0, t1) = (rows[j][tc], rows[j + 1][tc]);
            let f = (x - t0) / (t1 - t0);
            rows[j][k] + f * (rows[j + 1][k] - rows[j][k])
        })
        .collect()
}

/// A scenario field's number (`rock.friction_mu0`, `string.section[1].length_m`).
fn field_value(s: &Scenario, path: &str) -> Result<f64, String> {
    let root = toml::Value::try_from(s).map_err(|e| e.to_string())?;
    let mut node = &root;
    for key in path.split('.') {
        let (name, index) = match key.split_once('[') {
            Some((n, rest)) => (
                n,
                Some(
                    rest.trim_end_matches(']')
                        .parse::<usize>()
                        .map_err(|_| format!("{path}: `{key}` has a bad index"))?,
                ),
            ),
            None => (key, None),
        };
        node = node
            .get(name)
            .ok_or_else(|| format!("{path}: the scenario has no field `{name}` here"))?;
        if let Some(i) = index {
            node = node
                .get(i)
                .ok_or_else(|| format!("{path}: `{name}` has no entry {i}"))?;
        }
    }
    node.as_float()
        .or(node.as_integer().map(|i| i as f64))
        .ok_or_else(|| {
            format!("{path}: not a number field (it is {node}); only numbers can be fitted")
        })
}

/// The scenario with its drive replaced by the record's, from the window's start, the
/// observer off, the run starting at the recorded speed.
fn driven_scenario(setup: &Setup) -> Result<Scenario, CalibrateError> {
    let mut s = setup.scenario.clone();
    let mut drive = toml::map::Map::new();
    drive.insert("kind".into(), toml::Value::String("recorded".into()));
    drive.insert(
        "record".into(),
        toml::Value::String(setup.record.display().to_string()),
    );
    drive.insert(
        "map".into(),
        toml::Value::Array(
            setup
                .map
                .iter()
                .map(|m| toml::Value::String(m.clone()))
                .collect(),
        ),
    );
    drive.insert(
        "imposes".into(),
        toml::Value::String(setup.drive_from.name().into()),
    );
    drive.insert("start_s".into(), toml::Value::Float(setup.window.0));
    if setup.smoothing_s > 0.0 {
        drive.insert("smoothing_s".into(), toml::Value::Float(setup.smoothing_s));
    }
    let scenario_error =
        |e: &dyn std::error::Error| CalibrateError::Scenario(crate::error_chain(e));
    s.set_values(&[
        ("drive".into(), toml::Value::Table(drive)),
        ("observer.enabled".into(), toml::Value::Boolean(false)),
    ])
    .map_err(|e| scenario_error(&e))?;
    s.schedule.retain(|e| e.drive.is_none());
    if let Some(channel) = setup.wob_from {
        // The record's WOB from the window's start, smoothed as the driving channel; the run
        // starts from steady drilling at the recorded WOB there.
        let mut w = crate::scenario::WobRecord::default();
        w.record = setup.record.display().to_string();
        w.map = setup.map.clone();
        w.channel = channel;
        w.start_s = Some(setup.window.0);
        w.smoothing_s = (setup.smoothing_s > 0.0).then_some(setup.smoothing_s);
        // Read over the whole window once: the table is kept with the section, and every
        // evaluation's copy of the scenario reuses it.
        let table = w
            .table(Some((0.0, setup.window.1 - setup.window.0)))
            .map_err(|e| {
                CalibrateError::Scenario(format!(
                    "--wob-from {}: {}",
                    channel.channel().name(),
                    e.rule
                ))
            })?;
        if channel == WobChannel::Wob {
            let mut i = 0;
            s.operation.wob_n = crate::record::table::interpolate(&table.t, &table.v, 0.0, &mut i);
        }
        s.operation.wob_record = Some(w);
        s.autodriller.enabled = false;
        s.schedule
            .retain(|e| e.wob_n.is_none() && e.hook.is_none() && e.hook_speed_m_s.is_none());
    }
    let crate::scenario::DriveSpec::Recorded(recorded) = &s.drive else {
        unreachable!("the drive was just set to recorded")
    };
    let table = recorded
        .table(None)
        .map_err(|e| CalibrateError::Scenario(format!("drive.{}: {}", e.field, e.rule)))?;
    let mut i = 0;
    let at_start = crate::drives::recorded::interpolate(&table.t, &table.v, 0.0, &mut i);
    // A recorded torque starts from steady drilling at the record's table speed, where
    // the record has it.
    let at_start = match setup.drive_from {
        Imposes::SurfaceTorque => record_table_speed_at_start(setup).unwrap_or(f64::NAN),
        _ => at_start,
    };
    if setup.drive_from != Imposes::Voltage && at_start.is_finite() {
        // Steady drilling at the recorded speed, or at rest where the table is.
        use crate::scenario::InitialKind;
        if at_start.abs() < 1e-3 && s.initial.state == InitialKind::Steady {
            s.initial.state = InitialKind::Static;
        } else if s.initial.state == InitialKind::Steady {
            s.operation.rotary_speed_rad_s = at_start;
        }
    }
    s.simulation.duration_s = setup.window.1 - setup.window.0;
    s.simulation.metrics_window_s = s.simulation.metrics_window_s.min(s.simulation.duration_s);
    crate::scenario::validate(&s).map_err(|e| scenario_error(&e))?;
    Ok(s)
}

/// The record's table speed at the window's start (smoothed as the driving channel is),
/// if the record has it.
fn record_table_speed_at_start(setup: &Setup) -> Option<f64> {
    let src = crate::record::table::Source {
        record: setup.record.to_str()?,
        map: &setup.map,
        start_s: Some(setup.window.0),
        smoothing_s: (setup.smoothing_s > 0.0).then_some(setup.smoothing_s),
    }
    .read(
        &crate::record::table::Need {
            channel: RecordChannel::TableSpeed,
            by: "the start",
            example: "table_speed=TopRPM:rpm",
        },
        Some((0.0, 0.0)),
    )
    .ok()?;
    let mut i = 0;
    Some(crate::record::table::interpolate(
        &src.t, &src.v, 0.0, &mut i,
    ))
}

/// A record's first and last time (s, from its time origin): the default window.
pub fn record_span(record: &std::path::Path, map: &[String]) -> Result<(f64, f64), CalibrateError> {
    let mapping = Mapping::parse(map).map_err(|e| CalibrateError::Argument {
        flag: "--map",
        value: e.entry.clone(),
        message: e.message.clone(),
    })?;
    let mut r = crate::record::open_any(record, &mapping)?;
    let mut s = Sample::empty(0.0);
    let (mut first, mut last) = (f64::NAN, f64::NAN);
    while r.next_sample(&mut s)? {
        if first.is_nan() {
            first = s.t;
        }
        last = s.t;
    }
    if last.is_nan() || last <= first {
        return Err(CalibrateError::Argument {
            flag: "--record",
            value: record.display().to_string(),
            message: "fewer than two samples".into(),
        });
    }
    Ok((first, last))
}

/// Times and values of one channel.
pub type Trace = (Vec<f64>, Vec<f64>);

/// One channel of a record over the window (simulation times, SI values), or None if the
/// record does not have it: a downhole channel to score the calibrated model by.
pub fn record_channel(
    setup: &Setup,
    channel: RecordChannel,
) -> Result<Option<Trace>, CalibrateError> {
    let one = Setup {
        matches: vec![Match {
            channel,
            weight: 1.0,
        }],
        ..setup.clone()
    };
    match read_series(&one, features::TimeScale::FIELD) {
        Ok(mut s) => {
            let s = s.remove(0);
            Ok(Some((s.t, s.v)))
        }
        Err(CalibrateError::Argument {
            flag: "--match", ..
        }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The matched channels over the window, from the record.
/// The stick-slip features' times for the scenario's string, from its first torsional
/// period (the field constants where the modes cannot be taken).
pub fn time_scale(s: &Scenario) -> features::TimeScale {
    let t1 = crate::analysis::modes::modes(s)
        .ok()
        .and_then(|m| m.torsional.omega_rad_s.first().copied())
        .map_or(f64::NAN, |w| 2.0 * std::f64::consts::PI / w);
    features::TimeScale::of_period(t1)
}

fn read_series(setup: &Setup, scale: features::TimeScale) -> Result<Vec<Series>, CalibrateError> {
    let mapping = Mapping::parse(&setup.map).map_err(|e| CalibrateError::Argument {
        flag: "--map",
        value: e.entry.clone(),
        message: e.message.clone(),
    })?;
    let mut r = crate::record::open_any(&setup.record, &mapping)?;
    let file = setup.record.display();
    for m in &setup.matches {
        if r.mapping().get(m.channel).is_none() {
            return Err(CalibrateError::Argument {
                flag: "--match",
                value: m.channel.name().into(),
                message: format!(
                    "{file}: the record has no {} column{}",
                    m.channel.name(),
                    if setup.map.is_empty() {
                        format!(
                            " (`{}` among drillsim's own; map another with --map {}=COLUMN:UNIT)",
                            crate::record::own_column(m.channel),
                            m.channel.name()
                        )
                    } else {
                        format!(": add --map {}=COLUMN:UNIT", m.channel.name())
                    }
                ),
            });
        }
    }
    let (a, b) = setup.window;
    let mut series: Vec<Series> = setup
        .matches
        .iter()
        .map(|m| {
            Ok(Series {
                channel: m.channel,
                column: model_column(m.channel, setup.drive_from).map_err(|message| {
                    CalibrateError::Argument {
                        flag: "--match",
                        value: m.channel.name().into(),
                        message,
                    }
                })?,
                t: vec![],
                v: vec![],
                scale: 1.0,
                weight: m.weight,
                cycles: None,
            })
        })
        .collect::<Result<_, CalibrateError>>()?;
    let mut sample = Sample::empty(0.0);
    let mut last_t = f64::NEG_INFINITY;
    while r.next_sample(&mut sample)? {
        last_t = sample.t;
        if sample.t < a {
            continue;
        }
        if sample.t > b {
            break;
        }
        for s in &mut series {
            let v = sample.get(s.channel);
            if v.is_finite() {
                s.t.push(sample.t - a);
                s.v.push(v);
            }
        }
    }
    if last_t < b {
        return Err(CalibrateError::Argument {
            flag: "--window",
            value: format!("{a}:{b}"),
            message: format!(
                "{file} ends at {last_t} s, before the window's end: shorten the window"
            ),
        });
    }
    for s in &mut series {
        if s.v.len() < 2 {
            return Err(CalibrateError::Argument {
                flag: "--match",
                value: s.channel.name().into(),
                message: format!(
                    "{file}: {} valid sample{} of {} in the window {a}:{b} s; at least two are needed",
                    s.v.len(),
                    if s.v.len() == 1 { "" } else { "s" },
                    s.channel.name()
                ),
            });
        }
        let n = s.v.len() as f64;
        let mean = s.v.iter().sum::<f64>() / n;
        let sd = (s.v.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        s.scale = sd.max(SCALE_FLOOR * mean.abs()).max(f64::MIN_POSITIVE);
        if setup.features {
            s.cycles = features::Cycles::of_record(&s.t, &s.v, scale);
        }
    }
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_and_match_arguments_are_read_and_refused_by_name() {
        let f = FitField::parse("rock.friction_mu0:0.02:0.2").unwrap();
        assert_eq!(
            (f.field.as_str(), f.lo, f.hi),
            ("rock.friction_mu0", 0.02, 0.2)
        );
        for bad in ["rock.friction_mu0", "x:1", "x:a:2", "x:2:1", "x:1:inf"] {
            let e = FitField::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with("--fit "), "{e}");
        }
        let m = Match::parse("surface_torque:2").unwrap();
        assert_eq!((m.channel, m.weight), (RecordChannel::SurfaceTorque, 2.0));
        assert_eq!(Match::parse("hook_load").unwrap().weight, 1.0);
        for bad in ["torque", "hook_load:0", "hook_load:-1", "hook_load:x"] {
            assert!(Match::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn field_values_are_read_from_the_scenario() {
        let s = Scenario::default();
        assert_eq!(
            field_value(&s, "rock.friction_mu0").unwrap(),
            s.rock.friction_mu0
        );
        assert!(field_value(&s, "rock.nothing").is_err());
        assert!(field_value(&s, "rock.law")
            .unwrap_err()
            .contains("not a number"));
    }
}
