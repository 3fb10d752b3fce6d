//! A simulation run: the drillstring model, its drive and the stick state as a hybrid
//! system for the integrator, plus the recording of outputs and metrics (SPEC §8).

pub mod columns;
mod cut_history;
pub mod metrics;
pub mod observer_score;
mod probes;
mod stepper;

pub use columns::{column, Column, Event, EventKind, COLUMNS, NCOL, NCOL_WITHOUT_OBSERVER};
use probes::{KellyProbe, MiddleProbe};
use stepper::set_filters;
pub use stepper::{run, run_within, start_state, Stepper, MIN_CONTROLLER_PERIOD_S};
// `LiveHook` and `Steer` are defined below, beside the simulation that calls them.

use crate::bitlaws::{BitLaw, BitRock};
use crate::controllers::channels::{period, Channels};
pub use crate::controllers::setup::{drive_for, drive_of, soft_speed_gains};
use crate::controllers::{Drive, DriveInput, DriveOutput, Limits, Measurements};
use crate::model::laws::external;
use crate::model::SteadyDrilling;
use crate::model::{Drillstring, ModelError};
use crate::observer::Observer;
use crate::operations::{Hook, HookNow, Operation};
use crate::solver::{Crossing, HybridSystem, SolveError};
use cut_history::CutHistory;
use metrics::{Metrics, MetricsAccumulator};
use serde::Serialize;

/// A table or bit speed beyond this (rad/s, ≈ 9500 rpm) is no drilling: the run has run
/// away, and stops with an error rather than crawl on at ever smaller steps.
const RUNAWAY_SPEED: f64 = 1000.0;

const EV_CONTACT: usize = 0;
const EV_STICK: usize = 1;
const EV_SWITCH: usize = 2;
const EV_SAMPLE: usize = 3;
const EV_CHANNEL: usize = 4;
const EV_SCHEDULE: usize = 5;
const EV_LAYER: usize = 6;
const EV_STALL: usize = 7;
const EV_OBSERVER: usize = 8;
/// The face of a law with memory starts or stops advancing (its ROP's kink).
const EV_CUT: usize = 9;
const N_EVENTS: usize = 10;

/// Table speed below which a torque-limited drive counts as stalled (rad/s, ≈ 1 rpm).
pub const STALL_SPEED_RAD_S: f64 = 0.1;

/// The model in motion: what the integrator advances.
pub struct Simulation {
    pub(crate) model: Drillstring,
    ws: crate::bondgraph::Workspace,
    u: [f64; external::COUNT],
    pub(crate) stuck: bool,
    pub(crate) drive: Drive,
    limits: Limits,
    /// The drive each schedule entry switches to, built before the run.
    scheduled_drives: Vec<Option<Drive>>,
    pub(crate) operation: Operation,
    stalled: bool,
    /// Advanced by every event that may change the stiff part other than contact, stick,
    /// stall and a face's kink (a schedule entry, a layer, a drive's switch-on): part of
    /// [`HybridSystem::mode`], so no matrix kept before it is used after.
    mode_epoch: u64,
    /// Which side of its ROP's kink a law with memory is on, flipped at each crossing: part
    /// of [`HybridSystem::mode`] (the kink toggles every stick–slip cycle).
    cut_side: bool,
    pub(crate) observer: Option<Observer>,
    /// What the observer read at each update, as a rig's record would hold it
    /// ([`RECORD_CHANNELS`]).
    pub(crate) observer_inputs: Vec<ObserverInput>,
    pub(crate) events: Vec<Event>,
    top_inertia: f64,
    /// Each momentum state and the size beyond which it has diverged: 10⁶ times its nominal
    /// size (a node at 10⁵ m/s, a rotation at 10⁶ ω_d), far past anything physical.
    state_limits: Vec<(usize, f64)>,
    bit_inertia: f64,
    inductance: f64,
    middle: Option<MiddleProbe>,
    /// Sampled drive: the period, the next update and the held command.
    drive_period: Option<f64>,
    next_update: f64,
    held: Option<DriveOutput>,
    /// A controller of the user's (`Stepper::set_controller`): it replaces the drive's law.
    custom: Option<Box<dyn crate::controllers::Controller>>,
    /// The time and message of a controller's failure: the run stops at the next step.
    controller_failure: Option<(f64, String)>,
    channels: Channels,
    kelly: KellyProbe,
    /// Scratch state and workspace for the at-rest stick test.
    rest: Vec<f64>,
    ws_rest: crate::bondgraph::Workspace,
    pub(crate) rows: Vec<[f64; NCOL]>,
    pub(crate) acc: MetricsAccumulator,
    /// The drilled depth against the bit's angle, for a bit–rock law with memory.
    cut_history: Option<CutHistory>,
    /// A live run's watcher (`Stepper::watch`): each new row, and what it steers.
    live: Option<LiveHook>,
    /// Whether the watcher asked the run to stop (it stops after the step).
    live_stop: bool,
    /// The end of the last accepted step: a live entry must come after it.
    accepted_t: f64,
    /// The entries the watcher scheduled, in the order they were given.
    pub(crate) live_entries: Vec<crate::scenario::ScheduleEntry>,
    /// Steady drilling, as the drives of the schedule (and of live entries) are designed on.
    steady: SteadyDrilling,
}

/// A live run's watcher: called with each new row and the events so far; it answers
/// schedule entries to add (each after the row's time) and whether to stop. `Send`, as
/// the stepper is (the Python module releases the GIL around a run).
pub type LiveHook = Box<dyn FnMut(&[f64; NCOL], &[Event]) -> Steer + Send>;

