//! The step loop shared by the methods: Dormand–Prince 5(4) and Bogacki–Shampine 3(2)
//! (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–II.6 and the DOPRI5 code) and the
//! Rosenbrock–W method ROS34PW2 (`rosw.rs`), with dense output, PI step control, and event
//! location by the Illinois method on the dense output.

use super::jacobian::{detect_pattern, BandJacobian};
use super::rosw::{Implicit, Work};
use super::{Crossing, HybridSystem};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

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
}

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

/// out = y + h Σ a_j k_j. The slices are cut to one length first, so the loop runs
/// without bounds checks.
#[inline(always)]
fn stage<const K: usize>(out: &mut [f64], y: &[f64], h: f64, ks: [&[f64]; K], a: [f64; K]) {
    let n = out.len();
    let y = &y[..n];
    let ks = ks.map(|k| &k[..n]);
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..K {
            s += a[j] * ks[j][i];
        }
        out[i] = y[i] + h * s;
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

/// What the implicit method keeps between calls of [`integrate_with`] on one system: the
/// Jacobian's pattern, order, band and column groups, found once (n evaluations) instead
/// of at every call — a step API advanced in short intervals would pay them each time.
#[derive(Default)]
pub struct SolverCache {
    implicit: Option<Implicit>,
}

/// [`integrate`], keeping the implicit method's set-up in `cache` for the next call on the
/// same system. The Jacobian itself is taken afresh at each call's start (the caller may
/// have changed the system in between).
pub fn integrate_with<S: HybridSystem>(
    sys: &mut S,
    t0: f64,
    x: &mut [f64],
    t_end: f64,
    opts: &Options,
    cache: &mut SolverCache,
    mut progress: impl FnMut(f64),
) -> Result<Stats, SolveError> {
    let n = sys.dim();
    let mut method = opts.method.resolve(n);
    let ne = sys.n_events();
    let mut st = Stats::default();
    let z = || vec![0.0; n];
    let (mut k1, mut k2, mut k3, mut k4, mut k5, mut k6, mut k7) =
        (z(), z(), z(), z(), z(), z(), z());
    let (mut y, mut ynew, mut tmp) = (z(), z(), z());
    let mut dense = Dense {
        t0,
        h: 1.0,
        r: [z(), z(), z(), z(), z()],
    };
    let mut g_old = vec![0.0; ne];
    let mut g_new = vec![0.0; ne];
    let mut te_of = vec![0.0; ne];
    let mut g_tmp = vec![0.0; ne];
    let mut hit = vec![false; ne];
    let atol: Vec<f64> = (0..n).map(|i| opts.atol * opts.abs_scale[i]).collect();
    let atol = &atol[..n];
    let mut rosw = method == Method::Ros34pw2;
    let mut errv = if rosw { z() } else { vec![] };
    let mut work = Work::default();
    let (mut beta, mut expo) = step_control(method);
    y.copy_from_slice(x);
    let mut t = t0;
    sys.rhs(t, &y, &mut k1);
    st.rhs_evals += 1;
    let mut implicit = if rosw {
        Some(start_implicit(cache, sys, t, &y, &k1, opts, &mut st))
    } else {
        None
    };
    let mut watch = WorkWatch::new(t);
    sys.events(t, &y, &mut g_old, true);
    sys.output(t, &y);
    let mut n_out: u64 = 1;
    let out_time = |k: u64| t0 + k as f64 * opts.output_interval;
    let mut h = opts.h0.min(opts.h_max).max(1e-12);
    let mut facold: f64 = 1e-4;
    let mut rejected_last = false;
    let mut last_progress = t;
    let span = (t_end - t0).max(1e-300);

    while t < t_end {
        if st.steps >= opts.max_steps {
            return Err(SolveError::TooManySteps { t, steps: st.steps });
        }
        let last = t + h >= t_end;
        if last {
            h = t_end - t;
        }
        h = h.min(opts.h_max);
        // Stages.
        let bs3 = method == Method::Bs3;
        let mut singular = false;
        if let Some(imp) = implicit.as_mut() {
            singular = imp
                .step(
                    sys,
                    t,
                    &y,
                    &k1,
                    h,
                    &opts.abs_scale,
                    &mut ynew,
                    &mut errv,
                    &mut k7,
                    &mut tmp,
                    &mut work,
                )
                .is_err();
        } else if bs3 {
            stage(&mut tmp, &y, h, [&k1], [0.5]);
            sys.rhs(t + 0.5 * h, &tmp, &mut k2);
            stage(&mut tmp, &y, h, [&k2], [0.75]);
            sys.rhs(t + 0.75 * h, &tmp, &mut k3);
            stage(
                &mut ynew,
                &y,
                h,
                [&k1, &k2, &k3],
                [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
            );
            sys.rhs(t + h, &ynew, &mut k7);
            st.rhs_evals += 3;
        } else {
            stage(&mut tmp, &y, h, [&k1], [A21]);
            sys.rhs(t + C2 * h, &tmp, &mut k2);
            stage(&mut tmp, &y, h, [&k1, &k2], [A31, A32]);
            sys.rhs(t + C3 * h, &tmp, &mut k3);
            stage(&mut tmp, &y, h, [&k1, &k2, &k3], [A41, A42, A43]);
            sys.rhs(t + C4 * h, &tmp, &mut k4);
            stage(&mut tmp, &y, h, [&k1, &k2, &k3, &k4], [A51, A52, A53, A54]);
            sys.rhs(t + C5 * h, &tmp, &mut k5);
            stage(
                &mut tmp,
                &y,
                h,
                [&k1, &k2, &k3, &k4, &k5],
                [A61, A62, A63, A64, A65],
            );
            sys.rhs(t + h, &tmp, &mut k6);
            stage(
                &mut ynew,
                &y,
                h,
                [&k1, &k3, &k4, &k5, &k6],
                [A71, A73, A74, A75, A76],
            );
            sys.rhs(t + h, &ynew, &mut k7);
            st.rhs_evals += 6;
        }
        let hs = h;
        let (ya, yb, k1s, k2s, k3s, k4s, k5s, k6s, k7s) = (
            &y[..n],
            &ynew[..n],
            &k1[..n],
            &k2[..n],
            &k3[..n],
            &k4[..n],
            &k5[..n],
            &k6[..n],
            &k7[..n],
        );
        let errs = &errv[..];
        let err_of = |i: usize| {
            let e = if rosw {
                errs[i]
            } else if bs3 {
                // b − b* of Bogacki–Shampine 3(2); k7 holds the FSAL stage f(t + h, y₁).
                hs * (-5.0 / 72.0 * k1s[i] + 1.0 / 12.0 * k2s[i] + 1.0 / 9.0 * k3s[i]
                    - 0.125 * k7s[i])
            } else {
                hs * (E1 * k1s[i]
                    + E3 * k3s[i]
                    + E4 * k4s[i]
                    + E5 * k5s[i]
                    + E6 * k6s[i]
                    + E7 * k7s[i])
            };
            let r = e / (atol[i] + opts.rtol * ya[i].abs().max(yb[i].abs()));
            r * r
        };
        let mut err = ((0..n).map(err_of).sum::<f64>() / n as f64).sqrt();
        if singular {
            // The iteration matrix is singular at this step: a smaller one changes it.
            err = 1e6;
        }
        let finite = err.is_finite();
        let h_min = 1e-14 * t.abs().max(1.0);
        if err <= 1.0 {
            st.steps += 1;
            let t_new = t + h;
            sys.events(t_new, &ynew, &mut g_new, true);
            let mut any_hit = false;
            for i in 0..ne {
                hit[i] = match sys.crossing(i) {
                    // Sign changes between step ends only: an excursion shorter than a step
                    // can be missed, which `h_max` bounds.
                    Crossing::Falling => g_old[i] > 0.0 && g_new[i] <= 0.0,
                    Crossing::Any => (g_old[i] > 0.0) != (g_new[i] > 0.0),
                };
                any_hit |= hit[i];
            }
            // Dense output only when a step holds an output time or an event.
            let output_due = out_time(n_out) <= t_new * (1.0 + 1e-12)
                && out_time(n_out) <= t_end * (1.0 + 1e-15);
            if any_hit || output_due {
                for i in 0..n {
                    let dy = ynew[i] - y[i];
                    let bspl = h * k1[i] - dy;
                    dense.r[0][i] = y[i];
                    dense.r[1][i] = dy;
                    dense.r[2][i] = bspl;
                    dense.r[3][i] = dy - h * k7[i] - bspl;
                    // DOPRI5's 4th-order correction; BS3 and ROS34PW2 keep the cubic
                    // Hermite (3rd order).
                    dense.r[4][i] = if bs3 || rosw {
                        0.0
                    } else {
                        h * (D1 * k1[i]
                            + D3 * k3[i]
                            + D4 * k4[i]
                            + D5 * k5[i]
                            + D6 * k6[i]
                            + D7 * k7[i])
                    };
                }
                dense.t0 = t;
                dense.h = h;
            }
            // Earliest event in (t, t_new].
            let mut first: Option<(usize, f64)> = None;
            for i in (0..ne).filter(|&i| hit[i]) {
                let te = locate(
                    sys, &dense, i, t, t_new, g_old[i], g_new[i], &mut tmp, &mut g_tmp,
                );
                te_of[i] = te;
                if first.is_none_or(|(_, tf)| te < tf) {
                    first = Some((i, te));
                }
            }
            let t_stop = first.map_or(t_new, |(_, te)| te);
            while n_out as f64 * opts.output_interval <= (t_stop - t0) * (1.0 + 1e-12)
                && out_time(n_out) <= t_end * (1.0 + 1e-15)
            {
                let to = out_time(n_out).min(t_stop);
                dense.eval(to, &mut tmp);
                sys.output(to, &tmp);
                n_out += 1;
            }
            match first {
                Some((i, te)) => {
                    dense.eval(te, &mut y);
                    t = te;
                    sys.accepted(t, &y);
                    if let Some(e) = sys.halt(t, &y) {
                        return Err(e);
                    }
                    sys.handle_event(i, t, &mut y);
                    st.events += 1;
                    let mut switched = sys.changes_jacobian(i);
                    let mut restructured = sys.changes_structure(i);
                    // Events due at the same time (two clocks ticking together): each is
                    // handled now, else its function would restart at zero and never cross.
                    let tol = 2e-12 * te.abs().max(1.0);
                    for j in (0..ne).filter(|&j| hit[j] && j != i) {
                        if te_of[j] <= te + tol {
                            sys.handle_event(j, t, &mut y);
                            st.events += 1;
                            switched |= sys.changes_jacobian(j);
                            restructured |= sys.changes_structure(j);
                        }
                    }
                    if let Some(imp) = implicit.as_mut() {
                        imp.switched |= switched;
                    }
                    sys.rhs(t, &y, &mut k1);
                    st.rhs_evals += 1;
                    if restructured {
                        if let Some(imp) = implicit.as_mut() {
                            // A rare event (a drive switching its law): the one place the
                            // loop allocates, to find the new pattern and band.
                            imp.jac = set_up_jacobian(sys, t, &y, &k1, opts, &mut st);
                            imp.reset();
                            st.bandwidth = imp.jac.bandwidths();
                        }
                    }
                    sys.events(t, &y, &mut g_old, true);
                }
                None => {
                    t = t_new;
                    std::mem::swap(&mut y, &mut ynew);
                    std::mem::swap(&mut k1, &mut k7);
                    std::mem::swap(&mut g_old, &mut g_new);
                    sys.accepted(t, &y);
                    if let Some(e) = sys.halt(t, &y) {
                        return Err(e);
                    }
                }
            }
            if let Some(imp) = implicit.as_mut() {
                imp.accepted();
            }
            // PI step control (Gustafsson).
            let fac11 = err.max(1e-10).powf(expo);
            let mut fac = (fac11 / facold.powf(beta) / 0.9).clamp(0.1, 5.0);
            if rejected_last {
                fac = fac.max(1.0);
            }
            rejected_last = false;
            facold = err.max(1e-4);
            h /= fac;
            if let Some(mean) = watch.steady_mean(t, &st, opts.h_max) {
                let interval = method.stability_interval();
                if opts.switch_when_stiff
                    && interval.is_some_and(|rho| mean < 0.25 * rho / AUTO_IMPLICIT_RATE)
                {
                    // Stiff beyond what `auto` takes the explicit pair for (a parameter
                    // that makes a mode fast only once the run is under way): the
                    // implicit method from here on. Its set-up allocates, once.
                    method = Method::Ros34pw2;
                    rosw = true;
                    errv = z();
                    (beta, expo) = step_control(method);
                    implicit = Some(start_implicit(cache, sys, t, &y, &k1, opts, &mut st));
                    st.implicit_from_s = Some(t);
                } else {
                    let projected = st.steps as f64 + (t_end - t) / mean.max(1e-300);
                    if projected > 2.0 * opts.max_steps as f64 {
                        return Err(SolveError::TooMuchWork {
                            t,
                            mean_step: mean,
                            projected,
                            limit: opts.max_steps,
                            explicit: interval.is_some(),
                        });
                    }
                }
            }
            if t - last_progress > 0.01 * span {
                progress(t);
                last_progress = t;
            }
        } else {
            st.rejected += 1;
            rejected_last = true;
            if let Some(imp) = implicit.as_mut() {
                imp.rejected();
            }
            let fac11 = if err.is_finite() {
                err.powf(expo)
            } else {
                10.0
            };
            h /= (fac11 / 0.9)
                .clamp(1.0, 5.0)
                .max(if err.is_finite() { 1.0 } else { 10.0 });
            if h < h_min {
                // The state with the largest scaled error (or a non-finite one) limits the step.
                let worst = (0..n)
                    .map(|i| {
                        (
                            i,
                            if ynew[i].is_finite() {
                                err_of(i)
                            } else {
                                f64::INFINITY
                            },
                        )
                    })
                    .fold((0, f64::NEG_INFINITY), |a, b| {
                        if b.1.is_nan() || b.1 > a.1 {
                            b
                        } else {
                            a
                        }
                    });
                let state = sys.state_name(worst.0);
                return Err(if finite {
                    SolveError::StepCollapse { t, h, state }
                } else {
                    SolveError::NonFinite { t, h, state }
                });
            }
        }
    }
    x.copy_from_slice(&y);
    progress(t);
    Ok(with_work(st, work))
}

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

/// The implicit method's state in `cache` for this system (set up at (t, y), f(t, y) = f0,
/// when the cache holds none of its order), reset for a new integration.
fn start_implicit<'c, S: HybridSystem>(
    cache: &'c mut SolverCache,
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    opts: &Options,
    st: &mut Stats,
) -> &'c mut Implicit {
    let n = y.len();
    if cache.implicit.as_ref().is_none_or(|imp| imp.dim() != n) {
        cache.implicit = Some(Implicit::new(set_up_jacobian(sys, t, y, f0, opts, st), n));
    }
    let imp = cache.implicit.as_mut().expect("just set");
    imp.reset();
    st.bandwidth = imp.jac.bandwidths();
    imp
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
