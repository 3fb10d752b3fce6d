//! The step loop shared by the methods, the [`Integrator`]: the explicit pairs
//! Dormand–Prince 5(4) and Bogacki–Shampine 3(2) (`explicit.rs`) and the Rosenbrock–W method
//! ROS34PW2 (`rosw.rs`), with dense output, PI step control, and event location by the
//! Illinois method on the dense output.

use super::explicit::{self, ExplicitTableau, Terms, BS3, DOPRI5, MAX_STAGES};
use super::jacobian::{detect_pattern, BandJacobian};
use super::rosw::{Implicit, Work};
use super::{Crossing, HybridSystem};

/// The integration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// `bs3` up to [`AUTO_IMPLICIT_STATES`] states, `ros34pw2` above: the faster of the two
    /// on Fig. 10 at each segment count (docs/solver.md, measured); `ros34pw2` also on a
    /// smaller model whose fastest rate exceeds [`AUTO_IMPLICIT_RATE`] (`sim::Stepper`
    /// judges it).
    #[default]
    Auto,
    /// Dormand–Prince 5(4), 6 evaluations a step, 4th-order dense output.
    Dopri5,
    /// Bogacki–Shampine 3(2), 3 evaluations a step, cubic Hermite dense output: the larger
    /// stability region per evaluation, for problems whose step is stability-bound.
    Bs3,
    /// ROS34PW2, a linearly implicit Rosenbrock–W method of order 3(2): 4 evaluations and
    /// 5 banded solves a step (the fifth filters the error estimate), L-stable, cubic Hermite dense output. Its step is set by
    /// accuracy alone, whatever the segment count.
    Ros34pw2,
}

/// Above this many states `auto` takes the implicit method: at 1/10/10 (95 states) the
/// two cost the same, at 1/15/15 (135) ROS34PW2 is faster, and the gap grows with the
/// segment count (docs/solver.md).
pub const AUTO_IMPLICIT_STATES: usize = 120;

/// The step limit of a run (`sim::Stepper`); the scenario's validation and the method
/// choice refuse a run that would need more before it starts.
pub const MAX_RUN_STEPS: u64 = 200_000_000;

/// Up to [`AUTO_IMPLICIT_STATES`] states `auto` still takes the implicit method when the
/// Jacobian's largest eigenvalue modulus exceeds this (1/s). BS3 is stable for |hλ| up to
/// about 2.5 on the negative real axis, so at this rate its step is held below about
/// 0.12 ms: over four times the steps of Fig. 10 at 1/10/10 (|λ| ≈ 4600 1/s), where the two
/// methods cost the same and ROS34PW2's step, set by accuracy, hardly depends on |λ|. Very
/// short segments (a drill pipe of a few metres in ten segments) reach 10⁶ 1/s.
pub const AUTO_IMPLICIT_RATE: f64 = 2e4;

impl Method {
    /// The method `auto` stands for on a system of n states, judged by the state count
    /// alone; any other method itself.
    pub fn resolve(self, n: usize) -> Method {
        match self {
            Method::Auto if n > AUTO_IMPLICIT_STATES => Method::Ros34pw2,
            Method::Auto => Method::Bs3,
            m => m,
        }
    }

    /// The stability interval on the negative real axis of an explicit method, the ρ in
    /// `h |λ| ≤ ρ` (its stability polynomial's real root): 2.51 for BS3 (every 3-stage
    /// order-3 method), 3.31 for Dopri5. None for the others. A step on a stiff system is
    /// held to ρ / |λ|_max at best (complex eigenvalues allow less).
    pub fn stability_interval(self) -> Option<f64> {
        match self {
            Method::Bs3 => Some(2.51),
            Method::Dopri5 => Some(3.31),
            _ => None,
        }
    }

    /// The largest step the method takes unless told otherwise (s): 1 ms for the explicit
    /// pairs (shorter than any stick or lift-off worth locating, and near their stability
    /// limit anyway), 5 ms for ROS34PW2, whose step accuracy alone sets (a stuck bit or a
    /// steady string is stepped at the bound).
    pub fn default_max_step(self) -> f64 {
        match self {
            Method::Ros34pw2 => 5e-3,
            _ => 1e-3,
        }
    }

    /// The method's name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Dopri5 => "dopri5",
            Method::Bs3 => "bs3",
            Method::Ros34pw2 => "ros34pw2",
        }
    }

    /// The method in words.
    pub fn describe(self) -> &'static str {
        match self {
            Method::Auto => {
                "auto (bs3 up to 120 states and a fastest rate up to 2e4 1/s, ros34pw2 otherwise)"
            }
            Method::Dopri5 => "dopri5 (Dormand–Prince 5(4), dense output, event location)",
            Method::Bs3 => "bs3 (Bogacki–Shampine 3(2), Hermite dense output, event location)",
            Method::Ros34pw2 => {
                "ros34pw2 (Rosenbrock–W 3(2), banded difference Jacobian, Hermite dense output, event location)"
            }
        }
    }
}