/// What a watcher answers at a row.
#[derive(Clone, Debug, Default)]
pub struct Steer {
    /// Entries to add to the schedule, as `[[schedule]]` entries of the scenario would be:
    /// each `at_s` later than the integrator's current step, so that the run applies it as
    /// an event exactly as a run of the scenario with these entries would.
    pub entries: Vec<crate::scenario::ScheduleEntry>,
    /// Stop the run (it ends with [`SolveError::Stopped`]).
    pub stop: bool,
}

impl Simulation {
    /// A simulation of `model` under `drive`, starting stuck or not.
    pub fn new(model: &Drillstring, drive: Drive, stuck: bool) -> Result<Self, ModelError> {
        let s = model.params();
        let bit_inertia = s.bit().inertia();
        let window = s.simulation().duration_s - s.simulation().metrics_window_s;
        let mut u = [0.0; external::COUNT];
        u[external::PROFILE] = 1.0;
        u[external::FLOW] = s.mud().flow_mean_m3_s;
        let reads_middle = drive.reads_middle();
        let mut acc = MetricsAccumulator::new(window.max(0.0));
        acc.set_contact(s.initial().state != crate::scenario::InitialKind::OffBottom);
        Ok(Simulation {
            model: model.clone(),
            ws: model.plan().workspace(),
            u,
            stuck,
            drive,
            limits: if s.drive().uses_motor() {
                Limits::of(s)
            } else {
                Limits::none()
            },
            scheduled_drives: vec![None; s.schedule().len()],
            operation: Operation::new(model)?,
            stalled: false,
            mode_epoch: 0,
            cut_side: false,
            observer: None,
            observer_inputs: vec![],
            events: vec![],
            top_inertia: model.top_inertia(),
            state_limits: {
                let scale = model.nominal_scales();
                (0..model.n_states())
                    .filter(|&i| {
                        // Momenta and spring deflections; not the integrated angles and
                        // positions (bit angle, drilled depth), which grow without bound,
                        // nor the rock contact's, which off bottom is a gap of any size.
                        matches!(
                            model.graph().elements[model.plan().state_element(i)].kind,
                            crate::bondgraph::Kind::I { .. }
                                | crate::bondgraph::Kind::C(crate::bondgraph::CLaw::Linear { .. })
                        )
                    })
                    .map(|i| (i, 1e6 * scale[i]))
                    .collect()
            },
            bit_inertia,
            inductance: s.motor().inductance_h,
            drive_period: period(s.measurement().drive_rate_hz),
            next_update: 0.0,
            held: None,
            custom: None,
            controller_failure: None,
            channels: Channels::new(s.measurement()),
            kelly: KellyProbe::new(model),
            middle: (reads_middle
                || s.schedule()
                    .iter()
                    .any(|e| e.drive.as_ref().is_some_and(|d| d.reads_middle())))
            .then(|| MiddleProbe::new(model)),
            rest: vec![0.0; model.n_states()],
            ws_rest: model.plan().workspace(),
            rows: vec![],
            acc,
            cut_history: None,
            live: None,
            live_stop: false,
            accepted_t: 0.0,
            live_entries: vec![],
            steady: SteadyDrilling::default(),
        })
    }

    /// Builds the drives the schedule switches to (the LQR's design may fail: before the
    /// run, not in it).
    pub fn prepare_schedule(&mut self, steady: &SteadyDrilling) -> Result<(), SimError> {
        self.steady = *steady;
        for (k, e) in self.model.params().schedule().iter().enumerate() {
            if let Some(spec) = &e.drive {
                self.scheduled_drives[k] = Some(drive_of(&self.model, spec, steady)?);
            }
        }
        Ok(())
    }

    /// The power balance at (t, x) with the drive and the operation's set points in force:
    /// every source's power (drive, hook, pump, weights, rock surface) and every R's.
    pub fn power(&mut self, t: f64, x: &[f64]) -> crate::bondgraph::PowerReport {
        self.evaluate(t, x);
        self.model.plan().power_report(&self.ws)
    }

    /// Whether the bit is held by static friction (the stick state of SPEC §5).
    pub fn stuck(&self) -> bool {
        self.stuck
    }

    /// Switches the rock profile's motion on (simulation) or off (the profile-averaged
    /// steady state, for linearisation).
    pub fn set_profile(&mut self, on: bool) {
        self.u[external::PROFILE] = if on { 1.0 } else { 0.0 };
    }

    /// What the drive would measure at (t, x), without noise.
    pub fn measurements(&self, t: f64, x: &[f64]) -> Measurements {
        self.measure(t, x)
    }

    #[inline]
    fn measure(&self, t: f64, x: &[f64]) -> Measurements {
        let i = self.model.idx();
        let (middle_angle, middle_speed) = self
            .middle
            .as_ref()
            .map_or((0.0, 0.0), |p| p.read(x, x[i.table_angle]));
        Measurements {
            t,
            current: i.flux.map_or(0.0, |f| x[f] / self.inductance),
            voltage: if i.flux.is_some() {
                self.u[external::DRIVE]
            } else {
                0.0
            },
            table_angle: x[i.table_angle],
            table_speed: x[i.table_momentum] / self.top_inertia,
            surface_torque: self.surface_torque(x),
            hook_load: self.model.params().rig().derrick_stiffness_n_m * x[i.derrick],
            bit_angle: x[i.bit_angle],
            bit_speed: x[i.bit_momentum] / self.bit_inertia,
            middle_angle,
            middle_speed,
        }
    }

    #[inline]
    fn drive_input(&self, t: f64, x: &[f64]) -> DriveInput {
        let idx = self.model.idx();
        DriveInput {
            omega_set: self.operation.omega.value(t),
            reference_angle: x[idx.reference_angle],
            filters: std::array::from_fn(|k| idx.drive_filters[k].map_or(0.0, |i| x[i])),
        }
    }

