//! The bit at lag, from the surface channels alone (docs/observer.md, "The bit at lag").
//!
//! What happens at the bit reaches the surface one wave travel time later, so the surface
//! data up to now hold the whole answer for the bit one travel time ago. Torsion: the string
//! torque at the surface (the torque sub's reading, or the motor's torque n K_m I less the
//! top drive's inertia times its acceleration and the table's damping) and the table speed
//! go down the pipe and the collars as travelling waves ([`super::wave::Line`]), with the mud
//! torque of each stretch lumped; the bit takes the collars' bottom torque less its own mud
//! torque. Axial: the force into the pipe's top (the top mass's weight less the hook load
//! and its inertia force, its velocity the block's plus the derrick spring's rate) goes
//! down the same way with the buoyed weights and the linearised mud drag; the WOB is the
//! bottom's compression plus the bit's weight. The surface signals are smoothed and
//! differentiated by a centred Savitzky–Golay filter, whose half-width adds to the lag.
//!
//! The same lines give the real-time predictor its input: the downgoing wave arriving at the
//! bottom of the pipe now ([`super::wave::Line::incoming`]).

use super::chain::LinearModel;
use super::wave::{cells_of_section, gaussian_kernel, Cell, Line, Smoother};
use crate::controllers::Measurements;
use crate::model::geometry::{SectionKind, Segment};

/// The pipe's cells: enough that the mud torque lumped at their junctions acts like the
/// distributed one (the stretch between junctions is 1/8 of the pipe).
const PIPE_CELLS: usize = 8;
/// The collars' cells.
const COLLAR_CELLS: usize = 2;
/// The lagged stick state's thresholds, in multiples of `observer.stick_speed_rad_s`.
const STICK_IN: f64 = 3.0;
const STICK_OUT: f64 = 4.0;
/// Half-width of the lagged stick state's majority vote, in samples.
const STICK_VOTE_SAMPLES: usize = 5;

/// What the surface data say of the bit one travel time ago.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Lagged {
    /// The time the torsional estimates are of (s): now less the torsional lag.
    pub time_s: f64,
    /// The time the axial estimates are of (s).
    pub axial_time_s: f64,
    /// Bit speed (rad/s).
    pub bit_speed_rad_s: f64,
    /// Torque on bit (N m).
    pub tob_n_m: f64,
    /// Weight on bit (N).
    pub wob_n: f64,
    /// Stuck, by the lagged bit speed (with hysteresis: in below three times the stick
    /// threshold, out above four times it; and a majority vote over ±5 samples, ±50 ms at
    /// 100 Hz).
    pub stuck: bool,
    /// Off bottom or nearly, by the lagged WOB.
    pub bouncing: bool,
    /// Whether the lines are past their start-up (their histories filled by data).
    pub valid: bool,
}

/// Travel time and impedance of a uniform section from its lumped segments: τ = Σ √(J/k),
/// Z = √(J k) of a segment (the same for every segment of a section).
fn section_line(
    segs: &[&Segment],
    inertia: impl Fn(&Segment) -> f64,
    stiffness: impl Fn(&Segment) -> f64,
) -> (f64, f64) {
    let tau = segs
        .iter()
        .map(|g| (inertia(g) / stiffness(g)).sqrt())
        .sum();
    let z = segs
        .first()
        .map_or(1.0, |g| (inertia(g) * stiffness(g)).sqrt());
    (tau, z)
}

/// The lagged reconstruction of a run's observer.
#[derive(Clone, Debug)]
pub struct Reconstruction {
    torsion: Line,
    axial: Line,
    pipe_cells: usize,
    speed: Smoother,
    torque: Smoother,
    hook: Smoother,
    torque_sub: bool,
    /// The incoming wave's spread by the pipe's material damping (the predictor's input):
    /// a kernel's weights over consecutive samples.
    kernel_weights: Vec<f64>,
    torque_per_amp: f64,
    top_inertia: f64,
    top_damping: f64,
    top_mass: f64,
    top_force: f64,
    top_axial_damping: f64,
    derrick_stiffness: f64,
    bit_mud_torque: f64,
    bit_weight: f64,
    torsional_delay: f64,
    axial_delay: f64,
    stick_speed: f64,
    bounce_wob: f64,
    started: Option<f64>,
    raw_stuck: bool,
    /// The last 2 `vote` + 1 lagged estimates (a ring): the stick state's majority vote.
    recent: Vec<Lagged>,
    recent_head: usize,
    vote: usize,
    /// The pipe's impedance (the predictor's).
    pub pipe_impedance: f64,
    /// The latest lagged estimates.
    pub out: Lagged,
}

