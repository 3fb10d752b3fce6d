//! The scenario's `[observer]`: estimating the downhole state from surface measurements
//! (SPEC §6, docs/observer.md).

use serde::{Deserialize, Serialize};

/// The surface channels an observer may read: the first six of `CHANNELS`; the downhole
/// ones after them (bit angle and speed) are what it exists to do without.
pub const SURFACE_CHANNELS: &[&str] = super::CHANNELS.split_at(super::ChannelId::SURFACE).0;

/// The two observer designs, scored the same way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObserverDesign {
    /// Linear observers with unknown torque on bit and a separate parameter fit.
    Adaptive,
    /// The extended Kalman filter baseline.
    Kalman,
}

impl ObserverDesign {
    /// The design's name as the scenario spells it.
    pub fn name(self) -> &'static str {
        match self {
            ObserverDesign::Adaptive => "adaptive",
            ObserverDesign::Kalman => "kalman",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
/// The adaptive observer of the paper: estimates the downhole states from surface channels.
pub struct ObserverSpec {
    /// Whether the observer runs.
    pub enabled: bool,
    /// "adaptive" (the paper's title: linear observers with an unknown torque on bit, and
    /// a separate parameter fit) or "kalman" (the baseline: an extended Kalman filter with
    /// the bit–rock law inside and its friction parameters as states). docs/observer.md.
    pub design: ObserverDesign,
    /// Update rate (Hz): the observer runs at the sample times of its channels.
    pub rate_hz: f64,
    /// Channels read for the torsional observer: "table_speed" and "current" (the motor
    /// voltage is its input), optionally "surface_torque"; the axial observer reads
    /// "hook_load".
    pub inputs: Vec<String>,
    /// Segments of the observer's own lumped model of pipe and collars (the kelly is one).
    pub pipe_segments: u32,
    /// Segments of the observer's collar model.
    pub collar_segments: u32,
    /// The model's inertias and stiffnesses are the string's times these (robustness studies).
    pub inertia_scale: f64,
    /// The model's stiffnesses are the string's times this.
    pub stiffness_scale: f64,
    /// Tuning of the unknown inputs' random walks: how fast the torque on bit may change
    /// (N m/s; 0 = automatic, [`ObserverSpec::tob_rate`]), and how fast the rock surface's speed under the bit may change
    /// (m/s²; the profile of Eq. 2 gives s_0 b² ω² ≈ 0.23 m/s² at 15 rad/s).
    pub tob_rate_n_m_s: f64,
    /// How fast the rock surface's speed under the bit may change (m/s²).
    pub surface_acceleration_m_s2: f64,
    /// The parameter estimator: on/off, its start values (0 = the `[rock]` value) and its
    /// memory (s).
    pub estimate_parameters: bool,
    /// The bit–rock law's parameters to fit, by their scenario names (`"rock.friction_mu0"`);
    /// empty: the law's default set (the paper's: μ₀ and α; RGD's: ζ). A user's law
    /// names none and is observed at its given parameters (docs/observer.md).
    pub fit_parameters: Vec<String>,
    /// Start values of the fitted parameters, in `fit_parameters`' order (the law's default
    /// set's order when `fit_parameters` is empty); 0 = the `[rock]` value times
    /// `initial_scale`. Each must lie in the fit's range of its parameter.
    pub initial_values: Vec<f64>,
    /// Start of a fitted parameter not given a start value: its `[rock]` value times this.
    pub initial_scale: f64,
    /// Start value of μ₀ under the paper's law (0 = as `initial_scale` says).
    pub initial_friction_mu0: f64,
    /// Start value of α under the paper's law (0 = as `initial_scale` says).
    pub initial_friction_alpha: f64,
    /// The estimator's memory (s).
    pub memory_s: f64,
    /// Detection thresholds: stuck while the estimated bit speed is below this (rad/s);
    /// bouncing while the estimated WOB is below this fraction of the applied WOB.
    pub stick_speed_rad_s: f64,
    /// Bouncing while the estimated WOB is below this fraction of the applied WOB.
    pub bounce_wob_fraction: f64,
    /// The lagged reconstruction: the half-width of its centred smoothing filter (s; it
    /// adds to the lag), and the fraction of the applied WOB below which the lagged WOB
    /// flags a bounce (the lagged WOB is the hook load's view of the WOB: it does not
    /// follow a 10–30 ms lift-off to zero).
    pub lagged_smoothing_s: f64,
    /// Half-width of the filter that differentiates the table speed and the hook load (s):
    /// the top drive's acceleration times its inertia is part of the surface torque, and
    /// over the pipe's small impedance its noise is amplified (docs/observer.md, measured).
    pub lagged_rate_window_s: f64,
    /// Bouncing (lagged) while the lagged WOB is below this fraction of the applied WOB.
    pub bounce_lagged_wob_fraction: f64,
    /// The observer's own view of the channels (noise, sample rate, delay per channel),
    /// separate from the drive's `[measurement]`: a drive's inner loops read fast local
    /// sensors, an observer the rig's logged or transmitted data.
    pub measurement: super::Measurement,
}

impl Default for ObserverSpec {
    fn default() -> Self {
        ObserverSpec {
            enabled: false,
            design: ObserverDesign::Adaptive,
            rate_hz: 100.0,
            inputs: vec!["table_speed".into(), "current".into(), "hook_load".into()],
            pipe_segments: 5,
            collar_segments: 5,
            inertia_scale: 1.0,
            stiffness_scale: 1.0,
            tob_rate_n_m_s: 0.0,
            surface_acceleration_m_s2: 0.25,
            estimate_parameters: true,
            fit_parameters: vec![],
            initial_values: vec![],
            initial_scale: 1.0,
            initial_friction_mu0: 0.0,
            initial_friction_alpha: 0.0,
            memory_s: 20.0,
            stick_speed_rad_s: 1.0,
            bounce_wob_fraction: 0.05,
            lagged_smoothing_s: 0.05,
            lagged_rate_window_s: 0.4,
            bounce_lagged_wob_fraction: 0.5,
            measurement: super::Measurement::default(),
        }
    }
}

/// The torque on bit's random-walk rate of a watching observer: fast, so that the estimate
/// follows the releases and the stick detection is quick (docs/observer.md).
pub const TOB_RATE_WATCHING: f64 = 3e4;
/// ... and of an observer that feeds the LQR: ten times slower. The closed loop plant +
/// observer + LQR of the Fig. 11 case is linearly stable up to between 2e4 and 3e4 N m/s
/// (`drillsim stability scenarios/fig11-observer.toml --set observer.tob_rate_n_m_s=…`);
/// the faster walk makes the estimates follow the controller's own action.
pub const TOB_RATE_FEEDING: f64 = 3e3;

impl ObserverSpec {
    /// The torque on bit's random-walk rate (N m/s): the configured one, or when 0 the
    /// automatic choice, `TOB_RATE_FEEDING` if the observer feeds the drive, else
    /// `TOB_RATE_WATCHING`.
    pub fn tob_rate(&self, feeds_drive: bool) -> f64 {
        if self.tob_rate_n_m_s > 0.0 {
            self.tob_rate_n_m_s
        } else if feeds_drive {
            TOB_RATE_FEEDING
        } else {
            TOB_RATE_WATCHING
        }
    }
}