    /// Evaluates the whole graph at (t, x) into the workspace: the drive's command, the
    /// operation's set points and the hook first, then the graph.
    #[inline]
    fn evaluate(&mut self, t: f64, x: &[f64]) {
        let autodriller = self.operation.hook == Hook::Autodriller;
        let view = if self.drive_period.is_none() || autodriller {
            Some(self.drive_view(t, x))
        } else {
            None
        };
        let out = match (self.drive_period, view) {
            (None, Some(mut m)) => {
                self.observer_feedback(&mut m);
                self.drive
                    .command(&m, &self.drive_input(t, x), &self.limits)
            }
            _ => match self.held {
                Some(out) => out,
                None => self.update_drive(t, x),
            },
        };
        self.u[external::DRIVE] = out.command;
        self.u[external::REFERENCE_RATE] = out.reference_rate;
        for (k, rate) in out.filter_rates.iter().enumerate() {
            self.u[external::DRIVE_FILTER_RATE + k] = *rate;
        }
        self.u[external::STICK] = if self.stuck { 1.0 } else { 0.0 };
        self.u[external::FLOW] = self.operation.flow.value(t);
        self.u[external::LAYER] = self.operation.layer as f64;
        let (hook_rate, hook_free, integral_rate) = match view {
            Some(m) if autodriller => {
                let op = &self.operation;
                let (v, rate) = op.autodriller.output(
                    m.hook_load,
                    x[self.model.idx().autodriller_integral],
                    op.wob_set.value(t),
                );
                (v, 1.0, rate)
            }
            _ => {
                let (v, free) = self.operation.hook_command(t);
                (v, free, 0.0)
            }
        };
        self.u[external::HOOK_RATE] = hook_rate;
        self.u[external::HOOK_FREE] = hook_free;
        self.u[external::AUTODRILLER_RATE] = integral_rate;
        if let Some(h) = &self.cut_history {
            // The history's surface relative to the frame, as the law reads the face.
            let idx = self.model.idx();
            self.u[external::CUT_SURFACE] = h.surface(x[idx.bit_angle]) - x[idx.drilled_depth];
        }
        self.model.plan().evaluate(t, x, &self.u, &mut self.ws);
    }

    /// Torque in the kelly compliance from the states (spring and damper).
    #[inline]
    fn surface_torque(&self, x: &[f64]) -> f64 {
        let k = &self.kelly;
        let rate = x[self.model.idx().table_momentum] / self.top_inertia
            - x[k.below_momentum] / k.below_inertia;
        k.stiffness * x[k.twist] + k.damping * rate
    }

    /// What the drive sees: sampled channels at their held values.
    #[inline]
    fn drive_view(&mut self, t: f64, x: &[f64]) -> Measurements {
        let raw = self.measure(t, x);
        self.channels.view(raw)
    }

    /// A drive update of a sampled drive: the view, noise on the continuous channels,
    /// command, hold.
    fn update_drive(&mut self, t: f64, x: &[f64]) -> DriveOutput {
        let mut m = self.drive_view(t, x);
        self.channels.add_noise_to_continuous(&mut m);
        self.observer_feedback(&mut m);
        let inp = self.drive_input(t, x);
        let out = match &mut self.custom {
            Some(c) => match c.command(&m, &inp) {
                Ok(v) if v.is_finite() => {
                    crate::controllers::limited_voltage(v, &m, &self.limits, inp.omega_set)
                }
                result => {
                    let message = match result {
                        Err(e) => e,
                        Ok(v) => format!("returned the voltage {v}: must be a finite number"),
                    };
                    self.controller_failure.get_or_insert((t, message));
                    self.held.unwrap_or_default()
                }
            },
            None => self.drive.command(&m, &inp, &self.limits),
        };
        self.held = Some(out);
        self.next_update = t + self.drive_period.unwrap_or(f64::INFINITY);
        out
    }

    /// An observer-fed drive reads the bit states from the observer's last estimates, not
    /// from the downhole channel.
    #[inline]
    fn observer_feedback(&self, m: &mut Measurements) {
        if let (Some(o), true) = (&self.observer, self.drive.reads_observer()) {
            m.bit_speed = o.estimates.feedback_bit_speed_rad_s;
            m.bit_angle = m.table_angle - o.estimates.twist_rad;
            m.middle_speed = o.estimates.middle_speed_rad_s;
            m.middle_angle = m.table_angle - o.estimates.middle_twist_rad;
        }
    }

    /// Sets the drive's command at the start from the live measurements, before any channel
    /// takes its first sample: so the voltage channel's first sample is the voltage applied,
    /// not the zero the simulation starts from.
    pub fn prime(&mut self, t: f64, x: &[f64]) {
        for layer in self.model.layers() {
            if let BitRock::User(u) = layer.bit_rock {
                u.reset();
            }
        }
        self.start_cut_history(t, x);
        let raw = self.measure(t, x);
        let out = self
            .drive
            .command(&raw, &self.drive_input(t, x), &self.limits);
        self.u[external::DRIVE] = out.command;
    }

    /// Starts the history a bit–rock law with memory reads (none for a memoryless law): the
    /// bit taken to have drilled steadily before, at its speed (or, from rest, the set
    /// point's) and the law's steady rate of penetration there.
    fn start_cut_history(&mut self, t: f64, x: &[f64]) {
        let Some(blades) = self.model.layers().iter().find_map(|l| l.bit_rock.blades()) else {
            return;
        };
        self.u[external::CUT_SURFACE] = 0.0;
        self.evaluate(t, x);
        let idx = self.model.idx();
        let speed = self.bit_speed(x);
        let speed = if speed > 1e-3 {
            speed
        } else {
            self.operation.omega.value(t).max(1e-3)
        };
        // The steady-cut rate at the contact spring's force, the frame's rate: the face then
        // starts in step with it (the live law at this evaluation has no history yet).
        let law = self.model.layers()[self.operation.layer].bit_rock;
        let force = self.model.params().rock().contact_stiffness_n_m * x[idx.contact];
        let rop = law.with_cut(0.0, 0.0, 0.0).rop(force.max(0.0), speed);
        let depth = self.face_depth(x);
        self.cut_history = Some(CutHistory::new(
            blades,
            t,
            x[idx.bit_angle],
            depth,
            speed,
            rop,
        ));
    }