/// What the reconstruction needs of the scenario beyond the observer's chains.
pub struct Setup<'a> {
    /// The observer's segments (kelly first).
    pub segments: &'a [Segment],
    /// The observer's period (s).
    pub period: f64,
    /// Half-width of the value filter (s).
    pub smoothing_s: f64,
    /// Half-width of the derivative filter (s).
    pub rate_window_s: f64,
    /// Whether the surface torque is read (a torque sub).
    pub torque_sub: bool,
    /// n K_m (N m/A).
    pub torque_per_amp: f64,
    /// The derrick spring (N/m).
    pub derrick_stiffness: f64,
    /// The pump's pulsation (amplitude m³/s, ω rad/s), none without circulation.
    pub pulsation: (f64, f64),
    /// The channels' delays: torsional (the table speed's), axial (the hook load's) (s).
    pub delays: (f64, f64),
    /// Stuck below this bit speed (rad/s).
    pub stick_speed: f64,
    /// Bouncing below this WOB (N).
    pub bounce_wob: f64,
}

impl Reconstruction {
    /// The reconstruction on the observer's own chains `tm` (torsional) and `am` (axial).
    pub fn new(setup: &Setup, tm: &LinearModel, am: &LinearModel) -> Self {
        let segs = setup.segments;
        let h = setup.period;
        let of = |kind: SectionKind| -> Vec<(usize, &Segment)> {
            segs.iter()
                .enumerate()
                .filter(|(_, g)| g.section == kind)
                .collect()
        };
        let pipe = of(SectionKind::Pipe);
        let collar = of(SectionKind::Collar);
        let mut torsion_cells: Vec<Cell> = vec![];
        let mut axial_cells: Vec<Cell> = vec![];
        let mut pipe_cells = 0;
        let mut pipe_impedance = 1.0;

        for (is_pipe, section, count) in [(true, &pipe, PIPE_CELLS), (false, &collar, COLLAR_CELLS)]
        {
            if section.is_empty() {
                continue;
            }
            let gs: Vec<&Segment> = section.iter().map(|(_, g)| *g).collect();
            let (tau, z) =
                section_line(&gs, |g| g.inertia_kg_m2, |g| g.torsional_stiffness_n_m_rad);
            // The chains' ground terms of these nodes (the kelly is node 0).
            let ground: f64 = section.iter().map(|(i, _)| tm.ground[*i]).sum();
            // The material damping's time c/k, the same for every segment of a section
            // whatever their count.
            let spread = gs[0].torsional_damping_n_m_s_rad / gs[0].torsional_stiffness_n_m_rad;
            // The wall's friction torque in an inclined well (0 in a vertical one).
            let wall: f64 = section.iter().map(|(i, _)| tm.force[*i]).sum();
            let cells = cells_of_section(tau, z, ground, wall, 0.0, spread, count, h);
            if is_pipe {
                pipe_cells = cells.len();
                pipe_impedance = z;
            }
            torsion_cells.extend(cells);
            let (tau_a, z_a) = section_line(&gs, |g| g.mass_kg, |g| g.axial_stiffness_n_m);
            let ground_a: f64 = section.iter().map(|(i, _)| am.ground[*i]).sum();
            let load: f64 = section.iter().map(|(i, _)| am.force[*i]).sum();
            let pulse: f64 = section
                .iter()
                .map(|(i, _)| am.b[(*i, 1)] * am.inertia[*i])
                .sum();
            let spread_a = gs[0].axial_damping_n_s_m / gs[0].axial_stiffness_n_m;
            axial_cells.extend(cells_of_section(
                tau_a, z_a, ground_a, load, pulse, spread_a, count, h,
            ));
        }
        // The predictor's incoming wave, spread by the pipe's material damping on its way
        // down.
        let pipe_spread = (torsion_cells[..pipe_cells]
            .iter()
            .map(|c| c.spread * c.tau)
            .sum::<f64>())
        .sqrt();
        let kernel = gaussian_kernel(pipe_spread, h);
        let reach = kernel.first().map_or(0.0, |k| -k.0);
        let w = (setup.smoothing_s / h).round() as usize;
        let wd = (setup.rate_window_s / h).round() as usize;
        let n = am.inertia.len();
        Reconstruction {
            torsion: Line::new(torsion_cells, h, (0.0, 0.0), reach),
            axial: Line::new(axial_cells, h, setup.pulsation, 0.0),
            kernel_weights: kernel.iter().map(|k| k.1).collect(),
            pipe_cells,
            speed: Smoother::new(w, wd, h),
            torque: Smoother::new(w, wd, h),
            hook: Smoother::new(w, wd, h),
            torque_sub: setup.torque_sub,
            torque_per_amp: setup.torque_per_amp,
            top_inertia: tm.inertia[0],
            top_damping: tm.ground[0],
            top_mass: am.inertia[0],
            top_force: am.force[0],
            top_axial_damping: am.ground[0],
            derrick_stiffness: setup.derrick_stiffness,
            bit_mud_torque: tm.ground[tm.ground.len() - 1],
            bit_weight: am.force[n - 1],
            torsional_delay: setup.delays.0,
            axial_delay: setup.delays.1,
            stick_speed: setup.stick_speed,
            bounce_wob: setup.bounce_wob,
            started: None,
            raw_stuck: false,
            recent: vec![Lagged::default(); 2 * STICK_VOTE_SAMPLES.max(1) + 1],
            recent_head: 0,
            vote: STICK_VOTE_SAMPLES.max(1),
            pipe_impedance,
            out: Lagged::default(),
        }
    }

