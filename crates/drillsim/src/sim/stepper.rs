//! A run from its start: the initial state with the drive's states, the method, the whole
//! run ([`run`]) and the step API ([`Stepper`]).

use super::{drive_for, observer_score, RunResult, SimError, Simulation, SolverReport};
use crate::controllers::{Drive, Measurements};
use crate::model::{Drillstring, SteadyDrilling};
use crate::observer::Observer;
use crate::solver::{self, HybridSystem, Integrator, Options, Stats};

/// The shortest period of a user's controller (s): each update stops the integrator, so a
/// 1 GHz controller would make a 2 s run two billion steps. 100 kHz is far beyond any
/// top drive's rate.
pub const MIN_CONTROLLER_PERIOD_S: f64 = 1e-5;

/// The method of a run on `model` from `x`. `auto` is BS3 up to
/// [`solver::AUTO_IMPLICIT_STATES`] states unless the fastest rate (the largest eigenvalue
/// modulus of the Jacobian, `f`'s at `x`) exceeds [`solver::AUTO_IMPLICIT_RATE`], and
/// ROS34PW2 otherwise. An explicit method takes the steps its stability allows whatever the
/// tolerance, at least `duration · rate / ρ` (`Method::stability_interval`): one set by hand
/// that would need more than the step limit is refused here, before minutes of integration
/// end in it (and `auto` takes ROS34PW2 there too). Small models only are judged (one dense
/// Jacobian, 0.2 ms at 95 states).
fn choose_method(
    model: &Drillstring,
    x: &[f64],
    scales: &[f64],
    f: impl FnMut(&[f64], &mut [f64]),
) -> Result<solver::Method, SimError> {
    use solver::Method;
    let sim = model.params().simulation();
    let n = model.n_states();
    let candidate = sim.method.resolve(n);
    let Some(interval) = candidate.stability_interval() else {
        return Ok(candidate);
    };
    if n > solver::AUTO_IMPLICIT_STATES {
        return Ok(candidate);
    }
    let work_limit = solver::MAX_RUN_STEPS as f64 * interval / sim.duration_s;
    let limit = if sim.method == Method::Auto {
        work_limit.min(solver::AUTO_IMPLICIT_RATE)
    } else {
        work_limit
    };
    match solver::jacobian::rate_above(x, scales, limit, f) {
        None => Ok(candidate),
        Some(_) if sim.method == Method::Auto => Ok(Method::Ros34pw2),
        Some(rate) => Err(SimError::TooMuchWork {
            method: candidate.name(),
            rate_1_s: rate,
            max_step_s: interval / rate,
            duration_s: sim.duration_s,
            steps: sim.duration_s * rate / interval,
            limit: solver::MAX_RUN_STEPS as f64,
        }),
    }
}

/// The state a run starts from: the model's initial state with the controllers' states
/// (the drive's reference angle, the autodriller's integral term) set for `drive`.
pub fn start_state(
    model: &Drillstring,
    init: &crate::model::InitialState,
    drive: &Drive,
) -> Vec<f64> {
    let s = model.params();
    let mut x = init.x.clone();
    x[model.idx().reference_angle] = drive.start_reference(x[model.idx().table_angle]);
    set_filters(&mut x, model, drive.start_filters());
    if s.autodriller().enabled && s.initial().state == crate::scenario::InitialKind::Steady {
        // Bumpless from steady drilling: the integral term holds the feed rate.
        x[model.idx().autodriller_integral] = init.steady.rop_m_s;
    }
    x
}

/// Sets the drive's filter states the model keeps.
pub(super) fn set_filters(
    x: &mut [f64],
    model: &Drillstring,
    values: [f64; crate::drives::MAX_FILTERS],
) {
    for (slot, v) in model.idx().drive_filters.iter().zip(values) {
        if let Some(i) = slot {
            x[*i] = v;
        }
    }
}

/// Runs the scenario of `model` from its initial state; `progress` receives the simulated time.
pub fn run(model: &Drillstring, progress: impl FnMut(f64)) -> Result<RunResult, SimError> {
    run_within(model, u64::MAX, progress)
}