/// Integrator settings.
#[derive(Clone, Debug)]
pub struct Options {
    /// The method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance of state i is `atol * abs_scale[i]`.
    pub atol: f64,
    /// Scale of each state for the absolute tolerance.
    pub abs_scale: Vec<f64>,
    /// First step (s).
    pub h0: f64,
    /// Largest step (s).
    pub h_max: f64,
    /// Step limit.
    pub max_steps: u64,
    /// Interval of calls to `output` (from t0, including t0 and t_end).
    pub output_interval: f64,
    /// An explicit method switches to ROS34PW2 for the rest of the call when its mean
    /// step over 2000 steps falls below a quarter of what `auto` holds it to (ρ over
    /// [`AUTO_IMPLICIT_RATE`]): `auto`'s guard for a model that gets stiff only once under
    /// way. Off, such a run goes on, or stops when its projected steps pass twice
    /// `max_steps` ([`SolveError::TooMuchWork`]).
    pub switch_when_stiff: bool,
}

/// Work done by one integration.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations (those of the difference Jacobians included).
    pub rhs_evals: u64,
    /// Located events.
    pub events: u64,
    /// Difference Jacobians (implicit method).
    pub jacobians: u64,
    /// Switches of the dynamics served by the matrix kept for the new switching state
    /// instead of a new Jacobian (implicit method).
    pub reused_matrices: u64,
    /// LU factorizations of the iteration matrix (implicit method).
    pub factorizations: u64,
    /// Solves with the LU (implicit method).
    pub linear_solves: u64,
    /// The iteration matrix's sub- and superdiagonals (implicit method).
    pub bandwidth: (usize, usize),
    /// When an explicit method switched to the implicit one (`switch_when_stiff`).
    pub implicit_from_s: Option<f64>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
/// Why an integration stopped; each names the time.
#[non_exhaustive]
pub enum SolveError {
    #[error("the solution became non-finite at t = {t:.6} s in state '{state}' (step {h:.3e} s); the model blew up there")]
    /// A state became non-finite.
    NonFinite {
        /// Time (s).
        t: f64,
        /// Step (s).
        h: f64,
        /// The state's name.
        state: String,
    },
    #[error("the simulation ran away at t = {t:.6} s: {what}")]
    /// A speed passed the runaway bound.
    Runaway {
        /// Time (s).
        t: f64,
        /// What ran away.
        what: String,
    },
    #[error("the run was stopped at t = {t:.6} s")]
    /// A live run's watcher stopped it.
    Stopped {
        /// Time (s).
        t: f64,
    },
    #[error("the controller failed at t = {t:.6} s: {message}")]
    /// A user controller returned an error.
    ControllerFailed {
        /// Time (s).
        t: f64,
        /// Its message.
        message: String,
    },
    #[error("the bit law '{law}' failed at t = {t:.6} s: {message}")]
    /// A user's bit–rock law reported a failure.
    BitLawFailed {
        /// Time (s).
        t: f64,
        /// The law's registered name.
        law: String,
        /// Its message.
        message: String,
    },
    #[error("the step size collapsed to {h:.3e} s at t = {t:.6} s; state '{state}' limits it")]
    /// The step fell below the smallest the time allows.
    StepCollapse {
        /// Time (s).
        t: f64,
        /// Step (s).
        h: f64,
        /// The state that limits it.
        state: String,
    },
    #[error(
        "at t = {t:.6} s the steps average {mean_step:.2e} s: the run would take about {projected:.1e} steps, beyond {limit:.0e}{}",
        if *explicit { "; the model is too stiff for an explicit method: use method = \"auto\" or \"ros34pw2\" (docs/solver.md), or shorten the run" } else { "; loosen the tolerance or shorten the run (docs/solver.md)" }
    )]
    /// The work watch's projection of the run's steps passed twice the step limit: stopped
    /// early instead of after minutes.
    TooMuchWork {
        /// Time (s).
        t: f64,
        /// Mean step over the last window (s).
        mean_step: f64,
        /// Projected steps of the whole run.
        projected: f64,
        /// The step limit.
        limit: u64,
        /// Whether the method was explicit.
        explicit: bool,
    },
    #[error(
        "more than {steps} steps by t = {t:.6} s; raise the step limit or loosen the tolerance"
    )]
    /// The step limit was reached.
    TooManySteps {
        /// Time (s).
        t: f64,
        /// The limit.
        steps: u64,
    },
    #[error(
        "at t = {t:.6} s the run has made {evaluations} evaluations of the model and would make about {projected:.1e} by its end, beyond its budget of {budget}"
    )]
    /// The caller's budget of right-hand-side evaluations
    /// ([`Integrator::set_evaluation_budget`]) was spent, or would be at the pace of a
    /// crawl.
    OverBudget {
        /// Time (s).
        t: f64,
        /// Evaluations so far (the difference Jacobians' included).
        evaluations: u64,
        /// Evaluations projected to the end of the call.
        projected: f64,
        /// The budget.
        budget: u64,
    },
}

/// The dense output of the last step that needed one, on [t0, t0 + h].
struct Dense {
    t0: f64,
    h: f64,
    r: [Vec<f64>; 5],
}

impl Dense {
    #[inline]
    fn eval(&self, t: f64, out: &mut [f64]) {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let [r1, r2, r3, r4, r5] = &self.r;
        for i in 0..out.len() {
            out[i] = r1[i] + s * (r2[i] + s1 * (r3[i] + s * (r4[i] + s1 * r5[i])));
        }
    }
}