    /// The torsional lag (s): channel delay, smoothing, the stick vote's wait and the
    /// travel time to the bit.
    pub fn torsional_lag(&self, period: f64) -> f64 {
        self.torsional_delay
            + (self.speed.half_width() + self.vote) as f64 * period
            + self.torsion.travel_time()
    }

    /// The axial lag (s).
    pub fn axial_lag(&self, period: f64) -> f64 {
        self.axial_delay
            + (self.hook.half_width() + self.vote) as f64 * period
            + self.axial.travel_time()
    }

    /// One sample of the surface channels `m` (held values, taken one channel delay before
    /// `m.t`) and the block speed (m/s, down); `period` is the sample period.
    pub fn update(&mut self, m: &Measurements, block_speed: f64, period: f64) {
        let start = *self.started.get_or_insert(m.t);
        let lag_w = self.speed.half_width() as f64 * period;
        let [w, dw, _] = self.speed.push(m.table_speed);
        let [t_raw, _, _] = self.torque.push(if self.torque_sub {
            m.surface_torque
        } else {
            m.current
        });
        let t_top = if self.torque_sub {
            t_raw
        } else {
            self.torque_per_amp * t_raw - self.top_damping * w - self.top_inertia * dw
        };
        let t_tors = m.t - self.torsional_delay - lag_w;
        let (tb, bottom) = self.torsion.push(t_tors, [w, t_top]);
        let [hl, dhl, d2hl] = self.hook.push(m.hook_load);
        let k = self.derrick_stiffness;
        let v_top = block_speed + dhl / k;
        let f_top = self.top_force - hl - self.top_mass * d2hl / k - self.top_axial_damping * v_top;
        let t_ax = m.t - self.axial_delay - lag_w;
        let (ta, bottom_a) = self.axial.push(t_ax, [v_top, f_top]);
        let w_bit = bottom[0];
        // The stick state at lag, with hysteresis: in below STICK_IN, out above STICK_OUT
        // times the stick threshold. Higher than the real-time detector's: the string blurs
        // the bit's speed by about 0.2 s, so at a stick's start or end the lagged speed is
        // still a few rad/s where the true one has its kink (docs/observer.md, measured).
        self.raw_stuck = if self.raw_stuck {
            w_bit.abs() < STICK_OUT * self.stick_speed
        } else {
            w_bit.abs() < STICK_IN * self.stick_speed
        };
        let raw = Lagged {
            time_s: tb,
            axial_time_s: ta,
            bit_speed_rad_s: w_bit,
            tob_n_m: bottom[1] - self.bit_mud_torque * w_bit,
            wob_n: bottom_a[1] + self.bit_weight,
            stuck: self.raw_stuck,
            bouncing: bottom_a[1] + self.bit_weight < self.bounce_wob,
            // Past the start-up: the bottom's estimates rest on data, not on the histories'
            // constant start.
            valid: tb >= start && ta >= start,
        };
        // The estimates leave `vote` samples later, their stick state the majority of the
        // samples within `vote` either side: a stick or slip shorter than that is the lagged
        // speed's noise, and the lag has room for the wait.
        let n = self.recent.len();
        self.recent_head = (self.recent_head + 1) % n;
        self.recent[self.recent_head] = raw;
        let mut out = self.recent[(self.recent_head + n - self.vote) % n];
        let stuck_votes = self.recent.iter().filter(|l| l.stuck).count();
        out.stuck = stuck_votes > self.vote;
        out.valid &= self.recent.iter().all(|l| l.valid);
        self.out = out;
    }

    /// The downgoing torsional invariant arriving at the pipe's bottom at `t` (rad/s; with
    /// the pipe's impedance): what the predictor of the collars and bit is driven by.
    pub fn incoming(&self, t: f64) -> f64 {
        self.torsion
            .incoming(self.pipe_cells, t, &self.kernel_weights)
    }
}
