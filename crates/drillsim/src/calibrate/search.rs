//! The search: differential evolution over the bounds on the first window, then
//! Levenberg–Marquardt over windows that double up to the whole one.
//!
//! Why these two. The misfit of a stick-slipping string against a record is smooth near
//! the answer but rugged far from it: a stiffness 50 % off shifts the torsional period by
//! 20 %, so over a 60 s window the model's cycles fall between the record's and the
//! misfit has a minimum at every whole period of shift. Over the first window (about one
//! torsional period) it has one basin, which a population search of a few dozen runs
//! finds without gradients or a good start (differential evolution: robust to the few
//! runs that fail, and its generations run in parallel). Each doubling of the window then
//! keeps the answer within the basin of the next, where a Gauss–Newton method converges
//! in a few steps and its Jacobian is what the uncertainty needs. Both are a few dozen
//! lines; no maintained crate offers bounded LM with batched parallel residuals and a
//! resumable state, so they are written here.
//!
//! Parameters are searched in u = (x − lo)/(hi − lo) ∈ [0, 1]. Every step is
//! deterministic (the population's random numbers are seeded per generation), so a run
//! resumed from its checkpoint gives the same answer as one never stopped.

use super::uncertainty::{self, Uncertainty};
use super::{misfit, CalibrateError, FitField};
use crate::sweep::sample::{latin_hypercube, SplitMix64};
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What the search fits: residuals of the fields' values over the first `until` seconds
/// of a window. [`super::Problem`] is the calibration's (model runs driven by a record);
/// a closed-form one tests the search itself.
pub trait Objective: Sync {
    /// The fitted fields and their bounds.
    fn fields(&self) -> &[FitField];
    /// The start values, in the fields' order.
    fn start(&self) -> &[f64];
    /// The whole window's length (s).
    fn duration(&self) -> f64;
    /// What identifies this objective in a checkpoint.
    fn fingerprint(&self) -> u64;
    /// The residuals at `x` over the first `until` seconds (their sum of squares is the
    /// misfit²).
    fn residuals(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String>;
    /// [`residuals`](Self::residuals) without the run budget a model's runs have: the
    /// search's own point, which a budget must not fail.
    fn residuals_unbounded(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String> {
        self.residuals(x, until)
    }
}

/// How the search runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Parallel model runs.
    pub jobs: usize,
    /// Runs of the global search (0: none, start from the scenario's values).
    pub global_evaluations: usize,
    /// Windows of the local refinement: the last is the whole window, each one before it
    /// half the next.
    pub stages: usize,
    /// Levenberg–Marquardt iterations per window at most.
    pub max_iterations: usize,
    /// Refinements from different starts: the global search's best members that lie
    /// apart. Their ends, compared, show a value the data do not fix.
    pub starts: usize,
    /// Walks along a flat valley at most: where the valley probe finds a point that fits
    /// better than the best refinement's end, the refinement goes on from there (0: the
    /// probe only reports it).
    pub walks: usize,
    /// The global search's seed.
    pub seed: u64,
    /// Where the state is kept after every generation and iteration (resumable).
    pub checkpoint: Option<PathBuf>,
}

impl Options {
    /// Refuses a budget that could not end in a working day, naming the flag.
    pub fn check(&self) -> Result<(), CalibrateError> {
        let options = self;
        // Budgets that could not end in a working day are refused before any run.
        for (flag, value, lo, hi) in [
            ("--stages", options.stages, 1, MAX_STAGES),
            ("--jobs", options.jobs, 1, 1024),
            (
                "--global",
                options.global_evaluations,
                0,
                MAX_GLOBAL_EVALUATIONS,
            ),
            ("--iterations", options.max_iterations, 1, MAX_ITERATIONS),
            ("--starts", options.starts, 1, MAX_STARTS),
            ("--walks", options.walks, 0, MAX_WALKS),
        ] {
            if !(lo..=hi).contains(&value) {
                return Err(CalibrateError::Argument {
                    flag,
                    value: value.to_string(),
                    message: format!("must lie in [{lo}, {hi}]"),
                });
            }
        }
        Ok(())
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            global_evaluations: 48,
            stages: 4,
            max_iterations: 16,
            starts: 3,
            walks: 3,
            seed: 1,
            checkpoint: None,
        }
    }
}

/// Where the search is, for a progress display.
#[derive(Clone, Debug)]
pub struct Progress {
    /// `start`, `global`, `local` or `walk`.
    pub phase: &'static str,
    /// The local window (0-based) and their number.
    pub stage: usize,
    /// The number of windows.
    pub stages: usize,
    /// The window's end (s from its start).
    pub window_s: f64,
    /// Model runs so far.
    pub evaluations: u64,
    /// The best misfit on the current window.
    pub misfit: f64,
}

/// One window of the refinement, as it ended.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StageReport {
    /// The window's end (s from its start).
    pub window_s: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// The misfit at its start and end.
    pub misfit_start: f64,
    /// The misfit at its end.
    pub misfit_end: f64,
}

/// A fitted field.
#[derive(Clone, Debug, Serialize)]
pub struct Fitted {
    /// The field's path.
    pub field: String,
    /// The start (the scenario's value).
    pub start: f64,
    /// The bounds.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// The fitted value; absent where the matched channels do not determine it.
    pub value: Option<f64>,
    /// The value the search ended at (the calibrated scenario's), determined or not.
    pub best_fit: f64,
    /// One standard deviation, from the local Jacobian.
    pub std: Option<f64>,
    /// `std` relative to the value.
    pub relative_std: Option<f64>,
    /// Whether the value lies on a bound.
    pub at_bound: bool,
    /// Why a value is not determined, or empty.
    pub note: String,
}

/// A calibration's result.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// The fields.
    pub fields: Vec<Fitted>,
    /// Their correlations from the local covariance (None where undetermined).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// The combinations of fields the data do not determine, in words.
    pub unidentified: Vec<String>,
    /// The misfit over the whole window at the start and at the end (normalised RMS: 1
    /// is the record's own standard deviation).
    pub misfit_start: f64,
    /// The misfit at the end.
    pub misfit_final: f64,
    /// The global search's best misfit on its window, and its runs.
    pub global_misfit: Option<f64>,
    /// Model runs.
    pub evaluations: u64,
    /// Runs that failed (a bound the model refuses, a blow-up): counted as infinitely bad.
    pub failed_evaluations: u64,
    /// The best refinement's windows.
    pub stages: Vec<StageReport>,
    /// Every refinement's end, the best first.
    pub refinements: Vec<Refinement>,
    /// The refinements left on the way, each at a window it fitted far worse than the
    /// best one.
    pub abandoned: Vec<AbandonedRefinement>,
    /// The fitted values in the order of the fields.
    pub values: Vec<f64>,
    /// Walks taken along a flat valley from the best refinement's end.
    pub walks: usize,
    /// No refinement's end fitted the whole window better than the start values: the
    /// answer is the start's (or a walk from it).
    pub kept_start: bool,
}