    /// Starts the observer on the measurements at t (the run's start).
    pub fn start_observer(&mut self, mut observer: Observer, t: f64, x: &[f64]) {
        self.evaluate(t, x);
        let m = observer.channels.view(self.measure(t, x));
        let mo = &self.model.params().motor();
        observer.start(
            &m,
            mo.gear_ratio * mo.torque_constant_n_m_a,
            self.model.params().rig().derrick_stiffness_n_m,
        );
        self.observer = Some(observer);
        let block = self.block_speed();
        self.observer_inputs
            .push(ObserverInput::of(&m, block, self.bit_speed(x)));
    }

    /// The travelling block's speed (m/s, down) at the last evaluation: the hook's rate in
    /// the frame of the hole bottom plus the rate of penetration.
    fn block_speed(&self) -> f64 {
        let md = &self.model;
        md.plan().read(md.probes().hook_rate, &self.ws) + md.plan().read(md.probes().rop, &self.ws)
    }

    fn update_observer(&mut self, t: f64, x: &[f64]) {
        self.evaluate(t, x);
        let block = self.block_speed();
        let raw = self.measure(t, x);
        let Some(o) = &mut self.observer else { return };
        let m = o.channels.view(raw);
        self.observer_inputs
            .push(ObserverInput::of(&m, block, raw.bit_speed));
        let before = o.estimates;
        o.update(&m, block);
        let after = o.estimates;
        for event in observer_events(t, &before, &after) {
            self.events.push(event);
        }
    }

    fn bit_speed(&self, x: &[f64]) -> f64 {
        x[self.model.idx().bit_momentum] / self.bit_inertia
    }

    fn wob(&self) -> f64 {
        self.model.plan().read(self.model.probes().wob, &self.ws)
    }

    /// The bit–rock law in force at state `x`, with the cut its history gives (after an
    /// evaluation at `x`, which set the cut surface).
    fn bit_rock(&self, x: &[f64]) -> BitRock {
        let face = self.model.idx().face_offset.map_or(0.0, |i| x[i]);
        self.model.layers()[self.operation.layer].bit_rock.with_cut(
            1.0,
            face,
            self.u[external::CUT_SURFACE],
        )
    }

    /// Depth of the rock face drilled (m): the frame's travel and, under a law with memory,
    /// the face's offset below it.
    fn face_depth(&self, x: &[f64]) -> f64 {
        let idx = self.model.idx();
        x[idx.drilled_depth] + idx.face_offset.map_or(0.0, |i| x[i])
    }

    /// Rate of penetration (m/s): the frame's rate and the face's own (after an evaluation).
    fn face_rop(&self) -> f64 {
        let (plan, p) = (self.model.plan(), self.model.probes());
        plan.read(p.rop, &self.ws) + p.face_rate.map_or(0.0, |f| plan.read(f, &self.ws))
    }

    fn log(&mut self, t: f64, kind: EventKind, detail: String) {
        self.events.push(Event {
            time_s: t,
            kind,
            detail,
        });
    }

    /// Adds a schedule entry during the run (a watcher's): after the current step, so that
    /// the integrator locates it as it would an entry of the scenario, and a drive it
    /// switches to designed now as the scenario's are before the run. One that comes too
    /// late, or whose drive cannot be had, stops the run with its reason.
    fn add_entry(&mut self, e: crate::scenario::ScheduleEntry) {
        let after = self.accepted_t;
        let drive = match &e.drive {
            _ if !e.at_s.is_finite() || e.at_s <= after => Err(format!(
                "a live schedule entry at {} s is not after the run's time {after} s",
                e.at_s
            )),
            None => Ok(None),
            // The mid-pipe probe is set up with the run, for the drives of its scenario.
            Some(spec) if spec.reads_middle() && self.middle.is_none() => Err(format!(
                "a live switch to drive.kind = \"{}\" needs the mid-pipe read-out, which this run did not start with: give it in the scenario's [[schedule]]",
                spec.name()
            )),
            Some(spec) => drive_of(&self.model, spec, &self.steady)
                .map(Some)
                .map_err(|err| format!("drive.kind = \"{}\": {}", spec.name(), crate::error_chain(&err))),
        };
        match drive {
            Err(message) => self.controller_failure = Some((after, message)),
            Ok(drive) => {
                let k = self.operation.insert_entry(e.clone());
                self.scheduled_drives.insert(k, drive);
                self.live_entries.push(e);
            }
        }
    }

    /// Applies the schedule entries due at t (at t = 0 before the run, later as events).
    pub fn apply_schedule(&mut self, t: f64, x: &mut [f64]) {
        self.evaluate(t, x);
        let md = self.model.clone();
        let now = HookNow {
            position: x[md.idx().hook_position],
            ground_speed: md.plan().read(md.probes().hook_rate, &self.ws)
                + md.plan().read(md.probes().rop, &self.ws),
        };
        let applied = self.operation.advance(t, x, md.idx(), now);
        if applied.is_empty() {
            self.log(t, EventKind::RampEnd, "set point reached".into());
        }
        for k in applied {
            let detail = self.operation.entry(k).describe();
            self.log(t, EventKind::Schedule, detail);
            if let Some(drive) = self.scheduled_drives[k].clone() {
                let m = self.measure(t, x);
                let inp = self.drive_input(t, x);
                let torque = md.params().motor().gear_ratio
                    * md.params().motor().torque_constant_n_m_a
                    * m.current;
                x[md.idx().reference_angle] = drive.initial_reference(&m, &inp, torque);
                set_filters(x, &md, drive.initial_filters(&m));
                self.drive = drive;
                self.drive.switch_on();
                self.held = None;
                let name = self.drive.name();
                self.log(t, EventKind::Drive, format!("{name} on"));
            }
        }
    }
}