/// Advances `sys` from (t0, x) to t_end; `x` holds the final state on return.
/// `progress` is called now and then with the current time.
pub fn integrate<S: HybridSystem>(
    sys: &mut S,
    t0: f64,
    x: &mut [f64],
    t_end: f64,
    opts: &Options,
    progress: impl FnMut(f64),
) -> Result<Stats, SolveError> {
    integrate_with(
        sys,
        t0,
        x,
        t_end,
        opts,
        &mut SolverCache::default(),
        progress,
    )
}

/// What the implicit method keeps between integrations of one system: the Jacobian's
/// pattern, order, band and column groups, found once (n evaluations) instead of at every
/// call of [`integrate_with`] or every [`Integrator`].
#[derive(Default)]
pub struct SolverCache {
    implicit: Option<Box<Implicit>>,
}

/// [`integrate`], keeping the implicit method's set-up in `cache` for the next call on the
/// same system. Each call is a new [`Integrator`]: the first step, the derivative and the
/// Jacobian are taken afresh (the caller may have changed the system in between).
pub fn integrate_with<S: HybridSystem>(
    sys: &mut S,
    t0: f64,
    x: &mut [f64],
    t_end: f64,
    opts: &Options,
    cache: &mut SolverCache,
    progress: impl FnMut(f64),
) -> Result<Stats, SolveError> {
    let mut run = Integrator::new(sys, t0, x, opts, std::mem::take(cache));
    let outcome = run.advance_to(sys, t_end, progress);
    if outcome.is_ok() {
        x.copy_from_slice(run.state());
    }
    let stats = run.stats();
    *cache = run.into_cache();
    outcome.map(|()| stats)
}

/// How the steps are taken.
enum Scheme {
    /// An explicit pair, by its tableau.
    Explicit(&'static ExplicitTableau),
    /// ROS34PW2 with its Jacobian, LU and kept matrices.
    Implicit(Box<Implicit>),
}

/// The explicit pair's tableau of a method; None for the implicit one.
fn explicit_tableau(method: Method) -> Option<&'static ExplicitTableau> {
    match method {
        Method::Dopri5 => Some(&DOPRI5),
        Method::Bs3 | Method::Auto => Some(&BS3),
        Method::Ros34pw2 => None,
    }
}

/// An integration under way. [`advance_to`](Self::advance_to) may be called again and
/// again: each call stops exactly at its end time, and the next goes on from there with
/// what the steps so far left: the step size proposed before that stop, the derivative at
/// the current state (first same as last), the implicit method's matrices, the output
/// times, the work watch and the counts. So a run in many short calls takes about the
/// steps of one. After a change to the system between calls,
/// [`system_changed`](Self::system_changed) has the next call take the derivative, the
/// event functions and the Jacobian anew.
pub struct Integrator {
    opts: Options,
    /// Absolute tolerance of each state.
    atol: Vec<f64>,
    method: Method,
    scheme: Scheme,
    /// The PI controller's β and exponent for the method.
    beta: f64,
    expo: f64,
    facold: f64,
    rejected_last: bool,
    t: f64,
    /// The next step, as the controller proposes it (before the end time or `h_max` cut it).
    h: f64,
    y: Vec<f64>,
    ynew: Vec<f64>,
    tmp: Vec<f64>,
    /// The last step's error estimate.
    err: Vec<f64>,
    /// The stages; k[0] = f(t, y), the last step's f at its end.
    k: [Vec<f64>; MAX_STAGES],
    /// f at the end of the step just taken.
    k_end: Vec<f64>,
    dense: Dense,
    g_old: Vec<f64>,
    g_new: Vec<f64>,
    g_tmp: Vec<f64>,
    te_of: Vec<f64>,
    hit: Vec<bool>,
    /// Output times are `out_origin + k · output_interval`; the next is k = `n_out`.
    out_origin: f64,
    n_out: u64,
    /// The implicit method's set-up held while an explicit pair steps, for a switch.
    spare: Option<Box<Implicit>>,
    work: Work,
    stats: Stats,
    watch: WorkWatch,
    /// Right-hand-side evaluations allowed ([`Self::set_evaluation_budget`]), and the time
    /// and evaluations at the last look.
    eval_budget: u64,
    budget_mark: (f64, u64),
    /// The simulated time between looks at the budget (a hundredth of the first call's
    /// span; NaN until then).
    budget_span: f64,
    /// Where the budget's looks began (the integration's start).
    budget_start: f64,
    system_changed: bool,
}

impl Integrator {
    /// Starts at (t0, x): evaluates f there (and sets up the implicit method unless `cache`
    /// holds its set-up for this system), the event functions, and writes the first output.
    pub fn new<S: HybridSystem>(
        sys: &mut S,
        t0: f64,
        x: &[f64],
        opts: &Options,
        cache: SolverCache,
    ) -> Self {
        let n = sys.dim();
        let ne = sys.n_events();
        let method = opts.method.resolve(n);
        let (beta, expo) = step_control(method);
        let z = || vec![0.0; n];
        let mut y = z();
        y.copy_from_slice(x);
        let mut run = Integrator {
            opts: opts.clone(),
            atol: (0..n).map(|i| opts.atol * opts.abs_scale[i]).collect(),
            method,
            scheme: Scheme::Explicit(&BS3),
            beta,
            expo,
            facold: 1e-4,
            rejected_last: false,
            t: t0,
            h: opts.h0.min(opts.h_max).max(1e-12),
            y,
            ynew: z(),
            tmp: z(),
            err: z(),
            k: std::array::from_fn(|_| z()),
            k_end: z(),
            dense: Dense {
                t0,
                h: 1.0,
                r: std::array::from_fn(|_| z()),
            },
            g_old: vec![0.0; ne],
            g_new: vec![0.0; ne],
            g_tmp: vec![0.0; ne],
            te_of: vec![0.0; ne],
            hit: vec![false; ne],
            out_origin: t0,
            n_out: 1,
            spare: cache.implicit,
            work: Work::default(),
            stats: Stats::default(),
            watch: WorkWatch::new(t0),
            eval_budget: u64::MAX,
            budget_mark: (t0, 0),
            budget_span: f64::NAN,
            budget_start: t0,
            system_changed: false,
        };
        sys.rhs(t0, &run.y, &mut run.k[0]);
        run.stats.rhs_evals += 1;
        run.start_scheme(sys);
        sys.events(t0, &run.y, &mut run.g_old, true);
        sys.output(t0, &run.y);
        run
    }