impl Calibration {
    /// `s` with the fitted values (each field's `best_fit`): the calibrated scenario,
    /// its own drive kept.
    pub fn apply(
        &self,
        s: &crate::scenario::Scenario,
    ) -> Result<crate::scenario::Scenario, crate::scenario::ScenarioError> {
        let values: Vec<(String, toml::Value)> = self
            .fields
            .iter()
            .map(|f| (f.field.clone(), toml::Value::Float(f.best_fit)))
            .collect();
        let mut out = s.clone();
        out.set_values(&values)?;
        Ok(out)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Population {
    generation: usize,
    members: Vec<Vec<f64>>,
    #[serde(with = "non_finite_as_null::vec")]
    misfits: Vec<f64>,
}

/// A failed run's misfit is infinite, which JSON cannot hold: written as null, read back as
/// infinity (serde_json writes null for it and refuses null for a number).
mod non_finite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    fn wrap(v: f64) -> Option<f64> {
        v.is_finite().then_some(v)
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        wrap(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }

    pub mod vec {
        use serde::{Deserialize, Deserializer, Serialize, Serializer};

        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            let w: Vec<Option<f64>> = v.iter().map(|&x| super::wrap(x)).collect();
            w.serialize(s)
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            let w = Vec::<Option<f64>>::deserialize(d)?;
            Ok(w.into_iter().map(|x| x.unwrap_or(f64::INFINITY)).collect())
        }
    }
}

/// The whole state between two steps: what the checkpoint holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct State {
    fingerprint: String,
    options: String,
    evaluations: u64,
    failed: u64,
    misfit_start: Option<f64>,
    population: Option<Population>,
    global_done: bool,
    global_misfit: Option<f64>,
    u: Vec<f64>,
    stage: usize,
    iteration: usize,
    lambda: f64,
    /// The misfit at `u` on the current stage's window (None: to evaluate).
    misfit: Option<f64>,
    stage_misfit_start: Option<f64>,
    stages: Vec<StageReport>,
    /// The refinements that ended.
    ends: Vec<End>,
    done: bool,
    /// Walks along a valley taken so far.
    #[serde(default)]
    walks: usize,
    /// The end (index into `ends`) the refinement now running continues: a walk.
    #[serde(default)]
    walking: Option<usize>,
    /// Where the refinement now running started (u).
    #[serde(default)]
    running_start: Vec<f64>,
    /// Refinements still to run on the current window, the next first.
    #[serde(default)]
    pending: Vec<Parked>,
    /// Refinements that ended the current window, waiting for the next.
    #[serde(default)]
    parked: Vec<Parked>,
    /// Refinements left at a window they fitted far worse than the best one.
    #[serde(default)]
    abandoned: Vec<Abandoned>,
}

/// A refinement between two windows.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Parked {
    start: Vec<f64>,
    u: Vec<f64>,
    stages: Vec<StageReport>,
}

/// A refinement left at the start of a window (in u).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Abandoned {
    start: Vec<f64>,
    u: Vec<f64>,
    window_s: f64,
    #[serde(with = "non_finite_as_null")]
    misfit: f64,
    best_misfit: f64,
}

/// Where one refinement ended.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct End {
    start: Vec<f64>,
    u: Vec<f64>,
    misfit: f64,
    stages: Vec<StageReport>,
    /// The start values kept: they fitted better than every refinement's end.
    #[serde(default)]
    from_start: bool,
}

/// A refinement left at the start of a window, in the fields' units: on that window it
/// fitted more than [`ABANDON_FACTOR`] times worse than the best refinement there.
#[derive(Clone, Debug, Serialize)]
pub struct AbandonedRefinement {
    /// Where it started.
    pub start: Vec<f64>,
    /// Where it was left.
    pub values: Vec<f64>,
    /// The window (s from its start) it was left at.
    pub window_s: f64,
    /// Its misfit on that window.
    pub misfit: f64,
    /// The best refinement's misfit there.
    pub best_misfit: f64,
}

/// One refinement's end, in the fields' units.
#[derive(Clone, Debug, Serialize)]
pub struct Refinement {
    /// Where it started.
    pub start: Vec<f64>,
    /// Where it ended.
    pub values: Vec<f64>,
    /// Its misfit over the whole window.
    pub misfit: f64,
}

/// The residuals at a point and the Jacobian's columns there.
type Jacobian = (Vec<f64>, Vec<Vec<f64>>);

/// The largest budgets taken: windows of the refinement (the first 1/2¹⁵ of the whole),
/// runs of the global search, iterations per window, refinements.
pub const MAX_STAGES: usize = 16;
/// See [`MAX_STAGES`].
pub const MAX_GLOBAL_EVALUATIONS: usize = 100_000;
/// See [`MAX_STAGES`].
pub const MAX_ITERATIONS: usize = 1000;
/// See [`MAX_STAGES`].
pub const MAX_STARTS: usize = 50;
/// See [`MAX_STAGES`]: walks along a valley.
pub const MAX_WALKS: usize = 20;

/// A valley probe leads a walk when it fits better than the end by more than this fraction
/// of the misfit (less is the misfit's fine roughness, not a valley).
const WALK_GAIN: f64 = 1e-3;

/// The Levenberg–Marquardt dampings of the walk's Gauss–Newton steps on the wide Jacobian.
const WALK_DAMPINGS: [f64; 3] = [1e-3, 1e-2, 1e-1];

/// Dampings tried at once in each Levenberg–Marquardt round.
const LAMBDA_CANDIDATES: usize = 2;

/// At the start of each window after the first, a refinement whose misfit there exceeds
/// the best refinement's by this factor is left: the doubled window put it into another
/// basin. On the J well's record the three start the whole window at 0.064, 0.68 and 4.3
/// and, refined to their ends, end at 0.045, 0.67 and 1.5: the best gains 1.4 times, the
/// others end 15 and 34 times worse than it. A judgement, not a bound: a refinement left
/// could have ended better only by gaining over four times more than the best one.
pub const ABANDON_FACTOR: f64 = 4.0;

/// Refinements start at least this far apart (in u, in some coordinate).
const START_SEPARATION: f64 = 0.15;
/// Refinements whose misfits lie within this fraction of the best one's fit as well.
pub const EQUAL_MISFIT: f64 = 0.1;
/// A field on which refinements that fit as well disagree by more than this fraction of
/// its value is not determined by the data.
pub const END_SPREAD: f64 = 0.05;

/// The relative change of each value by which the uncertainty's Jacobian is taken.
pub const UNCERTAINTY_STEP: f64 = 0.05;

/// The finite-difference step in u.
const FD_STEP: f64 = 1e-3;
/// The Levenberg–Marquardt damping at the start of each window.
const LAMBDA_START: f64 = 1e-2;
/// A window's refinement ends when an accepted step improves the misfit by less than
/// this fraction.
const RELATIVE_IMPROVEMENT: f64 = 1e-4;