impl HybridSystem for Simulation {
    fn dim(&self) -> usize {
        self.model.n_states()
    }

    #[inline]
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.evaluate(t, x);
        self.model.plan().derivatives(&self.ws, dx);
    }

    fn n_events(&self) -> usize {
        N_EVENTS
    }

    fn jacobian_structure(&self) -> Option<crate::solver::jacobian::Pattern> {
        Some(self.model.plan().state_dependencies())
    }

    fn changes_structure(&self, i: usize) -> bool {
        // The drive's switch-on (conventional → LQR) and a schedule entry (which may switch
        // drives) bring a new law's couplings.
        matches!(i, EV_SWITCH | EV_SCHEDULE)
    }

    fn mode(&self) -> Option<u64> {
        let flags = u64::from(self.stuck)
            | u64::from(self.acc.in_contact()) << 1
            | u64::from(self.stalled) << 2
            | u64::from(self.cut_side) << 3;
        Some(self.mode_epoch << 4 | flags)
    }

    fn changes_jacobian(&self, i: usize) -> bool {
        // The clocks of sampled drives, channels and the observer only change held inputs.
        !matches!(i, EV_SAMPLE | EV_CHANNEL | EV_OBSERVER)
    }

    fn crossing(&self, i: usize) -> Crossing {
        if i == EV_CONTACT || i == EV_STALL || i == EV_CUT {
            Crossing::Any
        } else {
            Crossing::Falling
        }
    }

    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64], fresh: bool) {
        if !fresh {
            self.evaluate(t, x);
        }
        let md = &self.model;
        let r = &md.layers()[self.operation.layer].rock;
        let q = x[md.idx().contact];
        let ddot = md.plan().read(md.probes().penetration_rate, &self.ws);
        let kq = md.params().rock().contact_stiffness_n_m * q;
        g[EV_CONTACT] = kq.min(kq + r.contact_damping_n_s_m * ddot);
        // The drive's switch-on time, located like any other event.
        g[EV_SWITCH] = self.drive.switch_time().map_or(1.0, |ts| ts - t);
        g[EV_SAMPLE] = if self.drive_period.is_some() {
            self.next_update - t
        } else {
            1.0
        };
        g[EV_CHANNEL] = self.channels.time_to_next(t).min(
            self.observer
                .as_ref()
                .map_or(1.0, |o| o.channels.time_to_next(t)),
        );
        g[EV_SCHEDULE] = self.operation.time_to_breakpoint(t);
        g[EV_LAYER] = self.operation.time_to_layer(t, self.face_depth(x));
        g[EV_OBSERVER] = self.observer.as_ref().map_or(1.0, |o| o.next_update - t);
        g[EV_STALL] = if self.limits.current_a.is_some() {
            x[md.idx().table_momentum] / self.top_inertia - STALL_SPEED_RAD_S
        } else {
            1.0
        };
        let w = self.bit_speed(x);
        let br = self.bit_rock(x);
        g[EV_CUT] = br.advance_switch(md.params().rock().contact_stiffness_n_m * q, w);
        g[EV_STICK] = if self.stuck {
            br.stick_switch(self.wob(), 0.0, md.string_torque(&self.ws), true)
        } else if w.abs() > br.band(self.wob().max(0.0)) {
            br.stick_switch(self.wob(), w, 0.0, false)
        } else {
            // Inside the band, test sticking on the state the bit would have if stopped
            // now (its momentum reset, as at a stick event): the same evaluation the stuck
            // state then makes, so the switch is consistent to the last bit.
            self.rest.copy_from_slice(x);
            self.rest[md.idx().bit_momentum] = 0.0;
            let mut u = self.u;
            u[external::STICK] = 1.0;
            md.plan().evaluate(t, &self.rest, &u, &mut self.ws_rest);
            let wob = md.plan().read(md.probes().wob, &self.ws_rest);
            if wob <= 0.0 {
                1.0 // off bottom: nothing to stick to
            } else {
                br.entry_switch(wob, w, md.string_torque(&self.ws_rest))
            }
        };
    }

    fn handle_event(&mut self, i: usize, t: f64, x: &mut [f64]) {
        let idx = self.model.idx();
        if matches!(i, EV_SWITCH | EV_SCHEDULE | EV_LAYER) {
            self.mode_epoch += 1;
        }
        if i == EV_CUT {
            // Either way through the kink: the side is part of the switching state.
            self.cut_side = !self.cut_side;
        }
        match i {
            EV_CONTACT => {
                self.evaluate(t, x);
                let on = self.wob() > 0.0;
                if on != self.acc.in_contact() {
                    self.log(
                        t,
                        if on {
                            EventKind::TouchDown
                        } else {
                            EventKind::LiftOff
                        },
                        String::new(),
                    );
                }
                self.acc.contact_change(t, on);
            }
            EV_SWITCH => {
                self.drive.switch_on();
                x[idx.reference_angle] = x[idx.table_angle];
                let name = self.drive.name();
                self.log(t, EventKind::Drive, format!("{name} on"));
            }
            EV_SAMPLE => {
                self.update_drive(t, x);
            }
            EV_CHANNEL => {
                let raw = self.measure(t, x);
                self.channels.sample(&raw, false);
                if let Some(o) = &mut self.observer {
                    o.channels.sample(&raw, false);
                }
            }
            EV_SCHEDULE => self.apply_schedule(t, x),
            EV_OBSERVER => self.update_observer(t, x),
            // The kink is located so that no step straddles it; the state is unchanged.
            EV_CUT => {}
            EV_LAYER => {
                self.operation.layer += 1;
                let layer = &self.model.layers()[self.operation.layer];
                let depth = self.model.params().string().depth_m + self.face_depth(x);
                let detail = format!("{} at hole depth {depth:.3} m", layer.name);
                self.log(t, EventKind::Layer, detail);
            }
            EV_STALL => {
                let speed = x[idx.table_momentum] / self.top_inertia;
                let current = idx.flux.map_or(0.0, |f| x[f] / self.inductance);
                let limit = self.limits.current_a.unwrap_or(f64::INFINITY);
                if speed < STALL_SPEED_RAD_S && !self.stalled && current.abs() >= 0.98 * limit {
                    self.stalled = true;
                    self.log(
                        t,
                        EventKind::Stall,
                        format!("table stopped at the current limit {limit} A"),
                    );
                } else if speed >= STALL_SPEED_RAD_S && self.stalled {
                    self.stalled = false;
                    self.log(t, EventKind::Restart, String::new());
                }
            }
            _ => {
                self.stuck = !self.stuck;
                if self.stuck {
                    x[idx.bit_momentum] = 0.0;
                }
                self.acc.stick_change(t, self.stuck);
                self.log(
                    t,
                    if self.stuck {
                        EventKind::Stick
                    } else {
                        EventKind::Slip
                    },
                    String::new(),
                );
            }
        }
    }

    #[inline]
    fn accepted(&mut self, t: f64, x: &[f64]) {
        if self.cut_history.is_some() {
            self.evaluate(t, x);
            let rop = self.face_rop();
            let (angle, depth) = (x[self.model.idx().bit_angle], self.face_depth(x));
            let speed = self.bit_speed(x);
            if let Some(h) = &mut self.cut_history {
                h.push(t, angle, speed, depth, rop);
            }
        }
        let w = self.bit_speed(x);
        let depth = self.face_depth(x);
        self.acc.step(t, w, depth, self.stuck);
        self.accepted_t = t;
    }

    fn halt(&self, t: f64, x: &[f64]) -> Option<SolveError> {
        if self.live_stop {
            return Some(SolveError::Stopped { t });
        }
        if let Some((at, message)) = &self.controller_failure {
            return Some(SolveError::ControllerFailed {
                t: *at,
                message: message.clone(),
            });
        }
        if let BitRock::User(u) = self.model.layers()[self.operation.layer].bit_rock {
            if let Some(message) = u.failure() {
                return Some(SolveError::BitLawFailed {
                    t,
                    law: u.name().to_string(),
                    message,
                });
            }
        }
        let i = self.model.idx();
        let speeds = [
            (
                "table speed",
                i.table_momentum,
                x[i.table_momentum] / self.top_inertia,
            ),
            (
                "bit speed",
                i.bit_momentum,
                x[i.bit_momentum] / self.bit_inertia,
            ),
        ];
        if let Some(e) = speeds.iter().find(|s| s.2.abs() > RUNAWAY_SPEED).map(|(name, k, w)| {
            SolveError::Runaway {
                t,
                what: format!(
                    "the {name} (state '{}') is {w:.0} rad/s, beyond ±{RUNAWAY_SPEED} rad/s: an unstable closed loop (drillsim stability shows its modes)",
                    crate::model::provenance::describe(self.model.plan().state_name(*k))
                ),
            }
        }) {
            return Some(e);
        }
        // Any other momentum or deflection diverging (an axial mode, the motor current, a
        // spring's stretch) before it overflows.
        self.state_limits
            .iter()
            .find(|&&(k, limit)| x[k].abs() > limit)
            .map(|&(k, limit)| SolveError::Runaway {
                t,
                what: format!(
                    "state '{}' is {:.3e}, beyond {:.1e} (10⁶ times its nominal size): the model diverged there",
                    crate::model::provenance::describe(self.model.plan().state_name(k)),
                    x[k],
                    limit
                ),
            })
    }

    fn output(&mut self, t: f64, x: &[f64]) {
        // A row at (or a rounding past) the last one written is the same row: a run started
        // again after a failed `Stepper::advance_to` writes its start time once more
        // (0.39999… for 0.4), within a millionth of the output interval.
        let tol = 1e-6 * self.model.params().simulation().output_interval_s;
        if self.rows.last().is_some_and(|r| t <= r[0] + tol) {
            return;
        }
        self.evaluate(t, x);
        let md = &self.model;
        let p = md.probes();
        let read = |probe| md.plan().read(probe, &self.ws);
        let wob = read(p.wob).max(0.0);
        let w = self.bit_speed(x);
        let t_str = md.string_torque(&self.ws);
        let br = self.bit_rock(x);
        let tob = br.torque(wob, w, t_str, self.stuck);
        let idx = md.idx();
        let hook_load = md.params().rig().derrick_stiffness_n_m * x[idx.derrick];
        use Column as C;
        let mut row = [0.0; NCOL];
        let mut set = |c: Column, v: f64| row[c.index()] = v;
        set(C::TimeS, t);
        set(C::TableSpeedRadS, x[idx.table_momentum] / self.top_inertia);
        set(C::BitSpeedRadS, w);
        set(C::BitAngleRad, x[idx.bit_angle]);
        set(
            C::MotorCurrentA,
            idx.flux.map_or(0.0, |f| x[f] / self.inductance),
        );
        if idx.flux.is_some() {
            set(C::MotorVoltageV, read(p.voltage));
        }
        set(C::DriveTorqueNM, read(p.drive_torque));
        set(C::SurfaceTorqueNM, read(p.surface_torque));
        set(C::HookLoadN, hook_load);
        set(C::WobN, wob);
        set(C::TobNM, read(p.tob));
        set(C::TobFrictionNM, tob.friction);
        set(C::TobCuttingNM, tob.cutting);
        set(C::RopMS, self.face_rop());
        set(C::DepthOfCutM, br.depth_of_cut(wob, w));
        set(
            C::BitAxialVelocityMS,
            x[idx.bit_axial_momentum] / md.params().bit().mass_kg,
        );
        set(C::DrilledDepthM, self.face_depth(x));
        set(C::Stuck, if self.stuck { 1.0 } else { 0.0 });
        set(C::TwistRad, x[idx.table_angle] - x[idx.bit_angle]);
        set(C::RotarySpeedSetRadS, self.operation.omega.value(t));
        set(C::HookSpeedMS, read(p.hook_rate) + read(p.rop));
        set(
            C::HookPositionM,
            x[idx.hook_position] + x[idx.drilled_depth],
        );
        set(
            C::IndicatedWobN,
            self.operation.autodriller.indicated_wob(hook_load),
        );
        set(C::MudFlowM3S, self.operation.flow.value(t));
        set(
            C::DriveWindUpRad,
            x[idx.reference_angle] - x[idx.table_angle],
        );
        set(C::Layer, self.operation.layer as f64);
        if let Some(o) = &self.observer {
            let e = &o.estimates;
            let flag = |b: bool| if b { 1.0 } else { 0.0 };
            set(C::BitSpeedEstRadS, e.bit_speed_rad_s);
            set(C::TwistEstRad, e.twist_rad);
            set(C::TobEstNM, e.tob_n_m);
            set(C::WobEstN, e.wob_n);
            set(C::BitAxialVelocityEstMS, e.bit_axial_velocity_m_s);
            set(C::FrictionMu0Est, e.friction_mu0);
            set(C::FrictionAlphaEst, e.friction_alpha);
            set(C::StuckEst, flag(e.stuck));
            set(C::BouncingEst, flag(e.bouncing));
            set(C::BitSpeedLaggedRadS, e.lagged.bit_speed_rad_s);
            set(C::TobLaggedNM, e.lagged.tob_n_m);
            set(C::WobLaggedN, e.lagged.wob_n);
            set(C::LagS, t - e.lagged.time_s);
            set(C::AxialLagS, t - e.lagged.axial_time_s);
            set(C::StuckLagged, flag(e.lagged.stuck));
            set(C::BouncingLagged, flag(e.lagged.bouncing));
            // The truth at the lag (`*_at_lag_*`) is filled in when the run ends
            // (`fill_truth_at_lag`).
        }
        self.acc.sample(&row);
        self.rows.push(row);
        if let Some(hook) = &mut self.live {
            let answer = hook(&row, &self.events);
            self.live_stop |= answer.stop;
            for e in answer.entries {
                self.add_entry(e);
            }
        }
    }

    fn state_name(&self, i: usize) -> String {
        crate::model::provenance::describe(self.model.plan().state_name(i))
    }
}