/// [`run`] within a budget of right-hand-side evaluations: the run stops with an error
/// once it has spent `evaluations`, or as soon as it crawls at a pace that would spend them
/// by its end ([`solver::Integrator::set_evaluation_budget`]; `u64::MAX`: no budget, as
/// [`run`]). For a
/// caller of many runs (a calibration) that gives up on a parameter point where the model
/// crawls rather than wait for it.
pub fn run_within(
    model: &Drillstring,
    evaluations: u64,
    progress: impl FnMut(f64),
) -> Result<RunResult, SimError> {
    let mut stepper = Stepper::new(model)?;
    stepper.eval_budget = evaluations;
    stepper.advance_to(model.params().simulation().duration_s, progress)?;
    Ok(stepper.finish())
}

/// A run in steps, for co-simulation: advance to a time, read the state and the
/// measurements, change the speed set point or the drive's law, continue; then
/// [`finish`](Self::finish) for the same [`RunResult`] as [`run`]. One
/// [`solver::Integrator`] serves every advance: each stops exactly at its time and the next
/// goes on with the step size, derivative and matrices the last left, so a run in many
/// short advances takes about the steps of one [`run`] and agrees with it to the tolerance
/// (its steps are cut at the stops). A change between advances (a set point, a controller)
/// has the next take the derivative and the Jacobian anew.
///
/// ```
/// use drillsim::{model::Drillstring, scenario::Scenario, sim::Stepper};
/// let mut s = Scenario::default();
/// s.set("simulation.duration_s=4").unwrap();
/// s.set("simulation.metrics_window_s=2").unwrap();
/// let model = Drillstring::new(&s).unwrap();
/// let mut run = Stepper::new(&model).unwrap();
/// run.advance_to(2.0, |_| {}).unwrap();
/// let table = run.measurements().table_speed; // read the state mid-run
/// run.set_rotary_speed(20.0); // a new set point from now on
/// run.advance_to(4.0, |_| {}).unwrap();
/// let result = run.finish();
/// assert!(table > 14.0 && result.rows.len() > 0);
/// ```
pub struct Stepper {
    sim: Simulation,
    x: Vec<f64>,
    t: f64,
    opts: Options,
    /// The integration under way, kept across `advance_to` calls; None before the first
    /// and after a failed one (the next then starts afresh from the last time reached).
    integrator: Option<Integrator>,
    /// The implicit method's set-up while there is no integrator.
    cache: solver::SolverCache,
    /// The work of integrators given up after a failure, up to the failing call.
    stats: Stats,
    wall: std::time::Duration,
    steady: SteadyDrilling,
    /// The integration's budget of right-hand-side evaluations ([`run_within`]).
    eval_budget: u64,
}