    /// Advances to `t_end`, stopping exactly there; `progress` is called now and then with
    /// the current time, and at the end.
    pub fn advance_to<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        mut progress: impl FnMut(f64),
    ) -> Result<(), SolveError> {
        let span = (t_end - self.t).max(1e-300);
        let mut last_progress = self.t;
        while self.t < t_end {
            if self.step_toward(sys, t_end)? && self.t - last_progress > 0.01 * span {
                progress(self.t);
                last_progress = self.t;
            }
        }
        progress(self.t);
        Ok(())
    }

    /// One attempted step toward `t_end` (never past it), for a caller that drives the
    /// integration step by step: true when the step was accepted (the time moved, to the
    /// step's end or to the first event in it, handled there), false when it was rejected
    /// and the next attempt will be smaller. [`Integrator::advance_to`] is this in a loop.
    pub fn step_toward<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        t_end: f64,
    ) -> Result<bool, SolveError> {
        if std::mem::take(&mut self.system_changed) {
            self.restart(sys);
        }
        if self.stats.steps >= self.opts.max_steps {
            return Err(SolveError::TooManySteps {
                t: self.t,
                steps: self.stats.steps,
            });
        }
        self.step(sys, t_end)
    }

    /// The caller changed the system (a set point, a law): the next call takes f, the
    /// event functions and the implicit method's matrices anew, as a new start would.
    pub fn system_changed(&mut self) {
        self.system_changed = true;
    }

    /// Bounds the step from now on.
    pub fn set_max_step(&mut self, h_max: f64) {
        self.opts.h_max = h_max;
    }

    /// Bounds the right-hand-side evaluations (the difference Jacobians' included) of the
    /// whole integration: it stops with [`SolveError::OverBudget`] when they pass `budget`,
    /// or as soon as it crawls (its pace over the last hundredth of the span
    /// [`CRAWL_FACTOR`] times its pace before) at a pace that would pass it by `t_end`. Evaluations rather than steps, since a crawling implicit step costs ten
    /// evaluations and more (rejections, Jacobians) where a smooth one costs four.
    pub fn set_evaluation_budget(&mut self, budget: u64) {
        self.eval_budget = budget;
    }

    /// The time reached.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state at [`time`](Self::time).
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// The method stepping now (`auto` resolved; ROS34PW2 after a switch).
    pub fn method(&self) -> Method {
        self.method
    }

    /// The work done since the start.
    pub fn stats(&self) -> Stats {
        with_work(self.stats, self.work)
    }

    /// The implicit method's set-up, for another integration of the same system.
    pub fn into_cache(self) -> SolverCache {
        let implicit = match self.scheme {
            Scheme::Implicit(imp) => Some(imp),
            Scheme::Explicit(_) => self.spare,
        };
        SolverCache { implicit }
    }

    /// The scheme of `self.method` at the current state: an implicit set-up kept in
    /// `spare` is taken when it is of this system's order (else found: n evaluations, and
    /// allocations, once), reset for the new start.
    fn start_scheme<S: HybridSystem>(&mut self, sys: &mut S) {
        if let Some(tab) = explicit_tableau(self.method) {
            self.scheme = Scheme::Explicit(tab);
            return;
        }
        let n = self.y.len();
        let mut imp = match self.spare.take() {
            Some(imp) if imp.dim() == n => imp,
            _ => {
                let jac = set_up_jacobian(
                    sys,
                    self.t,
                    &self.y,
                    &self.k[0],
                    &self.opts,
                    &mut self.stats,
                );
                Box::new(Implicit::new(jac, n))
            }
        };
        imp.reset();
        self.stats.bandwidth = imp.jac.bandwidths();
        self.scheme = Scheme::Implicit(imp);
    }

    /// After a change to the system: f(t, y), the event functions and the matrices anew.
    fn restart<S: HybridSystem>(&mut self, sys: &mut S) {
        sys.rhs(self.t, &self.y, &mut self.k[0]);
        self.stats.rhs_evals += 1;
        if let Scheme::Implicit(imp) = &mut self.scheme {
            imp.reset();
        }
        sys.events(self.t, &self.y, &mut self.g_old, true);
    }

    /// One attempted step, cut to end at `t_end`. Accepted (true), the integration moves
    /// to its end or to the first event in it, handled there; rejected, the step shrinks.
    fn step<S: HybridSystem>(&mut self, sys: &mut S, t_end: f64) -> Result<bool, SolveError> {
        let proposed = self.h;
        let clipped = self.t + proposed >= t_end;
        let h = if clipped { t_end - self.t } else { proposed }.min(self.opts.h_max);
        let singular = self.attempt(sys, h);
        let err = if singular {
            // The iteration matrix is singular at this step: a smaller one changes it.
            1e6
        } else {
            self.error_norm()
        };
        // Written so that a NaN error rejects.
        let fac = if err <= 1.0 {
            self.accept(sys, h, err, t_end)?
        } else {
            self.reject(sys, h, err)?;
            return Ok(false);
        };
        if clipped && self.t >= t_end && fac <= 1.0 {
            // Cut short only to stop at t_end: the next call resumes at the pace before.
            self.h = self.h.max(proposed);
        }
        Ok(true)
    }

    /// The stages of a step of size h from (t, y): the solution into `ynew`, its error
    /// estimate into `err`, f at its end into `k_end`. True if the implicit method's matrix
    /// was singular.
    fn attempt<S: HybridSystem>(&mut self, sys: &mut S, h: f64) -> bool {
        let t = self.t;
        let tab = match &mut self.scheme {
            Scheme::Implicit(imp) => {
                return imp
                    .step(
                        sys,
                        t,
                        &self.y,
                        &self.k[0],
                        h,
                        &self.opts.abs_scale,
                        &mut self.ynew,
                        &mut self.err,
                        &mut self.k_end,
                        &mut self.tmp,
                        &mut self.work,
                    )
                    .is_err();
            }
            Scheme::Explicit(tab) => *tab,
        };
        let s = tab.stages;
        for i in 1..s {
            let terms = Terms::new(&tab.a[i][..i], self.k.iter().map(Vec::as_slice));
            explicit::stage(&mut self.tmp, &self.y, h, &terms);
            sys.rhs(t + tab.c[i] * h, &self.tmp, &mut self.k[i]);
        }
        let terms = Terms::new(&tab.b[..s], self.k.iter().map(Vec::as_slice));
        explicit::stage(&mut self.ynew, &self.y, h, &terms);
        sys.rhs(t + h, &self.ynew, &mut self.k_end);
        self.stats.rhs_evals += s as u64;
        let mut terms = Terms::new(&tab.e[..s], self.k.iter().map(Vec::as_slice));
        terms.push(tab.e_end, &self.k_end);
        explicit::weighted(&mut self.err, h, &terms);
        false
    }

    /// The RMS of the error estimate over each state's tolerance.
    fn error_norm(&self) -> f64 {
        let n = self.y.len();
        let (ya, yb, e, atol) = (
            &self.y[..n],
            &self.ynew[..n],
            &self.err[..n],
            &self.atol[..n],
        );
        let rtol = self.opts.rtol;
        let scaled = |i: usize| {
            let r = e[i] / (atol[i] + rtol * ya[i].abs().max(yb[i].abs()));
            r * r
        };
        ((0..n).map(scaled).sum::<f64>() / n as f64).sqrt()
    }

    /// The state with the largest scaled error, a non-finite one first: the one that
    /// limits the step.
    fn worst_state(&self) -> usize {
        let rtol = self.opts.rtol;
        (0..self.y.len())
            .map(|i| {
                let r = if self.ynew[i].is_finite() {
                    let r = self.err[i]
                        / (self.atol[i] + rtol * self.y[i].abs().max(self.ynew[i].abs()));
                    r * r
                } else {
                    f64::INFINITY
                };
                (i, r)
            })
            .fold((0, f64::NEG_INFINITY), |a, b| {
                if b.1.is_nan() || b.1 > a.1 {
                    b
                } else {
                    a
                }
            })
            .0
    }

    /// An accepted step of size h: the events in it located, the outputs due written, the
    /// first event handled (or the step's end taken), the next step proposed, the work
    /// looked at. Returns the controller's factor (the step is divided by it).
    fn accept<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        h: f64,
        err: f64,
        t_end: f64,
    ) -> Result<f64, SolveError> {
        let ne = self.g_old.len();
        self.stats.steps += 1;
        let t = self.t;
        let t_new = t + h;
        sys.events(t_new, &self.ynew, &mut self.g_new, true);
        let mut any_hit = false;
        for i in 0..ne {
            self.hit[i] = match sys.crossing(i) {
                // Sign changes between step ends only: an excursion shorter than a step
                // can be missed, which `h_max` bounds.
                Crossing::Falling => self.g_old[i] > 0.0 && self.g_new[i] <= 0.0,
                Crossing::Any => (self.g_old[i] > 0.0) != (self.g_new[i] > 0.0),
            };
            any_hit |= self.hit[i];
        }
        // Dense output only when a step holds an output time or an event.
        let next_out = self.out_time(self.n_out);
        let output_due = next_out <= t_new * (1.0 + 1e-12) && next_out <= t_end * (1.0 + 1e-15);
        if any_hit || output_due {
            self.fill_dense(t, h);
        }
        // Earliest event in (t, t_new].
        let mut first: Option<(usize, f64)> = None;
        for i in (0..ne).filter(|&i| self.hit[i]) {
            let te = locate(
                sys,
                &self.dense,
                i,
                t,
                t_new,
                self.g_old[i],
                self.g_new[i],
                &mut self.tmp,
                &mut self.g_tmp,
            );
            self.te_of[i] = te;
            if first.is_none_or(|(_, tf)| te < tf) {
                first = Some((i, te));
            }
        }
        let t_stop = first.map_or(t_new, |(_, te)| te);
        self.write_outputs(sys, t_stop, t_end);
        match first {
            Some((i, te)) => self.handle_events(sys, i, te)?,
            None => {
                self.t = t_new;
                std::mem::swap(&mut self.y, &mut self.ynew);
                std::mem::swap(&mut self.k[0], &mut self.k_end);
                std::mem::swap(&mut self.g_old, &mut self.g_new);
                sys.accepted(self.t, &self.y);
                if let Some(e) = sys.halt(self.t, &self.y) {
                    return Err(e);
                }
            }
        }
        if let Scheme::Implicit(imp) = &mut self.scheme {
            imp.accepted();
        }
        // PI step control (Gustafsson).
        let fac11 = err.max(1e-10).powf(self.expo);
        let mut fac = (fac11 / self.facold.powf(self.beta) / 0.9).clamp(0.1, 5.0);
        if self.rejected_last {
            fac = fac.max(1.0);
        }
        self.rejected_last = false;
        self.facold = err.max(1e-4);
        self.h = h / fac;
        self.watch_work(sys, t_end)?;
        self.watch_budget(t_end)?;
        Ok(fac)
    }

    /// The output time k.
    fn out_time(&self, k: u64) -> f64 {
        self.out_origin + k as f64 * self.opts.output_interval
    }

    /// The dense output of the step of size h from t, just accepted: the cubic Hermite
    /// and, for DOPRI5, its 4th-order correction.
    fn fill_dense(&mut self, t: f64, h: f64) {
        let n = self.y.len();
        let (y, ynew, k0, k_end) = (
            &self.y[..n],
            &self.ynew[..n],
            &self.k[0][..n],
            &self.k_end[..n],
        );
        let [r0, r1, r2, r3, r4] = &mut self.dense.r;
        let (r0, r1, r2, r3) = (&mut r0[..n], &mut r1[..n], &mut r2[..n], &mut r3[..n]);
        for i in 0..n {
            let dy = ynew[i] - y[i];
            let bspl = h * k0[i] - dy;
            r0[i] = y[i];
            r1[i] = dy;
            r2[i] = bspl;
            r3[i] = dy - h * k_end[i] - bspl;
        }
        // BS3 and ROS34PW2 keep the cubic Hermite (3rd order).
        match explicit_tableau(self.method).and_then(|tab| tab.dense.map(|d| (tab.stages, d))) {
            Some((s, (d, d_end))) => {
                let mut terms = Terms::new(&d[..s], self.k.iter().map(Vec::as_slice));
                terms.push(d_end, &self.k_end);
                explicit::weighted(r4, h, &terms);
            }
            None => r4.fill(0.0),
        }
        self.dense.t0 = t;
        self.dense.h = h;
    }

    /// The outputs due up to t_stop (and not past t_end), from the dense output.
    fn write_outputs<S: HybridSystem>(&mut self, sys: &mut S, t_stop: f64, t_end: f64) {
        while self.n_out as f64 * self.opts.output_interval
            <= (t_stop - self.out_origin) * (1.0 + 1e-12)
            && self.out_time(self.n_out) <= t_end * (1.0 + 1e-15)
        {
            let to = self.out_time(self.n_out).min(t_stop);
            self.dense.eval(to, &mut self.tmp);
            sys.output(to, &self.tmp);
            self.n_out += 1;
        }
    }

    /// The step ends at event i, located at te: the state there, the event and any due at
    /// the same time handled, f and the event functions anew (and the implicit method told).
    fn handle_events<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        i: usize,
        te: f64,
    ) -> Result<(), SolveError> {
        self.dense.eval(te, &mut self.y);
        self.t = te;
        let t = te;
        sys.accepted(t, &self.y);
        if let Some(e) = sys.halt(t, &self.y) {
            return Err(e);
        }
        sys.handle_event(i, t, &mut self.y);
        self.stats.events += 1;
        let mut switched = sys.changes_jacobian(i);
        let mut restructured = sys.changes_structure(i);
        // Events due at the same time (two clocks ticking together): each is handled now,
        // else its function would restart at zero and never cross.
        let tol = 2e-12 * te.abs().max(1.0);
        for j in (0..self.hit.len()).filter(|&j| self.hit[j] && j != i) {
            if self.te_of[j] <= te + tol {
                sys.handle_event(j, t, &mut self.y);
                self.stats.events += 1;
                switched |= sys.changes_jacobian(j);
                restructured |= sys.changes_structure(j);
            }
        }
        if let Scheme::Implicit(imp) = &mut self.scheme {
            imp.switched |= switched;
        }
        sys.rhs(t, &self.y, &mut self.k[0]);
        self.stats.rhs_evals += 1;
        if restructured {
            if let Scheme::Implicit(imp) = &mut self.scheme {
                // A rare event (a drive switching its law): the one place the loop
                // allocates, to find the new pattern and band.
                imp.jac = set_up_jacobian(sys, t, &self.y, &self.k[0], &self.opts, &mut self.stats);
                imp.reset();
                self.stats.bandwidth = imp.jac.bandwidths();
            }
        }
        sys.events(t, &self.y, &mut self.g_old, true);
        Ok(())
    }

    /// At the end of each work window: an explicit pair held far below what `auto` takes
    /// it for switches to ROS34PW2 (`switch_when_stiff`), and a run whose projected steps
    /// pass twice the limit stops.
    fn watch_work<S: HybridSystem>(&mut self, sys: &mut S, t_end: f64) -> Result<(), SolveError> {
        let Some(mean) = self.watch.steady_mean(self.t, &self.stats, self.opts.h_max) else {
            return Ok(());
        };
        let interval = self.method.stability_interval();
        if self.opts.switch_when_stiff
            && interval.is_some_and(|rho| mean < 0.25 * rho / AUTO_IMPLICIT_RATE)
        {
            // Stiff beyond what `auto` takes the explicit pair for (a parameter that makes
            // a mode fast only once the run is under way): the implicit method from here
            // on. Its set-up allocates, once.
            self.method = Method::Ros34pw2;
            (self.beta, self.expo) = step_control(self.method);
            self.start_scheme(sys);
            self.stats.implicit_from_s = Some(self.t);
            return Ok(());
        }
        let projected = self.stats.steps as f64 + (t_end - self.t) / mean.max(1e-300);
        if projected > 2.0 * self.opts.max_steps as f64 {
            return Err(SolveError::TooMuchWork {
                t: self.t,
                mean_step: mean,
                projected,
                limit: self.opts.max_steps,
                explicit: interval.is_some(),
            });
        }
        Ok(())
    }

    /// The evaluation budget: spent, or a crawl — the pace over the last hundredth of the
    /// integration's span [`CRAWL_FACTOR`] times the pace before it — that would spend it by
    /// `t_end`. A pace over simulated time, so that a burst of events lasting milliseconds
    /// is no crawl; relative to the run's own, so that a run costly from its start is held
    /// by the budget alone.
    fn watch_budget(&mut self, t_end: f64) -> Result<(), SolveError> {
        if self.eval_budget == u64::MAX {
            return Ok(());
        }
        let evaluations = self.stats.rhs_evals + self.work.rhs;
        let (t0, e0) = self.budget_mark;
        if self.budget_span.is_nan() {
            self.budget_span = (t_end - t0) / 100.0;
        }
        let spent = evaluations >= self.eval_budget;
        // The window closes after its span of simulated time, or as soon as it has made
        // more evaluations than the run's own pace would make in CRAWL_FACTOR windows (a
        // crawl at microsecond steps would not see its span's end before the budget's).
        let before = e0 as f64 / (t0 - self.budget_start).max(1e-300);
        let fast = t0 > self.budget_start
            && (evaluations - e0) as f64 > CRAWL_FACTOR * before * self.budget_span;
        if !spent && !fast && self.t - t0 < self.budget_span {
            return Ok(());
        }
        self.budget_mark = (self.t, evaluations);
        let rate = (evaluations - e0) as f64 / (self.t - t0).max(1e-300);
        let projected = evaluations as f64 + rate * (t_end - self.t).max(0.0);
        let crawling = t0 > self.budget_start
            && rate > CRAWL_FACTOR * before
            && projected > self.eval_budget as f64;
        if spent || crawling {
            return Err(SolveError::OverBudget {
                t: self.t,
                evaluations,
                projected,
                budget: self.eval_budget,
            });
        }
        Ok(())
    }

    /// A rejected step of size h: the next attempt smaller, or the step-size collapse
    /// reported with the state that limits it.
    fn reject<S: HybridSystem>(&mut self, sys: &mut S, h: f64, err: f64) -> Result<(), SolveError> {
        self.stats.rejected += 1;
        self.rejected_last = true;
        if let Scheme::Implicit(imp) = &mut self.scheme {
            imp.rejected();
        }
        let finite = err.is_finite();
        let fac11 = if finite { err.powf(self.expo) } else { 10.0 };
        self.h = h
            / (fac11 / 0.9)
                .clamp(1.0, 5.0)
                .max(if finite { 1.0 } else { 10.0 });
        let h_min = 1e-14 * self.t.abs().max(1.0);
        if self.h >= h_min {
            return Ok(());
        }
        let (t, h) = (self.t, self.h);
        let state = sys.state_name(self.worst_state());
        Err(if finite {
            SolveError::StepCollapse { t, h, state }
        } else {
            SolveError::NonFinite { t, h, state }
        })
    }
}

