//! Time integration of hybrid (switching) systems.
//!
//! The drillstring is a hybrid system: the stick state changes the vector field and
//! resets the bit's momentum, and the rock contact switches on and off. One step loop
//! (`integrate.rs`: the [`Integrator`], with dense output, PI step control, event location
//! on the dense output) drives three methods: the explicit pairs Bogacki–Shampine 3(2) and
//! Dormand–Prince 5(4), as tableaux (`explicit.rs`), and the Rosenbrock–W method ROS34PW2
//! (`rosw.rs`) on a banded difference Jacobian (`jacobian.rs`). They are written here rather than taken from diffsol because the event
//! handling must (a) stop exactly at each switch, (b) let the system change its mode and
//! state there and restart, and (c) keep the step loop free of allocation and dynamic
//! dispatch; diffsol's root finding stops but does not switch vector fields, and its 0.x
//! API changes between minors. Which method when (docs/solver.md, measured): at 1/10/10 the
//! model is only moderately stiff (|λ| ≈ 4.6e3 s⁻¹, the bit on the rock spring) and BS3's
//! stability-bound step costs what ROS34PW2's accuracy-bound one does; finer strings are
//! stiff (the damping's eigenvalues grow like N²) and ROS34PW2's cost grows linearly with
//! the segment count. `Method::Auto` picks by the state count and, on small models, by the
//! fastest rate of the Jacobian.

mod explicit;
mod integrate;
pub mod jacobian;
mod rosw;

pub use integrate::{
    integrate, integrate_with, Integrator, Method, Options, SolveError, SolverCache, Stats,
    AUTO_IMPLICIT_RATE, AUTO_IMPLICIT_STATES, CRAWL_FACTOR, MAX_RUN_STEPS,
};

/// Direction of the zero crossing that triggers an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Crossing {
    /// From positive to non-positive.
    Falling,
    /// Either way.
    Any,
}

/// A system the integrator can advance. All methods are called through static dispatch.
pub trait HybridSystem {
    /// Number of states.
    fn dim(&self) -> usize;
    /// dx/dt at (t, x).
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]);
    /// Number of event functions.
    fn n_events(&self) -> usize;
    /// Direction of crossing that event i reacts to.
    fn crossing(&self, i: usize) -> Crossing;
    /// Values of the event functions at (t, x). `fresh` is true when the last `rhs` call
    /// was at this very (t, x), so values cached by it may be reused.
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64], fresh: bool);
    /// Called at the located event time; may change the system's mode and the state.
    fn handle_event(&mut self, i: usize, t: f64, x: &mut [f64]);
    /// Called after every accepted step (and after each event) with the state at t.
    fn accepted(&mut self, _t: f64, _x: &[f64]) {}
    /// Checked after every accepted step: an error that stops the integration there (a
    /// run-away loop, a failed controller).
    fn halt(&self, _t: f64, _x: &[f64]) -> Option<SolveError> {
        None
    }
    /// Called at each requested output time with the interpolated state.
    fn output(&mut self, t: f64, x: &[f64]);
    /// For each derivative i, the states it can depend on whatever the mode (open or closed
    /// contact, stuck or not): the implicit method joins it with the pattern it finds by
    /// differences at the start. None: differences alone.
    fn jacobian_structure(&self) -> Option<jacobian::Pattern> {
        None
    }
    /// Whether event i switches the dynamics (the implicit method then takes a new
    /// Jacobian); a clock tick that only changes a held input need not.
    fn changes_jacobian(&self, _i: usize) -> bool {
        true
    }
    /// Whether event i may change which states the derivatives depend on (a drive switching
    /// its law): the implicit method then finds the pattern anew (n evaluations), since
    /// the old one would miss the new law's couplings.
    fn changes_structure(&self, _i: usize) -> bool {
        false
    }
    /// The switching state the dynamics are in (contact, stick, …, and an epoch that every
    /// change of a parameter of the stiff part advances). Equal keys mean the same vector
    /// field up to its slow nonlinear parts, so the implicit method keeps one matrix per
    /// key and takes it back at a switch instead of a new Jacobian. None: a new Jacobian at
    /// every switch.
    fn mode(&self) -> Option<u64> {
        None
    }
    /// Name of state i, for error messages.
    fn state_name(&self, i: usize) -> String {
        format!("state {i}")
    }
}
