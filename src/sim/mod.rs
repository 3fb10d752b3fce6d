//! A simulation run: the drillstring model, its drive and the stick state as a hybrid
//! system for the integrator, plus the recording of outputs and metrics (SPEC §8).

pub mod metrics;

use crate::controllers::channels::{period, Channels};
pub use crate::controllers::setup::{drive_for, soft_speed_gains};
use crate::controllers::{Drive, Measurements};
use crate::model::laws::external;
use crate::model::SteadyDrilling;
use crate::model::{Drillstring, ModelError};
use crate::solver::{self, Crossing, HybridSystem, Options, SolveError, Stats};
use metrics::{Metrics, MetricsAccumulator};
use serde::Serialize;

/// Columns of the time series, with their units in the names.
pub const COLUMNS: &[&str] = &[
    "time_s",
    "table_speed_rad_s",
    "bit_speed_rad_s",
    "bit_angle_rad",
    "motor_current_a",
    "motor_voltage_v",
    "drive_torque_n_m",
    "surface_torque_n_m",
    "hook_load_n",
    "wob_n",
    "tob_n_m",
    "tob_friction_n_m",
    "tob_cutting_n_m",
    "rop_m_s",
    "depth_of_cut_m",
    "bit_axial_velocity_m_s",
    "drilled_depth_m",
    "stuck",
];
pub const NCOL: usize = 18;