struct Searcher<'a> {
    problem: &'a dyn Objective,
    options: &'a Options,
    state: State,
    progress: &'a mut dyn FnMut(&Progress) -> bool,
    /// The last accepted point's residuals (u, window, r): the next Jacobian's centre.
    last: Option<(Vec<f64>, f64, Vec<f64>)>,
    /// The residuals of the refinements waiting on the current window at their points,
    /// run together when the window began: their first Jacobians' centres.
    known: Vec<(Vec<f64>, f64, Vec<f64>)>,
}

/// Runs the calibration; `progress` is told after each batch of runs and stops the
/// search (its state kept in the checkpoint) by answering false.
pub fn calibrate(
    problem: &dyn Objective,
    options: &Options,
    progress: &mut dyn FnMut(&Progress) -> bool,
) -> Result<Calibration, CalibrateError> {
    // Without walks the key has no walks part, as before walks existed.
    let walks_key = match options.walks {
        0 => String::new(),
        n => format!("/w{n}"),
    };
    // `/ww`: the refinements go window by window together (a checkpoint of the earlier
    // one-refinement-after-another search is another search's).
    let options_key = format!(
        "{}/{}/{}/{}/{}{walks_key}/ww",
        options.global_evaluations,
        options.stages,
        options.max_iterations,
        options.seed,
        options.starts
    );
    let fingerprint = format!("{:016x}", problem.fingerprint());
    let u0 = start_in_u(problem);
    let fresh = State {
        fingerprint: fingerprint.clone(),
        options: options_key.clone(),
        evaluations: 0,
        failed: 0,
        misfit_start: None,
        population: None,
        global_done: options.global_evaluations == 0,
        global_misfit: None,
        u: u0.clone(),
        stage: 0,
        iteration: 0,
        lambda: LAMBDA_START,
        misfit: None,
        stage_misfit_start: None,
        stages: vec![],
        ends: vec![],
        done: false,
        walks: 0,
        walking: None,
        running_start: u0.clone(),
        pending: vec![],
        parked: vec![],
        abandoned: vec![],
    };
    let state = match &options.checkpoint {
        Some(path) if path.exists() => {
            let text =
                std::fs::read_to_string(path).map_err(|cause| CalibrateError::CheckpointIo {
                    path: path.clone(),
                    cause,
                })?;
            let s: State = serde_json::from_str(&text).map_err(|cause| {
                CalibrateError::CheckpointUnreadable {
                    path: path.clone(),
                    cause,
                }
            })?;
            if s.fingerprint != fingerprint || s.options != options_key {
                return Err(CalibrateError::CheckpointOfAnother { path: path.clone() });
            }
            s
        }
        _ => fresh,
    };
    options.check()?;
    let mut s = Searcher {
        problem,
        options,
        state,
        progress,
        last: None,
        known: vec![],
    };
    s.run()
}