/// The detections that changed between two updates of an observer, as events at `t`.
/// The real-time detections are about the bit now; the lagged ones about the bit a lag
/// ago, which the event's detail names (none before the lagged estimate is valid).
pub fn observer_events(
    t: f64,
    before: &crate::observer::Estimates,
    after: &crate::observer::Estimates,
) -> impl Iterator<Item = Event> {
    let la = after.lagged;
    // (state before, after, event on, event off, time of the bit it is about)
    let changes = [
        (
            before.stuck,
            after.stuck,
            EventKind::StickDetected,
            EventKind::StickCleared,
            None,
        ),
        (
            before.bouncing,
            after.bouncing,
            EventKind::BounceDetected,
            EventKind::BounceCleared,
            None,
        ),
        (
            before.lagged.stuck,
            la.stuck,
            EventKind::StickDetectedLagged,
            EventKind::StickClearedLagged,
            Some(la.time_s),
        ),
        (
            before.lagged.bouncing,
            la.bouncing,
            EventKind::BounceDetectedLagged,
            EventKind::BounceClearedLagged,
            Some(la.axial_time_s),
        ),
    ];
    changes
        .into_iter()
        .filter(move |c| c.0 != c.1 && (c.4.is_none() || la.valid))
        .map(move |(_, is, on, off, of_time)| Event {
            time_s: t,
            kind: if is { on } else { off },
            detail: of_time.map_or(String::new(), |at| {
                format!("of the bit at {at:.3} s (lag {:.3} s)", t - at)
            }),
        })
}