/// A run under an evaluation budget crawls when its pace over a hundredth of its span is
/// this many times its pace before: the J well's bit creeping along the stick band's edge
/// (docs/recorded-data.md) made 11.5 M evaluations in the last 26 s of 60 against about
/// 0.25 M in the first 34, some 60 times the pace, and BS3 there stepped at 1 µs against
/// its usual 0.5 ms; the slip phases of a stick-slip cycle run at a few times the stick
/// phases' pace. A window that closes early on its evaluations measures the pace of a
/// burst: one dense enough to make twenty windows' worth counts as a crawl, if the budget
/// could not hold its pace to the end.
pub const CRAWL_FACTOR: f64 = 20.0;

/// Accepted steps between looks at the work: the mean step over the last this many
/// decides a switch to the implicit method and projects the run's steps.
const WORK_WINDOW: u64 = 2000;

/// The mean step over each [`WORK_WINDOW`] accepted steps.
struct WorkWatch {
    /// Time, steps and events at the window's start.
    t: f64,
    steps: u64,
    events: u64,
    last_mean: f64,
}

impl WorkWatch {
    fn new(t: f64) -> Self {
        WorkWatch {
            t,
            steps: 0,
            events: 0,
            last_mean: f64::NAN,
        }
    }

    /// At the end of a window, its mean step if the pace is the step controller's own and
    /// steady; else (mid-window too) None. Steady: within 4× of the last window's, since a
    /// step that keeps shrinking is a blow-up or a collapse, reported as such when it
    /// comes. The controller's own: steps held at `h_max` or cut by events (a fast sampled
    /// drive) say nothing of stiffness.
    fn steady_mean(&mut self, t: f64, st: &Stats, h_max: f64) -> Option<f64> {
        if st.steps - self.steps < WORK_WINDOW {
            return None;
        }
        let mean = (t - self.t) / (st.steps - self.steps) as f64;
        let steady = mean > 0.25 * self.last_mean
            && mean < 4.0 * self.last_mean
            && mean < 0.5 * h_max
            && st.events - self.events < WORK_WINDOW / 4;
        *self = WorkWatch {
            t,
            steps: st.steps,
            events: st.events,
            last_mean: mean,
        };
        steady.then_some(mean)
    }
}