impl Searcher<'_> {
    /// The start values in u.
    fn start_u(&self) -> Vec<f64> {
        start_in_u(self.problem)
    }

    fn x_of(&self, u: &[f64]) -> Vec<f64> {
        self.problem
            .fields()
            .iter()
            .zip(u)
            .map(|(f, u)| f.lo + u.clamp(0.0, 1.0) * (f.hi - f.lo))
            .collect()
    }

    fn window(&self, stage: usize) -> f64 {
        let k = self.options.stages - 1 - stage.min(self.options.stages - 1);
        self.problem.duration() / (1u64 << k.min(30)) as f64
    }

    /// The residuals at each point, `jobs` runs at a time.
    fn batch(&mut self, us: &[Vec<f64>], until: f64) -> Vec<Option<Vec<f64>>> {
        let xs: Vec<Vec<f64>> = us.iter().map(|u| self.x_of(u)).collect();
        let next = AtomicUsize::new(0);
        let problem = self.problem;
        let mut out: Vec<Option<Vec<f64>>> = vec![None; xs.len()];
        let jobs = self.options.jobs.min(xs.len()).max(1);
        let results: Vec<Vec<(usize, Option<Vec<f64>>)>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..jobs)
                .map(|_| {
                    scope.spawn(|| {
                        let mut mine = vec![];
                        loop {
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            if k >= xs.len() {
                                break;
                            }
                            mine.push((k, problem.residuals(&xs[k], until).ok()));
                        }
                        mine
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a calibration worker panicked"))
                .collect()
        });
        for (k, r) in results.into_iter().flatten() {
            out[k] = r;
        }
        self.state.evaluations += us.len() as u64;
        self.state.failed += out.iter().filter(|r| r.is_none()).count() as u64;
        out
    }

    fn save(&self) -> Result<(), CalibrateError> {
        let Some(path) = &self.options.checkpoint else {
            return Ok(());
        };
        let text = serde_json::to_string(&self.state).expect("state serialises");
        let tmp = path.with_extension("json.partial");
        let io = |cause| CalibrateError::CheckpointIo {
            path: path.clone(),
            cause,
        };
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    fn tell(&mut self, phase: &'static str, misfit: f64) -> Result<(), CalibrateError> {
        self.save()?;
        let p = Progress {
            phase,
            stage: self.state.stage,
            stages: self.options.stages,
            window_s: self.window(self.state.stage),
            evaluations: self.state.evaluations,
            misfit,
        };
        if (self.progress)(&p) {
            Ok(())
        } else {
            Err(CalibrateError::Stopped)
        }
    }

    fn run(&mut self) -> Result<Calibration, CalibrateError> {
        let full = self.problem.duration();
        if self.state.misfit_start.is_none() {
            // The start is a point the search stands on: evaluated without a run budget.
            let r = self
                .problem
                .residuals_unbounded(self.problem.start(), full)
                .map_err(|e| {
                    CalibrateError::Scenario(format!("the model fails at the start values: {e}"))
                })?;
            self.state.evaluations += 1;
            self.state.misfit_start = Some(misfit(&r));
            self.tell("start", misfit(&r))?;
        }
        if !self.state.global_done {
            self.global()?;
        }
        loop {
            while !self.state.done {
                self.local_step()?;
            }
            if let Some(c) = self.finish()? {
                return Ok(c);
            }
        }
    }

    /// Differential evolution (rand/1/bin, F 0.7, CR 0.9) on the first window; the start
    /// point is a member of the first generation, so the search never ends worse than it.
    fn global(&mut self) -> Result<(), CalibrateError> {
        let p = self.problem.fields().len();
        let size = (4 * p)
            .clamp(8, 40)
            .min(self.options.global_evaluations.max(2));
        let generations = (self.options.global_evaluations / size).max(1);
        let until = self.window(0);
        let fitness = |r: &Option<Vec<f64>>| r.as_ref().map_or(f64::INFINITY, |r| misfit(r));
        if self.state.population.is_none() {
            let mut rng = SplitMix64::new(self.options.seed);
            let columns: Vec<Vec<f64>> = (0..p)
                .map(|_| latin_hypercube(size - 1, &mut rng))
                .collect();
            let mut members = vec![self.state.u.clone()];
            members.extend((0..size - 1).map(|i| columns.iter().map(|c| c[i]).collect()));
            let misfits = self.batch(&members, until).iter().map(fitness).collect();
            self.state.population = Some(Population {
                generation: 1,
                members,
                misfits,
            });
            let best = self.best_member().1;
            self.tell("global", best)?;
        }
        while self.state.population.as_ref().expect("set").generation < generations {
            let pop = self.state.population.clone().expect("set");
            let mut rng = SplitMix64::new(
                self.options.seed ^ (pop.generation as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
            );
            let trials: Vec<Vec<f64>> = (0..size)
                .map(|i| {
                    let pick = |rng: &mut SplitMix64, not: &[usize]| loop {
                        let k = rng.below(size);
                        if !not.contains(&k) {
                            break k;
                        }
                    };
                    let a = pick(&mut rng, &[i]);
                    let b = pick(&mut rng, &[i, a]);
                    let c = pick(&mut rng, &[i, a, b]);
                    let forced = rng.below(p);
                    (0..p)
                        .map(|j| {
                            if j == forced || rng.uniform() < 0.9 {
                                let v = pop.members[a][j]
                                    + 0.7 * (pop.members[b][j] - pop.members[c][j]);
                                // Reflected into the box, not clamped onto its faces.
                                let v = if v < 0.0 {
                                    -v
                                } else if v > 1.0 {
                                    2.0 - v
                                } else {
                                    v
                                };
                                v.clamp(0.0, 1.0)
                            } else {
                                pop.members[i][j]
                            }
                        })
                        .collect()
                })
                .collect();
            let scores: Vec<f64> = self.batch(&trials, until).iter().map(fitness).collect();
            let mut next = pop.clone();
            for i in 0..size {
                if scores[i] <= next.misfits[i] {
                    next.members[i] = trials[i].clone();
                    next.misfits[i] = scores[i];
                }
            }
            next.generation += 1;
            self.state.population = Some(next);
            let best = self.best_member().1;
            self.tell("global", best)?;
        }
        let (_, best) = self.best_member();
        self.state.global_misfit = Some(best);
        let starts = self.distinct_members();
        // The best member first; the others wait for the first window.
        self.state.u = starts[0].clone();
        self.state.running_start = starts[0].clone();
        self.state.pending = starts[1..]
            .iter()
            .map(|u| Parked {
                start: u.clone(),
                u: u.clone(),
                stages: vec![],
            })
            .collect();
        self.state.global_done = true;
        self.state.misfit = None;
        Ok(())
    }

    /// The population's best members, each at least [`START_SEPARATION`] (in u, any
    /// coordinate) from those chosen before it, up to `starts` of them.
    fn distinct_members(&self) -> Vec<Vec<f64>> {
        let pop = self.state.population.as_ref().expect("set");
        let mut order: Vec<usize> = (0..pop.members.len())
            .filter(|&k| pop.misfits[k].is_finite())
            .collect();
        order.sort_by(|&a, &b| pop.misfits[a].total_cmp(&pop.misfits[b]));
        let mut chosen: Vec<Vec<f64>> = vec![];
        for k in order {
            let m = &pop.members[k];
            let apart = chosen.iter().all(|c| {
                c.iter()
                    .zip(m)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
                    > START_SEPARATION
            });
            if apart {
                chosen.push(m.clone());
            }
            if chosen.len() >= self.options.starts.max(1) {
                break;
            }
        }
        if chosen.is_empty() {
            chosen.push(self.state.u.clone());
        }
        chosen
    }

    fn best_member(&self) -> (Vec<f64>, f64) {
        let pop = self.state.population.as_ref().expect("set");
        let (k, m) = pop
            .misfits
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (k, &m)| if m < b.1 { (k, m) } else { b },
            );
        (pop.members[k].clone(), m)
    }

    /// The Jacobian for the uncertainty: central differences of ±[`UNCERTAINTY_STEP`] of
    /// each value (one-sided at a bound). The search's own steps (a thousandth of the
    /// range) see the misfit's fine roughness — the located events, the features' lags —
    /// and would make a flat valley look sharp; at a few per cent they measure the slope a
    /// change of that size really has.
    fn wide_jacobian(
        &mut self,
        u: &[f64],
        x: &[f64],
        until: f64,
    ) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
        let p = u.len();
        let mut points = vec![u.to_vec()];
        let mut steps = vec![];
        for j in 0..p {
            let f = &self.problem.fields()[j];
            let h = (UNCERTAINTY_STEP * x[j].abs() / (f.hi - f.lo)).max(FD_STEP);
            let (up, down) = ((u[j] + h).min(1.0), (u[j] - h).max(0.0));
            for v in [up, down] {
                let mut w = u.to_vec();
                w[j] = v;
                points.push(w);
            }
            steps.push(up - down);
        }
        let mut rs = self.batch(&points, until).into_iter();
        let r0 = match rs.next()? {
            Some(r) => r,
            None => self.unbounded(u, until)?,
        };
        let mut columns = vec![];
        for h in steps {
            let (a, b) = (rs.next()?, rs.next()?);
            columns.push(match (a, b) {
                (Some(a), Some(b)) if a.len() == r0.len() && b.len() == r0.len() && h > 0.0 => {
                    a.iter().zip(&b).map(|(a, b)| (a - b) / h).collect()
                }
                _ => vec![0.0; r0.len()],
            });
        }
        Some((r0, columns))
    }

    /// The residuals at the search's own point u, where its budgeted run failed: once more
    /// without the budget (a point the search stands on is evaluated however long it takes).
    fn unbounded(&mut self, u: &[f64], until: f64) -> Option<Vec<f64>> {
        let r = self.problem.residuals_unbounded(&self.x_of(u), until).ok();
        self.state.evaluations += 1;
        if r.is_some() {
            self.state.failed = self.state.failed.saturating_sub(1);
        }
        r
    }

    /// The Jacobian of the residuals at u (forward differences, backward at an upper
    /// bound), with the residuals there.
    fn jacobian(&mut self, u: &[f64], until: f64) -> Option<Jacobian> {
        let p = u.len();
        let cached = self
            .last
            .iter()
            .chain(&self.known)
            .find(|(v, w, _)| v.as_slice() == u && *w == until)
            .map(|(_, _, r)| r.clone());
        let mut points = if cached.is_some() {
            vec![]
        } else {
            vec![u.to_vec()]
        };
        let mut steps = vec![];
        for j in 0..p {
            let h = if u[j] + FD_STEP <= 1.0 {
                FD_STEP
            } else {
                -FD_STEP
            };
            let mut v = u.to_vec();
            v[j] += h;
            points.push(v);
            steps.push(h);
        }
        let mut rs = self.batch(&points, until);
        let r0 = match cached {
            Some(r) => r,
            None => match rs.remove(0) {
                Some(r) => r,
                None => self.unbounded(u, until)?,
            },
        };
        let columns = rs
            .into_iter()
            .zip(&steps)
            .map(|(r, h)| match r {
                Some(r) if r.len() == r0.len() => {
                    r.iter().zip(&r0).map(|(a, b)| (a - b) / h).collect()
                }
                _ => vec![0.0; r0.len()],
            })
            .collect();
        Some((r0, columns))
    }

    /// One Levenberg–Marquardt iteration on the current window (or the move to the next).
    fn local_step(&mut self) -> Result<(), CalibrateError> {
        let until = self.window(self.state.stage);
        let u = self.state.u.clone();
        let Some((r0, jac)) = self.jacobian(&u, until) else {
            return Err(CalibrateError::Scenario(format!(
                "the model fails at the search's point {:?}",
                self.x_of(&u)
            )));
        };
        let m0 = misfit(&r0);
        if self.state.stage_misfit_start.is_none() {
            self.state.stage_misfit_start = Some(m0);
        }
        let (a, g) = normal_equations(&jac, &r0);
        let mut lambda = self.state.lambda;
        let mut accepted: Option<(Vec<f64>, f64, f64)> = None;
        for _round in 0..4 {
            // A fixed number of dampings tried together (not one per job), so that the
            // answer is the same on any machine.
            let lambdas: Vec<f64> = (0..LAMBDA_CANDIDATES)
                .map(|i| lambda * 4f64.powi(i as i32))
                .collect();
            let candidates: Vec<Vec<f64>> = lambdas
                .iter()
                .map(|&l| stepped(&u, &damped_step(&a, &g, l)))
                .collect();
            let results = self.batch(&candidates, until);
            for ((c, r), l) in candidates.iter().zip(&results).zip(&lambdas) {
                if let Some(r) = r {
                    let m = misfit(r);
                    if m < m0 && accepted.as_ref().is_none_or(|best| m < best.1) {
                        accepted = Some((c.clone(), m, *l));
                        self.last = Some((c.clone(), until, r.clone()));
                    }
                }
            }
            if accepted.is_some() {
                break;
            }
            lambda *= 4f64.powi(lambdas.len() as i32);
        }
        self.state.iteration += 1;
        let mut converged = true;
        if let Some((c, m, l)) = accepted {
            let step_size = c
                .iter()
                .zip(&u)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            converged = m > m0 * (1.0 - RELATIVE_IMPROVEMENT) || step_size < 1e-4;
            self.state.u = c;
            self.state.misfit = Some(m);
            self.state.lambda = (l / 3.0).max(1e-9);
        } else {
            self.state.misfit = Some(m0);
        }
        let misfit_now = self.state.misfit.expect("set");
        if converged || self.state.iteration >= self.options.max_iterations {
            self.state.stages.push(StageReport {
                window_s: until,
                iterations: self.state.iteration,
                misfit_start: self.state.stage_misfit_start.unwrap_or(m0),
                misfit_end: misfit_now,
            });
            self.state.iteration = 0;
            self.state.lambda = LAMBDA_START;
            self.state.misfit = None;
            self.state.stage_misfit_start = None;
            let last_window = self.state.stage + 1 >= self.options.stages;
            let stages = std::mem::take(&mut self.state.stages);
            if let Some(k) = self.state.walking.take() {
                // A walk continues its end: the same refinement, further along.
                let end = &mut self.state.ends[k];
                end.u = self.state.u.clone();
                end.misfit = misfit_now;
                end.stages.extend(stages);
                self.state.stage = 0;
                self.state.done = true;
            } else {
                let start = std::mem::take(&mut self.state.running_start);
                if last_window {
                    self.state.ends.push(End {
                        start,
                        u: self.state.u.clone(),
                        misfit: misfit_now,
                        stages,
                        from_start: false,
                    });
                } else {
                    self.state.parked.push(Parked {
                        start,
                        u: self.state.u.clone(),
                        stages,
                    });
                }
                if self.state.pending.is_empty() && !last_window {
                    self.next_window()?;
                }
                if self.state.pending.is_empty() {
                    self.state.stage = 0;
                    self.state.done = true;
                } else {
                    let next = self.state.pending.remove(0);
                    self.state.u = next.u;
                    self.state.stages = next.stages;
                    self.state.running_start = next.start;
                }
            }
        }
        self.tell("local", misfit_now)
    }

    /// Moves the refinements that ended the current window to the next: each is evaluated
    /// there (together, one batch), and one that fits it more than [`ABANDON_FACTOR`] times
    /// worse than the best is left.
    fn next_window(&mut self) -> Result<(), CalibrateError> {
        self.state.stage += 1;
        let until = self.window(self.state.stage);
        let parked = std::mem::take(&mut self.state.parked);
        let points: Vec<Vec<f64>> = parked.iter().map(|p| p.u.clone()).collect();
        let mut rs = self.batch(&points, until);
        for (r, u) in rs.iter_mut().zip(&points) {
            if r.is_none() {
                *r = self.unbounded(u, until);
            }
        }
        let misfits: Vec<f64> = rs
            .iter()
            .map(|r| r.as_ref().map_or(f64::INFINITY, |r| misfit(r)))
            .collect();
        let best = misfits.iter().copied().fold(f64::INFINITY, f64::min);
        if !best.is_finite() {
            return Err(CalibrateError::Scenario(format!(
                "the model fails at every refinement's point on the window to {until} s"
            )));
        }
        self.known.clear();
        for ((p, r), m) in parked.into_iter().zip(rs).zip(misfits) {
            if m > ABANDON_FACTOR * best {
                self.state.abandoned.push(Abandoned {
                    start: p.start,
                    u: p.u,
                    window_s: until,
                    misfit: m,
                    best_misfit: best,
                });
            } else {
                if let Some(r) = r {
                    self.known.push((p.u.clone(), until, r));
                }
                self.state.pending.push(p);
            }
        }
        Ok(())
    }

    /// The uncertainty and the valley probe at the best end; `None` where a probe fits
    /// better and a walk goes on from it (the state set for the refinement to continue).
    fn finish(&mut self) -> Result<Option<Calibration>, CalibrateError> {
        let full = self.problem.duration();
        // The start values, where they fit the whole window better than every refinement's
        // end (each refinement starts from the global search's members on the first
        // window, which can lie in another basin of the whole): the answer is never worse
        // than the start. They join the ends as a refinement of no steps, so walks can go
        // on from them.
        let start_u = self.start_u();
        let best_end = self
            .state
            .ends
            .iter()
            .map(|e| e.misfit)
            .fold(f64::INFINITY, f64::min);
        if let Some(m) = self.state.misfit_start {
            if m < best_end && !self.state.ends.iter().any(|e| e.from_start) {
                self.state.ends.push(End {
                    start: start_u.clone(),
                    u: start_u,
                    misfit: m,
                    stages: vec![],
                    from_start: true,
                });
            }
        }
        let mut ends = self.state.ends.clone();
        ends.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
        let u = ends[0].u.clone();
        let best_misfit = ends[0].misfit;
        let x = self.x_of(&u);
        let (r, jac_u) = self.wide_jacobian(&u, &x, full).ok_or_else(|| {
            CalibrateError::Scenario("the model fails at the fitted values".into())
        })?;
        // The Jacobian in the fields' own units.
        let jac_x: Vec<Vec<f64>> = jac_u
            .iter()
            .zip(self.problem.fields())
            .map(|(c, f)| c.iter().map(|v| v / (f.hi - f.lo)).collect())
            .collect();
        let names: Vec<String> = self
            .problem
            .fields()
            .iter()
            .map(|f| f.field.clone())
            .collect();
        let Uncertainty {
            std,
            correlation,
            mut undetermined,
            mut combinations,
        } = uncertainty::analyse(&jac_x, &r, &x, &names);
        // The valley probe: along each direction of the local fit, a change of a tenth of
        // the values, both ways; a direction along which the misfit falls, or rises by
        // less than its noise, is not determined, whatever the local covariance says (the
        // misfit's fine roughness makes it sharp).
        let best_here = misfit(&r);
        let spread = uncertainty::misfit_noise(&r);
        let dirs = uncertainty::directions(&jac_x, &x);
        let mut probes = vec![];
        for v in &dirs {
            for sign in [1.0, -1.0] {
                let point: Vec<f64> = (0..x.len())
                    .map(|i| {
                        let f = &self.problem.fields()[i];
                        let xi = x[i] * (1.0 + sign * uncertainty::PROBE_STEP * v[i]);
                        (xi.clamp(f.lo, f.hi) - f.lo) / (f.hi - f.lo)
                    })
                    .collect();
                probes.push(point);
            }
        }
        // With walks left, Gauss–Newton steps on the wide Jacobian go in the same batch:
        // its differences of ±5 % see through the misfit's fine roughness, which stops
        // the search's own (a thousandth of the range) short of a valley's floor.
        let walking = self.state.walks < self.options.walks;
        if walking {
            let (a, g) = normal_equations(&jac_u, &r);
            for lambda in WALK_DAMPINGS {
                probes.push(stepped(&u, &damped_step(&a, &g, lambda)));
            }
        }
        let mut probed = self.batch(&probes, full);
        if walking {
            let better = probed
                .iter()
                .zip(&probes)
                .filter_map(|(r, u)| r.as_ref().map(|r| (misfit(r), u, r)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((m, point, r)) = better {
                if m < best_here * (1.0 - WALK_GAIN) {
                    // The search stopped short in a valley: refine again on the whole
                    // window from the better point, continuing the best end.
                    let k = self
                        .state
                        .ends
                        .iter()
                        .enumerate()
                        .min_by(|a, b| a.1.misfit.total_cmp(&b.1.misfit))
                        .map(|(k, _)| k)
                        .expect("an end");
                    self.last = Some((point.clone(), full, r.clone()));
                    self.state.walks += 1;
                    self.state.walking = Some(k);
                    self.state.u = point.clone();
                    self.state.stage = self.options.stages - 1;
                    self.state.iteration = 0;
                    self.state.lambda = LAMBDA_START;
                    self.state.misfit = None;
                    self.state.stage_misfit_start = None;
                    self.state.done = false;
                    self.tell("walk", m)?;
                    return Ok(None);
                }
            }
            probed.truncate(2 * dirs.len());
        }
        for (k, v) in dirs.iter().enumerate() {
            let rise = [&probed[2 * k], &probed[2 * k + 1]]
                .iter()
                .map(|r| {
                    r.as_ref()
                        .map_or(f64::INFINITY, |r| misfit(r) / best_here - 1.0)
                })
                .fold(f64::INFINITY, f64::min);
            if let Some((members, text)) = uncertainty::valley(v, &names, rise, spread) {
                for i in members {
                    if undetermined[i].is_empty() {
                        undetermined[i] = text.clone();
                    }
                }
                combinations.push(text);
            }
        }
        // Refinements from other starts that end as well as the best one but elsewhere:
        // the data do not fix the fields they disagree on.
        let equal: Vec<Vec<f64>> = ends
            .iter()
            .filter(|e| e.misfit <= best_misfit * (1.0 + EQUAL_MISFIT))
            .map(|e| self.x_of(&e.u))
            .collect();
        if equal.len() > 1 {
            for (j, name) in names.iter().enumerate() {
                let lo = equal.iter().map(|v| v[j]).fold(f64::INFINITY, f64::min);
                let hi = equal.iter().map(|v| v[j]).fold(f64::NEG_INFINITY, f64::max);
                if hi - lo > END_SPREAD * x[j].abs().max(f64::MIN_POSITIVE) {
                    let text = format!(
                        "{name}: {} refinements from different starts end within {:.0} % of the best misfit with {name} from {lo:.4e} to {hi:.4e}",
                        equal.len(),
                        100.0 * EQUAL_MISFIT
                    );
                    if undetermined[j].is_empty() {
                        undetermined[j] = text.clone();
                    }
                    combinations.push(text);
                }
            }
        }
        let fields = self
            .problem
            .fields()
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let at_bound = u[k] <= 1e-9 || u[k] >= 1.0 - 1e-9;
                let determined = undetermined[k].is_empty();
                Fitted {
                    field: f.field.clone(),
                    start: self.problem.start()[k],
                    lo: f.lo,
                    hi: f.hi,
                    value: determined.then_some(x[k]),
                    best_fit: x[k],
                    std: determined.then_some(std[k]).flatten(),
                    relative_std: determined
                        .then(|| std[k].map(|s| s / x[k].abs().max(f64::MIN_POSITIVE)))
                        .flatten(),
                    at_bound,
                    note: undetermined[k].clone(),
                }
            })
            .collect();
        let c = Calibration {
            fields,
            correlation,
            unidentified: combinations,
            misfit_start: self.state.misfit_start.unwrap_or(f64::NAN),
            misfit_final: misfit(&r),
            global_misfit: self.state.global_misfit,
            evaluations: self.state.evaluations,
            failed_evaluations: self.state.failed,
            stages: ends[0].stages.clone(),
            refinements: ends
                .iter()
                .map(|e| Refinement {
                    start: self.x_of(&e.start),
                    values: self.x_of(&e.u),
                    misfit: e.misfit,
                })
                .collect(),
            abandoned: self
                .state
                .abandoned
                .iter()
                .map(|a| AbandonedRefinement {
                    start: self.x_of(&a.start),
                    values: self.x_of(&a.u),
                    window_s: a.window_s,
                    misfit: a.misfit,
                    best_misfit: a.best_misfit,
                })
                .collect(),
            kept_start: ends[0].from_start,
            values: x,
            walks: self.state.walks,
        };
        Ok(Some(c))
    }
}