/// The channels of a run's record ([`ObserverInput::values`], in this order): the
/// surface channels as the observer read them (sampled, noisy, delayed), the block's speed,
/// and the true bit speed as a downhole memory tool would record it.
pub const RECORD_CHANNELS: [crate::record::RecordChannel; 7] = {
    use crate::record::RecordChannel as R;
    [
        R::TableSpeed,
        R::Current,
        R::Voltage,
        R::SurfaceTorque,
        R::HookLoad,
        R::BlockSpeed,
        R::BitSpeed,
    ]
};

/// One update's inputs of the observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverInput {
    /// Time (s).
    pub t: f64,
    /// The channels of [`RECORD_CHANNELS`], in SI units.
    pub values: [f64; 7],
}

impl ObserverInput {
    fn of(m: &Measurements, block_speed: f64, bit_speed: f64) -> Self {
        ObserverInput {
            t: m.t,
            values: [
                m.table_speed,
                m.current,
                m.voltage,
                m.surface_torque,
                m.hook_load,
                block_speed,
                bit_speed,
            ],
        }
    }
}

/// Work and speed of a run.
#[derive(Clone, Debug, Serialize)]
#[non_exhaustive]
pub struct SolverReport {
    /// Integration method.
    pub method: &'static str,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (on the nominal state scales).
    pub atol: f64,
    /// Number of states.
    pub states: usize,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Located events.
    pub events: u64,
    /// Difference Jacobians (ros34pw2; their evaluations are in `rhs_evals`).
    pub jacobians: u64,
    /// Switches served by the matrix kept for the switching state instead of a new
    /// Jacobian (ros34pw2).
    pub reused_matrices: u64,
    /// When `auto`'s explicit method found the model too stiff and switched to ros34pw2
    /// (s); null when it did not.
    pub implicit_from_s: Option<f64>,
    /// LU factorizations of the iteration matrix (ros34pw2).
    pub factorizations: u64,
    /// Solves with the LU (ros34pw2).
    pub linear_solves: u64,
    /// Sub- and superdiagonals of the iteration matrix in band order (ros34pw2).
    pub bandwidth: (usize, usize),
    /// Wall time (s).
    pub wall_s: f64,
    /// Simulated time (s).
    pub simulated_s: f64,
    /// Simulated over wall time.
    pub real_time_factor: f64,
}