/// Column index by name.
pub fn column(name: &str) -> usize {
    COLUMNS
        .iter()
        .position(|c| *c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

const EV_CONTACT: usize = 0;
const EV_STICK: usize = 1;
const EV_SWITCH: usize = 2;
const EV_SAMPLE: usize = 3;
const EV_CHANNEL: usize = 4;

/// The model in motion: what the integrator advances.
pub struct Simulation<'m> {
    pub model: &'m Drillstring,
    ws: crate::bondgraph::Workspace,
    u: [f64; external::COUNT],
    pub stuck: bool,
    pub drive: Drive,
    top_inertia: f64,
    bit_inertia: f64,
    inductance: f64,
    /// Sampled drive: the period, the next update and the held command.
    drive_period: Option<f64>,
    next_update: f64,
    held_command: f64,
    channels: Channels,
    kelly: KellyProbe,
    /// Scratch state and workspace for the at-rest stick test.
    rest: Vec<f64>,
    ws_rest: crate::bondgraph::Workspace,
    pub rows: Vec<[f64; NCOL]>,
    pub acc: MetricsAccumulator,
}

/// What the surface-torque measurement reads: the kelly spring's state, the node below it.
#[derive(Clone, Copy, Debug)]
struct KellyProbe {
    twist: usize,
    below_momentum: usize,
    below_inertia: f64,
    stiffness: f64,
    damping: f64,
}

impl KellyProbe {
    fn new(m: &Drillstring) -> Self {
        let st = |e| m.plan.state_index(e).expect("state");
        let below = st(m.handles.torsional_inertia[1]);
        let mut unit = vec![0.0; m.n_states()];
        unit[below] = 1.0;
        KellyProbe {
            twist: st(m.handles.torsional_spring[0]),
            below_momentum: below,
            below_inertia: 1.0 / m.speed(&unit, below),
            stiffness: m.segments[0].torsional_stiffness_n_m_rad,
            damping: m.segments[0].torsional_damping_n_m_s_rad,
        }
    }
}

impl<'m> Simulation<'m> {
    pub fn new(model: &'m Drillstring, drive: Drive, stuck: bool) -> Self {
        let bit_inertia = model.scenario.bit.inertia();
        let window =
            model.scenario.simulation.duration_s - model.scenario.simulation.metrics_window_s;
        let mut u = [0.0; external::COUNT];
        u[external::PROFILE] = 1.0;
        Simulation {
            model,
            ws: model.plan.workspace(),
            u,
            stuck,
            drive,
            top_inertia: model.top_inertia(),
            bit_inertia,
            inductance: model.scenario.motor.inductance_h,
            drive_period: period(model.scenario.measurement.drive_rate_hz),
            next_update: 0.0,
            held_command: f64::NAN,
            channels: Channels::new(&model.scenario.measurement),
            kelly: KellyProbe::new(model),
            rest: vec![0.0; model.n_states()],
            ws_rest: model.plan.workspace(),
            rows: vec![],
            acc: MetricsAccumulator::new(window.max(0.0)),
        }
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
        let i = &self.model.idx;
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
            hook_load: self.model.scenario.rig.derrick_stiffness_n_m * x[i.derrick],
            bit_angle: x[i.bit_angle],
            bit_speed: x[i.bit_momentum] / self.bit_inertia,
        }
    }

    /// Evaluates the whole graph at (t, x) into the workspace.
    #[inline]
    fn evaluate(&mut self, t: f64, x: &[f64]) {
        self.u[external::DRIVE] = match self.drive_period {
            None => {
                let m = self.drive_view(t, x);
                self.drive.command(&m)
            }
            Some(_) => {
                if self.held_command.is_nan() {
                    self.update_drive(t, x);
                }
                self.held_command
            }
        };
        self.u[external::STICK] = if self.stuck { 1.0 } else { 0.0 };
        self.model.plan.evaluate(t, x, &self.u, &mut self.ws);
    }

    /// Torque in the kelly compliance from the states (spring and damper).
    #[inline]
    fn surface_torque(&self, x: &[f64]) -> f64 {
        let k = &self.kelly;
        let rate = x[self.model.idx.table_momentum] / self.top_inertia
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
    fn update_drive(&mut self, t: f64, x: &[f64]) {
        let mut m = self.drive_view(t, x);
        self.channels.add_noise_to_continuous(&mut m);
        self.held_command = self.drive.command(&m);
        self.next_update = t + self.drive_period.unwrap_or(f64::INFINITY);
    }

    fn bit_speed(&self, x: &[f64]) -> f64 {
        x[self.model.idx.bit_momentum] / self.bit_inertia
    }

    fn wob(&self) -> f64 {
        self.model.plan.read(self.model.probes.wob, &self.ws)
    }
}

impl HybridSystem for Simulation<'_> {
    fn dim(&self) -> usize {
        self.model.n_states()
    }

    #[inline]
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.evaluate(t, x);
        self.model.plan.derivatives(&self.ws, dx);
    }

    fn n_events(&self) -> usize {
        5
    }

    fn crossing(&self, i: usize) -> Crossing {
        if i == EV_CONTACT {
            Crossing::Any
        } else {
            Crossing::Falling
        }
    }

    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64], fresh: bool) {
        if !fresh {
            self.evaluate(t, x);
        }
        let r = &self.model.scenario.rock;
        let q = x[self.model.idx.contact];
        let ddot = self
            .model
            .plan
            .read(self.model.probes.penetration_rate, &self.ws);
        let kq = r.contact_stiffness_n_m * q;
        g[EV_CONTACT] = kq.min(kq + r.contact_damping_n_s_m * ddot);
        // The drive's switch-on time, located like any other event.
        g[EV_SWITCH] = self.drive.switch_time().map_or(1.0, |ts| ts - t);
        g[EV_SAMPLE] = if self.drive_period.is_some() {
            self.next_update - t
        } else {
            1.0
        };
        g[EV_CHANNEL] = self.channels.time_to_next(t);
        let w = self.bit_speed(x);
        let br = &self.model.bit_rock;
        g[EV_STICK] = if self.stuck {
            br.stick_switch(self.wob(), 0.0, self.model.string_torque(&self.ws), true)
        } else if w.abs() > br.band(self.wob().max(0.0)) {
            br.stick_switch(self.wob(), w, 0.0, false)
        } else {
            // Inside the band, test sticking on the state the bit would have if stopped
            // now (its momentum reset, as at a stick event): the same evaluation the stuck
            // state then makes, so the switch is consistent to the last bit.
            self.rest.copy_from_slice(x);
            self.rest[self.model.idx.bit_momentum] = 0.0;
            let mut u = self.u;
            u[external::STICK] = 1.0;
            self.model
                .plan
                .evaluate(t, &self.rest, &u, &mut self.ws_rest);
            let wob = self.model.plan.read(self.model.probes.wob, &self.ws_rest);
            let excess = br.stick_switch(wob, 0.0, self.model.string_torque(&self.ws_rest), true);
            br.stick_switch(wob, w, 0.0, false).max(-excess)
        };
    }

    fn handle_event(&mut self, i: usize, t: f64, x: &mut [f64]) {
        match i {
            EV_CONTACT => {
                self.evaluate(t, x);
                let on = self.wob() > 0.0;
                self.acc.contact_change(t, on);
            }
            EV_SWITCH => self.drive.switch_on(x[self.model.idx.table_angle]),
            EV_SAMPLE => self.update_drive(t, x),
            EV_CHANNEL => {
                let raw = self.measure(t, x);
                self.channels.sample(&raw, false);
            }
            _ => {
                self.stuck = !self.stuck;
                if self.stuck {
                    x[self.model.idx.bit_momentum] = 0.0;
                }
                self.acc.stick_change(t, self.stuck);
            }
        }
    }

    #[inline]
    fn accepted(&mut self, t: f64, x: &[f64]) {
        let w = self.bit_speed(x);
        self.acc
            .step(t, w, x[self.model.idx.drilled_depth], self.stuck);
    }

    fn output(&mut self, t: f64, x: &[f64]) {
        self.evaluate(t, x);
        let md = self.model;
        let p = &md.probes;
        let read = |probe| md.plan.read(probe, &self.ws);
        let wob = read(p.wob).max(0.0);
        let w = self.bit_speed(x);
        let t_str = md.string_torque(&self.ws);
        let tob = md.bit_rock.torque(wob, w, t_str, self.stuck);
        let idx = &md.idx;
        let row = [
            t,
            x[idx.table_momentum] / self.top_inertia,
            w,
            x[idx.bit_angle],
            idx.flux.map_or(0.0, |f| x[f] / self.inductance),
            if idx.flux.is_some() {
                read(p.voltage)
            } else {
                0.0
            },
            read(p.drive_torque),
            read(p.surface_torque),
            md.scenario.rig.derrick_stiffness_n_m * x[idx.derrick],
            wob,
            read(p.tob),
            tob.friction,
            tob.cutting,
            read(p.rop),
            md.bit_rock.depth_of_cut(wob, w),
            x[idx.bit_axial_momentum] / md.scenario.bit.mass_kg,
            x[idx.drilled_depth],
            if self.stuck { 1.0 } else { 0.0 },
        ];
        self.acc.sample(&row);
        self.rows.push(row);
    }

    fn state_name(&self, i: usize) -> String {
        self.model.plan.state_name(i).to_string()
    }
}