/// The start values in u = (x − lo)/(hi − lo).
fn start_in_u(problem: &dyn Objective) -> Vec<f64> {
    problem
        .fields()
        .iter()
        .zip(problem.start())
        .map(|(f, x)| (x - f.lo) / (f.hi - f.lo))
        .collect()
}

/// Gauss–Newton's normal equations: A = JᵀJ and g = Jᵀr, `jac[j]` being ∂r/∂u_j.
fn normal_equations(jac: &[Vec<f64>], r: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let p = jac.len();
    let mut a = vec![vec![0.0; p]; p];
    let mut g = vec![0.0; p];
    for i in 0..p {
        g[i] = jac[i].iter().zip(r).map(|(j, r)| j * r).sum();
        for k in 0..=i {
            let v: f64 = jac[i].iter().zip(&jac[k]).map(|(x, y)| x * y).sum();
            a[i][k] = v;
            a[k][i] = v;
        }
    }
    (a, g)
}

/// u + δ, held within the bounds.
fn stepped(u: &[f64], delta: &[f64]) -> Vec<f64> {
    u.iter()
        .zip(delta)
        .map(|(x, d)| (x + d).clamp(0.0, 1.0))
        .collect()
}

/// The step δ of (A + λ diag A) δ = −g (Marquardt's scaling: the damping is relative to
/// each parameter's own curvature); a parameter with no curvature does not move.
fn damped_step(a: &[Vec<f64>], g: &[f64], lambda: f64) -> Vec<f64> {
    let p = g.len();
    let scale = a.iter().enumerate().map(|(i, r)| r[i]).fold(0.0, f64::max);
    let m = faer::Mat::<f64>::from_fn(p, p, |i, j| {
        let d = if i == j {
            lambda * a[i][i] + 1e-12 * scale + f64::MIN_POSITIVE
        } else {
            0.0
        };
        a[i][j] + d
    });
    let mut rhs = faer::Mat::<f64>::from_fn(p, 1, |i, _| -g[i]);
    m.partial_piv_lu().solve_in_place(&mut rhs);
    (0..p)
        .map(|i| {
            let d = rhs[(i, 0)];
            if d.is_finite() {
                d
            } else {
                0.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed-form objective over a window of 1 s: `r(x, until)`, fields in [0.2, 4].
    struct ClosedForm<F> {
        fields: Vec<FitField>,
        start: Vec<f64>,
        r: F,
    }

    impl<F: Fn(&[f64], f64) -> Vec<f64> + Sync> ClosedForm<F> {
        fn new(start: &[f64], r: F) -> Self {
            let fields = (0..start.len())
                .map(|k| FitField {
                    field: format!("x{}", k + 1),
                    lo: 0.2,
                    hi: 4.0,
                })
                .collect();
            ClosedForm {
                fields,
                start: start.to_vec(),
                r,
            }
        }
    }

    impl<F: Fn(&[f64], f64) -> Vec<f64> + Sync> Objective for ClosedForm<F> {
        fn fields(&self) -> &[FitField] {
            &self.fields
        }
        fn start(&self) -> &[f64] {
            &self.start
        }
        fn duration(&self) -> f64 {
            1.0
        }
        fn fingerprint(&self) -> u64 {
            7
        }
        fn residuals(&self, x: &[f64], until: f64) -> Result<Vec<f64>, String> {
            Ok((self.r)(x, until))
        }
    }

    /// The valley, where every budgeted run fails (a model that crawls everywhere but at
    /// the points the search stands on, which it evaluates without the budget).
    struct Crawling;

    impl Objective for Crawling {
        fn fields(&self) -> &[FitField] {
            static FIELDS: std::sync::OnceLock<Vec<FitField>> = std::sync::OnceLock::new();
            FIELDS.get_or_init(|| ClosedForm::new(&[2.5, 2.4], |_, _| vec![]).fields)
        }
        fn start(&self) -> &[f64] {
            &[2.5, 2.4]
        }
        fn duration(&self) -> f64 {
            1.0
        }
        fn fingerprint(&self) -> u64 {
            8
        }
        fn residuals(&self, _x: &[f64], _until: f64) -> Result<Vec<f64>, String> {
            Err("over its budget".into())
        }
        fn residuals_unbounded(&self, x: &[f64], _until: f64) -> Result<Vec<f64>, String> {
            Ok(vec![10.0 * (x[0] - x[1]), x[0] * x[1] - 1.0])
        }
    }

    #[test]
    fn runs_over_their_budget_fail_but_the_search_evaluates_its_own_points() {
        let options = Options {
            jobs: 1,
            global_evaluations: 0,
            stages: 2,
            max_iterations: 2,
            starts: 1,
            walks: 1,
            ..Options::default()
        };
        let c = calibrate(&Crawling, &options, &mut |_| true).unwrap();
        // Every trial point failed: the search stays at the start, whose misfit it has.
        assert!(c.failed_evaluations > 0);
        assert_eq!(c.values, vec![2.5, 2.4]);
        let at_start = Crawling.residuals_unbounded(&[2.5, 2.4], 1.0).unwrap();
        assert!((c.misfit_final - misfit(&at_start)).abs() < 1e-12);
    }

    fn search(
        walks: usize,
        checkpoint: Option<PathBuf>,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Calibration {
        try_search(walks, checkpoint, progress).unwrap()
    }

    fn try_search(
        walks: usize,
        checkpoint: Option<PathBuf>,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<Calibration, CalibrateError> {
        // A valley along x₁ = x₂ whose floor falls slowly towards (1, 1).
        let valley = ClosedForm::new(&[2.5, 2.4], |x, _| {
            vec![10.0 * (x[0] - x[1]), x[0] * x[1] - 1.0]
        });
        let options = Options {
            jobs: 1,
            global_evaluations: 0,
            stages: 1,
            max_iterations: 1,
            starts: 1,
            walks,
            checkpoint,
            ..Options::default()
        };
        calibrate(&valley, &options, progress)
    }

    /// One Levenberg–Marquardt iteration stops short along the valley. Without walks the
    /// probe reports it and gives no value; with them the refinement goes on from each
    /// better probe, the misfit falls at every walk, and it ends at the valley's bottom.
    #[test]
    fn a_search_stopped_short_in_a_valley_walks_on_to_its_bottom() {
        let short = search(0, None, &mut |_| true);
        assert_eq!(short.walks, 0);
        assert!(short.values[0] > 1.2, "{:?}", short.values);
        assert!(short.fields.iter().all(|f| f.value.is_none()), "{short:?}");
        assert!(
            short
                .unidentified
                .iter()
                .any(|t| t.contains("stopped short in a flat valley")),
            "{:?}",
            short.unidentified
        );
        let walked = search(MAX_WALKS, None, &mut |_| true);
        eprintln!(
            "stopped short at {:?} (misfit {:.3e}); after {} walks at {:?} (misfit {:.3e})",
            short.values, short.misfit_final, walked.walks, walked.values, walked.misfit_final
        );
        assert!(walked.walks >= 1);
        assert!(walked.misfit_final < 0.1 * short.misfit_final);
        for x in &walked.values {
            assert!((x - 1.0).abs() < 0.05, "{:?}", walked.values);
        }
        // Each walk continues the same refinement: one end, not one per walk.
        assert_eq!(walked.refinements.len(), 1);
    }

    /// A search stopped as a walk begins, and again in the walk's refinement, resumes from
    /// its checkpoint to the answer of one never stopped.
    #[test]
    fn a_search_stopped_in_a_walk_resumes_to_the_same_answer() {
        let whole = search(MAX_WALKS, None, &mut |_| true);
        let dir = std::env::temp_dir().join(format!("drillsim-walk-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cp = dir.join("checkpoint.json");
        let _ = std::fs::remove_file(&cp);
        // Stop at the first walk, then at the first step after it, then run to the end.
        for stop_after in ["walk", "local"] {
            let mut seen_walk = false;
            let stopped = try_search(MAX_WALKS, Some(cp.clone()), &mut |p| {
                if p.phase == "walk" {
                    seen_walk = true;
                }
                !(seen_walk && p.phase == stop_after)
            });
            assert!(
                matches!(stopped, Err(CalibrateError::Stopped)),
                "{stopped:?}"
            );
            assert!(cp.exists());
        }
        let resumed = search(MAX_WALKS, Some(cp.clone()), &mut |_| true);
        assert_eq!(resumed.values, whole.values);
        assert_eq!(resumed.walks, whole.walks);
        assert_eq!(resumed.misfit_final, whole.misfit_final);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Basins that fit the first window alike (sin πa = 0 at a = 1, 2, 3, 4), the whole
    /// window 6 and more times apart (best at a = 2): the refinements from the others are
    /// left at the whole window, and each, refined there to its end, fits worse.
    fn basins() -> ClosedForm<impl Fn(&[f64], f64) -> Vec<f64> + Sync> {
        ClosedForm::new(&[2.6], |x, until| {
            let a = x[0];
            let ripple = (std::f64::consts::PI * a).sin();
            if until < 1.0 {
                vec![ripple, 0.05]
            } else {
                vec![ripple, 0.3 * (a - 2.0), 0.05]
            }
        })
    }

    fn basin_options(checkpoint: Option<PathBuf>) -> Options {
        Options {
            jobs: 1,
            global_evaluations: 24,
            stages: 2,
            starts: 3,
            walks: 0,
            checkpoint,
            ..Options::default()
        }
    }

    #[test]
    fn a_refinement_that_fits_a_window_far_worse_than_the_best_is_left() {
        let problem = basins();
        let c = calibrate(&problem, &basin_options(None), &mut |_| true).unwrap();
        eprintln!(
            "answer {:?} (misfit {:.4}); ends {:?}; left {:?}",
            c.values, c.misfit_final, c.refinements, c.abandoned
        );
        assert!((c.values[0] - 2.0).abs() < 0.01, "{c:?}");
        assert!(!c.abandoned.is_empty(), "{c:?}");
        for a in &c.abandoned {
            assert_eq!(a.window_s, 1.0);
            assert!(a.misfit > ABANDON_FACTOR * a.best_misfit, "{a:?}");
            assert!(c.refinements.iter().all(|r| r.start != a.start));
            // Refined on the whole window from where it was left, it ends worse.
            let alone = ClosedForm::new(&a.values, |x, until| (basins().r)(x, until));
            let options = Options {
                global_evaluations: 0,
                stages: 1,
                starts: 1,
                ..basin_options(None)
            };
            let end = calibrate(&alone, &options, &mut |_| true).unwrap();
            assert!(end.misfit_final > 4.0 * c.misfit_final, "{end:?}");
        }
    }

    /// Stopped at any step, between two windows too, the search resumes to the answer of
    /// one never stopped.
    #[test]
    fn a_search_stopped_between_windows_resumes_to_the_same_answer() {
        let problem = basins();
        let whole = calibrate(&problem, &basin_options(None), &mut |_| true).unwrap();
        let dir =
            std::env::temp_dir().join(format!("drillsim-window-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cp = dir.join("checkpoint.json");
        for stop_at in 1..40 {
            let _ = std::fs::remove_file(&cp);
            let mut told = 0;
            let stopped = calibrate(&problem, &basin_options(Some(cp.clone())), &mut |_| {
                told += 1;
                told < stop_at
            });
            if stopped.is_ok() {
                break;
            }
            let resumed =
                calibrate(&problem, &basin_options(Some(cp.clone())), &mut |_| true).unwrap();
            assert_eq!(
                resumed.values, whole.values,
                "stopped at step {stop_at}: {resumed:?} against {whole:?}"
            );
            assert_eq!(resumed.abandoned.len(), whole.abandoned.len());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A failed run's infinite misfit goes into the checkpoint and comes back: JSON has no
    /// infinity, and a null read as a number had made every later checkpoint unreadable.
    #[test]
    fn a_failed_runs_misfit_survives_the_checkpoint() {
        let pop = Population {
            generation: 2,
            members: vec![vec![0.5], vec![0.25]],
            misfits: vec![f64::INFINITY, 0.125],
        };
        let left = Abandoned {
            start: vec![0.5],
            u: vec![0.5],
            window_s: 1.0,
            misfit: f64::INFINITY,
            best_misfit: 0.125,
        };
        let pop2: Population = serde_json::from_str(&serde_json::to_string(&pop).unwrap()).unwrap();
        assert_eq!(pop2.misfits, pop.misfits);
        let left2: Abandoned =
            serde_json::from_str(&serde_json::to_string(&left).unwrap()).unwrap();
        assert_eq!(left2.misfit, f64::INFINITY);
        assert_eq!(left2.best_misfit, 0.125);
    }

    /// More walks than the budget allows are refused naming the flag.
    #[test]
    fn too_many_walks_are_refused_by_the_flag() {
        let e = Options {
            walks: MAX_WALKS + 1,
            ..Options::default()
        }
        .check()
        .unwrap_err()
        .to_string();
        assert!(e.contains("--walks") && e.contains("[0, 20]"), "{e}");
    }

    /// The start fits the whole window exactly; the global search and the refinement on
    /// the first window take the search to the other basin. The answer keeps the start.
    #[test]
    fn the_answer_is_never_worse_than_the_start() {
        // The first window's best lies at 3; the whole window is rugged, with its global
        // minimum at 1 and local ones near 2 and 3.
        let problem = ClosedForm::new(&[1.0], |x, until| {
            let a = x[0];
            if until < 1.0 {
                vec![a - 3.0]
            } else {
                vec![(std::f64::consts::PI * (a - 1.0)).sin(), 0.3 * (a - 1.0)]
            }
        });
        let options = Options {
            jobs: 1,
            global_evaluations: 16,
            stages: 2,
            starts: 1,
            ..Options::default()
        };
        let c = calibrate(&problem, &options, &mut |_| true).unwrap();
        let ended = c
            .refinements
            .iter()
            .find(|r| r.start != vec![1.0])
            .expect("a refinement from the global search");
        assert!(ended.misfit > 0.3, "{c:?}");
        assert!(c.kept_start, "{c:?}");
        assert!((c.values[0] - 1.0).abs() < 1e-9, "{c:?}");
        assert!(c.misfit_final <= c.misfit_start, "{c:?}");
    }
}