/// Everything a run produces.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct RunResult {
    /// The time series, one row per output time (`COLUMNS`).
    pub rows: Vec<[f64; NCOL]>,
    /// Schedule changes, layer changes, stick/slip, lift-offs, stalls, with their times.
    pub events: Vec<Event>,
    /// The autodriller's law as run (gains, indicator zero).
    pub autodriller: crate::operations::AutodrillerLaw,
    /// The observer's scores over the metrics window, when it ran.
    pub observer: Option<observer_score::ObserverScore>,
    /// What the observer read at each update (empty without one): a synthetic rig record
    /// of the run, for `drillsim replay` (docs/recorded-data.md).
    pub observer_inputs: Vec<ObserverInput>,
    /// The metrics over the metrics window.
    pub metrics: Metrics,
    /// The solver's work.
    pub solver: SolverReport,
    /// Steady drilling at ω_d, the drives' reference.
    pub steady: SteadyDrilling,
}

#[derive(Debug, thiserror::Error)]
/// Failures of a run.
#[non_exhaustive]
pub enum SimError {
    #[error(transparent)]
    /// The model could not be built or initialised.
    Model(#[from] ModelError),
    #[error("simulation failed")]
    /// The integration failed (a blow-up, a runaway, a step collapse, a controller).
    Solve(#[from] SolveError),
    #[error("drive or observer design")]
    /// A drive's or the observer's design failed.
    Design(#[from] crate::linalg::care::CareError),
    #[error("controller: period_s() = {period_s}: must be a finite number of at least {MIN_CONTROLLER_PERIOD_S} s (a rate of at most 100 kHz): each update is a step of the integrator")]
    /// A controller of the user's asks for updates faster than the integrator can take.
    ControllerPeriod {
        /// The period it asked for (s).
        period_s: f64,
    },
    #[error("controller: drive.kind = {drive}: a controller commands the motor voltage; use a motor drive ({motor_kinds})")]
    /// A controller of the user's was installed on a drive that does not act through the
    /// motor.
    ControllerNeedsMotor {
        /// The scenario's drive.
        drive: &'static str,
        /// The drives that act through the motor.
        motor_kinds: String,
    },
    #[error("simulation.method = \"{method}\": the model's fastest rate, {rate_1_s:.3e} 1/s, holds the explicit step below {max_step_s:.1e} s, so {duration_s} s simulated need at least {steps:.1e} steps, beyond the limit of {limit:.0e}: use method = \"auto\" or \"ros34pw2\" (docs/solver.md), or shorten the run")]
    /// An explicit run would need more steps than the integrator's limit: refused before
    /// it starts.
    TooMuchWork {
        /// The explicit method asked for.
        method: &'static str,
        /// The model's fastest rate (1/s).
        rate_1_s: f64,
        /// The largest stable step (s).
        max_step_s: f64,
        /// The run's simulated time (s).
        duration_s: f64,
        /// The steps it would need at least.
        steps: f64,
        /// The integrator's step limit.
        limit: f64,
    },
    #[error("advance_to({requested_s} s) goes beyond simulation.duration_s = {duration_s} s: set a longer simulation.duration_s to run that far")]
    /// The step API was asked to run past the scenario's end (its rows, schedule and
    /// metrics window are the scenario's).
    BeyondDuration {
        /// The time asked for (s).
        requested_s: f64,
        /// The scenario's `simulation.duration_s`.
        duration_s: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node far beyond any physical speed stops the run with its name and the time, before
    /// it overflows; a state within bounds does not.
    #[test]
    fn a_diverging_node_is_named() {
        let m = Drillstring::new(&crate::scenario::Scenario::default()).unwrap();
        let init = m.initial_state().unwrap();
        let drive = drive_for(&m, &init).unwrap();
        let x0 = start_state(&m, &init, &drive);
        let sim = Simulation::new(&m, drive, false).unwrap();
        assert!(sim.halt(1.0, &x0).is_none());
        let k = m.plan().state_index(m.handles().axial_mass[5]).unwrap();
        let mut x = x0.clone();
        x[k] = 1e7 * m.nominal_scales()[k];
        let e = sim.halt(2.5, &x).expect("a runaway");
        let text = e.to_string();
        assert!(text.contains("t = 2.5"), "{text}");
        assert!(text.contains(m.plan().state_name(k)), "{text}");
        // A spring's deflection likewise.
        let k = m
            .plan()
            .state_index(m.handles().torsional_spring[3])
            .unwrap();
        let mut x = x0.clone();
        x[k] = -1e7 * m.nominal_scales()[k];
        let text = sim.halt(3.0, &x).expect("a runaway").to_string();
        assert!(text.contains("t = 3"), "{text}");
        assert!(text.contains(m.plan().state_name(k)), "{text}");
    }
}