/// The PI controller's β and exponent for a method.
fn step_control(method: Method) -> (f64, f64) {
    // PI exponent 1/(q + 1) − 0.75 β, q the order of the embedded error estimate.
    // β damps the step-size oscillation at the stability limit, where this model runs
    // (measured on Fig. 10: DOPRI5 rejects 15 % of its steps with the classic β = 0.04 and
    // 3 % with 0.08; BS3 is best near 0.1).
    // The implicit method's step is accuracy-bound: the classic β = 0.04.
    let beta = match method {
        Method::Bs3 | Method::Auto => 0.10,
        Method::Dopri5 => 0.08,
        Method::Ros34pw2 => 0.04,
    };
    let q1 = if method == Method::Dopri5 {
        0.2
    } else {
        1.0 / 3.0
    };
    (beta, q1 - beta * 0.75)
}

/// The implicit method's Jacobian set-up at (t, y), f(t, y) = f0: the pattern by
/// differences (n evaluations) joined with the system's structure, ordered and banded.
fn set_up_jacobian<S: HybridSystem>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    opts: &Options,
    st: &mut Stats,
) -> BandJacobian {
    let seen = detect_pattern(y, &opts.abs_scale, f0, |x, dx| sys.rhs(t, x, dx));
    st.rhs_evals += y.len() as u64;
    let structure = sys.jacobian_structure();
    BandJacobian::new(&seen, structure.as_ref(), &opts.abs_scale)
}