/// Work and speed of a run.
#[derive(Clone, Debug, Serialize)]
pub struct SolverReport {
    pub method: &'static str,
    pub rtol: f64,
    pub atol: f64,
    pub states: usize,
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evals: u64,
    pub events: u64,
    pub wall_s: f64,
    pub simulated_s: f64,
    pub real_time_factor: f64,
}

/// Everything a run produces.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub rows: Vec<[f64; NCOL]>,
    pub metrics: Metrics,
    pub solver: SolverReport,
    pub steady: SteadyDrilling,
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("simulation failed")]
    Solve(#[from] SolveError),
    #[error("drive design")]
    Design(#[from] crate::linalg::care::CareError),
}

/// Runs the scenario of `model` from its initial state; `progress` receives the simulated time.
pub fn run(model: &Drillstring, progress: impl FnMut(f64)) -> Result<RunResult, SimError> {
    let start = std::time::Instant::now();
    let init = model.initial_state()?;
    let s = &model.scenario;
    let drive = drive_for(model, &init)?;
    let mut sim = Simulation::new(model, drive, init.stuck);
    let mut x = init.x.clone();
    let opts = Options {
        method: s.simulation.method,
        rtol: s.simulation.rtol,
        atol: s.simulation.atol,
        abs_scale: model.nominal_scales(),
        h0: 1e-5,
        h_max: s.simulation.max_step_s,
        max_steps: 200_000_000,
        output_interval: s.simulation.output_interval_s,
    };
    let stats: Stats = solver::integrate(
        &mut sim,
        0.0,
        &mut x,
        s.simulation.duration_s,
        &opts,
        progress,
    )?;
    let wall = start.elapsed().as_secs_f64();
    let metrics = sim.acc.finish(s.simulation.duration_s, &sim.rows);
    Ok(RunResult {
        rows: std::mem::take(&mut sim.rows),
        metrics,
        solver: SolverReport {
            method: s.simulation.method.describe(),
            rtol: s.simulation.rtol,
            atol: s.simulation.atol,
            states: model.n_states(),
            steps: stats.steps,
            rejected_steps: stats.rejected,
            rhs_evals: stats.rhs_evals,
            events: stats.events,
            wall_s: wall,
            simulated_s: s.simulation.duration_s,
            real_time_factor: s.simulation.duration_s / wall.max(1e-9),
        },
        steady: init.steady,
    })
}