impl Stepper {
    /// The run at its start: the initial state, the drive, the schedule, the observer.
    pub fn new(model: &Drillstring) -> Result<Self, SimError> {
        let start = std::time::Instant::now();
        let init = model.initial_state()?;
        let s = model.params();
        let drive = drive_for(model, &init)?;
        crate::controllers::setup::check_limits(model)?;
        let mut x = start_state(model, &init, &drive);
        let mut sim = Simulation::new(model, drive, init.stuck)?;
        sim.prime(0.0, &x);
        sim.prepare_schedule(&init.steady)?;
        if sim.operation.due_at_start() {
            sim.apply_schedule(0.0, &mut x);
        }
        if s.observer().enabled {
            sim.start_observer(Observer::new(s)?, 0.0, &x);
        }
        let scales = model.nominal_scales();
        let method = choose_method(model, &x, &scales, |x, dx| sim.rhs(0.0, x, dx))?;
        let opts = Options {
            method,
            rtol: s.simulation().rtol,
            atol: s.simulation().atol,
            abs_scale: scales,
            h0: 1e-5,
            h_max: s
                .simulation()
                .max_step_s
                .unwrap_or_else(|| method.default_max_step()),
            max_steps: solver::MAX_RUN_STEPS,
            output_interval: s.simulation().output_interval_s,
            // `auto` on BS3 watches its own step: a model that gets stiff under way (a
            // contact damper clipped at the start, say) switches to ROS34PW2.
            switch_when_stiff: s.simulation().method == solver::Method::Auto,
        };
        Ok(Stepper {
            sim,
            x,
            t: 0.0,
            opts,
            integrator: None,
            cache: solver::SolverCache::default(),
            stats: Stats::default(),
            wall: start.elapsed(),
            steady: init.steady,
            eval_budget: u64::MAX,
        })
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state vector (names: `model.plan().state_name(i)`).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The live measurements at the current state (noise-free, unsampled).
    pub fn measurements(&self) -> Measurements {
        self.sim.measurements(self.t, &self.x)
    }

    /// Advances to `t` (≥ the current time); `progress` receives the simulated time.
    pub fn advance_to(&mut self, t: f64, progress: impl FnMut(f64)) -> Result<(), SimError> {
        if t <= self.t {
            return Ok(());
        }
        let duration = self.sim.model.params().simulation().duration_s;
        if t > duration * (1.0 + 1e-9) {
            // The rows, the schedule and the metrics window are the scenario's; a run past
            // its end would also grow its rows without bound.
            return Err(SimError::BeyondDuration {
                requested_s: t,
                duration_s: duration,
            });
        }
        let start = std::time::Instant::now();
        let run = match &mut self.integrator {
            Some(run) => run,
            None => {
                let mut run = Integrator::new(
                    &mut self.sim,
                    self.t,
                    &self.x,
                    &self.opts,
                    std::mem::take(&mut self.cache),
                );
                run.set_evaluation_budget(self.eval_budget);
                self.integrator.insert(run)
            }
        };
        let before = run.stats();
        let outcome = run.advance_to(&mut self.sim, t, progress);
        self.wall += start.elapsed();
        if let Err(e) = outcome {
            // As before the integrator was kept: the failing call's work is not counted,
            // and a next call starts afresh at the last time reached.
            if let Some(run) = self.integrator.take() {
                self.cache = run.into_cache();
            }
            accumulate(&mut self.stats, &before);
            return Err(e.into());
        }
        if before.implicit_from_s.is_none() && run.stats().implicit_from_s.is_some() {
            // The rest of the run steps implicitly, and a restart after a failure too;
            // the implicit method's longer default step applies from the next call on.
            self.opts.method = solver::Method::Ros34pw2;
            if self.sim.model.params().simulation().max_step_s.is_none() {
                self.opts.h_max = solver::Method::Ros34pw2.default_max_step();
                run.set_max_step(self.opts.h_max);
            }
        }
        self.x.copy_from_slice(run.state());
        self.t = t;
        Ok(())
    }

    /// Holds the rotary-speed set point at `omega` (rad/s) from now on: a step, as an
    /// operator's new set point (a `[[schedule]]` entry ramps instead).
    pub fn set_rotary_speed(&mut self, omega: f64) {
        self.sim.operation.omega = crate::operations::Ramp::constant(omega);
        self.sim.held = None;
        self.changed();
    }

    /// The caller changed the system: the integrator takes its derivative anew.
    fn changed(&mut self) {
        if let Some(run) = &mut self.integrator {
            run.system_changed();
        }
    }

    /// Watches the run from now on: `hook` receives each new row and the events so far, and
    /// may add schedule entries (set points, a drive switch) (applied as events, as the same entries in the scenario's
    /// `[[schedule]]` would be: a run of the scenario with [`live_entries`](Self::live_entries)
    /// added repeats this one) or stop the run. A live front end paces and steers a run
    /// through it, inside one [`advance_to`](Self::advance_to).
    pub fn watch(&mut self, hook: super::LiveHook) {
        self.sim.live = Some(hook);
    }

    /// The schedule entries the watcher added, in the order it gave them.
    pub fn live_entries(&self) -> &[crate::scenario::ScheduleEntry] {
        &self.sim.live_entries
    }

    /// Replaces the drive's law by `controller` from now on (the scenario's drive must act
    /// through the DC motor). The first update is at the current time.
    pub fn set_controller(
        &mut self,
        controller: Box<dyn crate::controllers::Controller>,
    ) -> Result<(), SimError> {
        let period = controller.period_s();
        if !(period.is_finite() && period >= MIN_CONTROLLER_PERIOD_S) {
            return Err(SimError::ControllerPeriod { period_s: period });
        }
        if !self.sim.model.params().drive().uses_motor() {
            return Err(SimError::ControllerNeedsMotor {
                drive: self.sim.model.params().drive().name(),
                motor_kinds: crate::drives::DriveSpec::motor_kinds(),
            });
        }
        self.sim.custom = Some(controller);
        self.sim.drive_period = Some(period);
        self.sim.held = None;
        self.sim.next_update = self.t;
        let x = self.x.clone();
        self.sim.update_drive(self.t, &x);
        self.changed();
        Ok(())
    }

    /// The run's result: rows, events, metrics over the scenario's window, the observer's
    /// scores, the solver's figures.
    pub fn finish(mut self) -> RunResult {
        // The last row is at the end of the run, also when the output interval does not
        // divide the run's length.
        if self.sim.rows.last().is_some_and(|r| r[0] < self.t) {
            let x = self.x.clone();
            self.sim.output(self.t, &x);
        }
        let model = self.sim.model.clone();
        let s = model.params();
        if self.sim.observer.is_some() {
            observer_score::fill_truth_at_lag(&mut self.sim.rows);
        }
        let metrics = self.sim.acc.finish(self.t, &self.sim.rows);
        let observer = self.sim.observer.as_ref().map(|o| {
            let mut score = observer_score::score(
                &model,
                &self.sim.rows,
                &self.sim.events,
                metrics.window_start_s,
            );
            let names = o.fit_names();
            score.fitted_parameters = observer_score::named_parameters(
                &model,
                &self.sim.rows,
                &names,
                &o.estimates.fitted[..names.len()],
            );
            score
        });
        let wall = self.wall.as_secs_f64();
        let mut stats = self.stats;
        if let Some(run) = &self.integrator {
            accumulate(&mut stats, &run.stats());
        }
        RunResult {
            rows: std::mem::take(&mut self.sim.rows),
            events: std::mem::take(&mut self.sim.events),
            observer_inputs: std::mem::take(&mut self.sim.observer_inputs),
            autodriller: self.sim.operation.autodriller,
            observer,
            metrics,
            solver: SolverReport {
                method: self.opts.method.describe(),
                rtol: s.simulation().rtol,
                atol: s.simulation().atol,
                states: model.n_states(),
                steps: stats.steps,
                rejected_steps: stats.rejected,
                rhs_evals: stats.rhs_evals,
                events: stats.events,
                jacobians: stats.jacobians,
                reused_matrices: stats.reused_matrices,
                implicit_from_s: stats.implicit_from_s,
                factorizations: stats.factorizations,
                linear_solves: stats.linear_solves,
                bandwidth: stats.bandwidth,
                wall_s: wall,
                simulated_s: self.t,
                real_time_factor: self.t / wall.max(1e-9),
            },
            steady: self.steady,
        }
    }
}

/// Adds the work of `part` to `total`.
fn accumulate(total: &mut Stats, part: &Stats) {
    total.steps += part.steps;
    total.rejected += part.rejected;
    total.rhs_evals += part.rhs_evals;
    total.events += part.events;
    total.jacobians += part.jacobians;
    total.reused_matrices += part.reused_matrices;
    total.factorizations += part.factorizations;
    total.linear_solves += part.linear_solves;
    if part.bandwidth != (0, 0) {
        total.bandwidth = part.bandwidth;
    }
    if let Some(at) = part.implicit_from_s {
        total.implicit_from_s.get_or_insert(at);
    }
}