fn with_work(mut st: Stats, work: Work) -> Stats {
    st.rhs_evals += work.rhs;
    st.jacobians = work.jacobians;
    st.reused_matrices = work.reused;
    st.factorizations = work.factorizations;
    st.linear_solves = work.solves;
    st
}

/// Time of the zero of event function i in (ta, tb], by the Illinois variant of regula
/// falsi on the dense output; returns a time at or just after the crossing.
#[allow(clippy::too_many_arguments)]
fn locate<S: HybridSystem>(
    sys: &mut S,
    dense: &Dense,
    i: usize,
    mut ta: f64,
    mut tb: f64,
    mut ga: f64,
    mut gb: f64,
    xbuf: &mut [f64],
    gbuf: &mut [f64],
) -> f64 {
    let tol = 1e-12 * tb.abs().max(1.0);
    let crossed = |g: f64, ga0: f64| if ga0 > 0.0 { g <= 0.0 } else { g > 0.0 };
    let ga0 = ga;
    let mut side = 0i8;
    for _ in 0..100 {
        if tb - ta <= tol {
            break;
        }
        let mut tm = (ta * gb - tb * ga) / (gb - ga);
        if !(tm > ta && tm < tb) {
            tm = 0.5 * (ta + tb);
        }
        dense.eval(tm, xbuf);
        sys.events(tm, xbuf, gbuf, false);
        let gm = gbuf[i];
        if crossed(gm, ga0) {
            tb = tm;
            gb = gm;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            ta = tm;
            ga = gm;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    tb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stability_intervals_are_the_real_roots_of_the_stability_polynomials() {
        // R(z) = 1 + z + z²/2 + z³/6 for BS3; Dopri5's R(z) = Σ_{k≤5} z^k/k! + z⁶/600.
        let bs3 = |z: f64| 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0;
        let dopri5 = |z: f64| {
            (0..=5)
                .map(|k| z.powi(k) / (1..=k).product::<i32>() as f64)
                .sum::<f64>()
                + z.powi(6) / 600.0
        };
        for (m, r) in [
            (Method::Bs3, &bs3 as &dyn Fn(f64) -> f64),
            (Method::Dopri5, &dopri5),
        ] {
            let rho = m.stability_interval().unwrap();
            assert!(
                r(-rho + 0.01).abs() < 1.0 && r(-rho - 0.01).abs() > 1.0,
                "{m:?}"
            );
        }
        assert_eq!(Method::Ros34pw2.stability_interval(), None);
    }

    #[test]
    fn method_names_are_the_scenario_keys() {
        for m in [Method::Auto, Method::Dopri5, Method::Bs3, Method::Ros34pw2] {
            let v = toml::Value::try_from(m).unwrap();
            assert_eq!(v.as_str(), Some(m.name()));
        }
    }
}
