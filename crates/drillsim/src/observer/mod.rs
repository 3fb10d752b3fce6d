//! The adaptive observer (SPEC §6, the paper's title; docs/observer.md): the downhole state
//! from surface measurements only, the bit–rock law's friction parameters fitted to it,
//! and stick-slip and bit-bounce detected from the estimates.
//!
//! Design (modular, as in the friction-observer literature: states first, then the law):
//! 1. a torsional observer on a lumped chain model of the string and the DC motor
//!    ([`chain::torsional`]) with the torque on bit as an unknown input (a random-walk
//!    state), reading the table speed and the motor current (and optionally the surface
//!    torque), driven by the motor voltage;
//! 2. an axial observer on the axial chain with the derrick spring ([`chain::axial`]), the
//!    WOB as its unknown input, reading the hook load, driven by the block speed and the
//!    pump's pulsation;
//! 3. the bit one wave travel time ago, reconstructed from the surface channels by the
//!    travelling waves ([`lagged`], [`wave`]): the *lagged* estimates;
//! 4. a least-squares estimator of the law's named parameters (the paper's μ₀ and α of
//!    Eq. 8 by default; [`crate::bitlaws::Fittable`]) on the lagged bit speed, torque and
//!    WOB ([`estimator`]);
//! 5. the bit *now*: the collars and bit driven by the wave arriving at the pipe's bottom,
//!    with the fitted law ([`predictor`]): the real-time estimates.
//!
//! Both linear observers have the stationary Kalman–Bucy gain (the dual CARE, solved by
//! `linalg::care`) and are discretised exactly at their sample period (`linalg::expm`), so
//! an update is two small dense matrix–vector products and no allocation.

pub mod chain;
pub mod estimator;
pub mod kalman;
pub mod lagged;
pub mod predictor;
pub mod wave;

use crate::bitlaws::fit::MAX_FIT;
use crate::bitlaws::Fittable;
use crate::controllers::Measurements;
use crate::drives::ChannelId;
use crate::linalg::care::{self, CareError};
use crate::model::Params;
use chain::LinearModel;
use estimator::FrictionEstimator;
use faer::Mat;

/// A linear observer discretised at its period: z ← Φ z + Γ [u; y], in scaled states.
#[derive(Clone, Debug)]
pub struct LinearObserver {
    n: usize,
    m: usize,
    phi: Vec<f64>,
    gamma: Vec<f64>,
    z: Vec<f64>,
    next: Vec<f64>,
    scale: Vec<f64>,
    /// The continuous observer ż = (A − L C) z + [B L] [u; y], row-major, for the
    /// linearisation of plant + observer + drive (`analysis::stability`).
    a_cl: Vec<f64>,
    inputs: Vec<f64>,
    /// The model's constant load ([`LinearModel::drift`]), scaled, and its exact step over
    /// a period; both empty without one.
    drift: Vec<f64>,
    drift_step: Vec<f64>,
    /// Eigenvalues of the continuous error dynamics A − L C (1/s), for the docs and tests.
    pub error_poles: Vec<[f64; 2]>,
}

impl LinearObserver {
    /// The stationary Kalman–Bucy gain L = P Cᵀ V⁻¹ (P from the dual CARE) for the model's
    /// process noise and the measurement noise `noise` (standard deviations), then the exact
    /// zero-order-hold discretisation of ż = (A − L C) z + B u + L y over `period`.
    pub fn design(model: &LinearModel, noise: &[f64], period: f64) -> Result<Self, CareError> {
        let n = model.a.nrows();
        let (nu, ny) = (model.b.ncols(), model.c.nrows());
        let d = &model.scale;
        // Scaled states z = D z̃: balanced entries for the Riccati solver.
        let a = Mat::<f64>::from_fn(n, n, |i, j| model.a[(i, j)] * d[j] / d[i]);
        let b = Mat::<f64>::from_fn(n, nu, |i, j| model.b[(i, j)] / d[i]);
        let c = Mat::<f64>::from_fn(ny, n, |i, j| model.c[(i, j)] * d[j]);
        let w = Mat::<f64>::from_fn(n, n, |i, j| {
            if i == j {
                model.process[i] / (d[i] * d[i])
            } else {
                0.0
            }
        });
        let v = Mat::<f64>::from_fn(
            ny,
            ny,
            |i, j| if i == j { noise[i] * noise[i] } else { 0.0 },
        );
        let sol = care::solve(&a.transpose().to_owned(), &c.transpose().to_owned(), &w, &v)?;
        let v_inv = Mat::<f64>::from_fn(ny, ny, |i, j| {
            if i == j {
                1.0 / (noise[i] * noise[i])
            } else {
                0.0
            }
        });
        let l = &sol.x * c.transpose() * &v_inv;
        let a_cl = &a - &l * &c;
        let poles = a_cl
            .eigenvalues()
            .map_err(|e| CareError::Check(format!("{e:?}")))?
            .iter()
            .map(|z| [z.re, z.im])
            .collect();
        let inputs =
            Mat::<f64>::from_fn(
                n,
                nu + ny,
                |i, j| if j < nu { b[(i, j)] } else { l[(i, j - nu)] },
            );
        let (phi, gamma) = crate::linalg::expm::zoh(&a_cl, &inputs, period);
        let drift: Vec<f64> = model.drift.iter().zip(d).map(|(r, di)| r / di).collect();
        let drift_step = if drift.is_empty() {
            vec![]
        } else {
            let col = Mat::<f64>::from_fn(n, 1, |i, _| drift[i]);
            let (_, g) = crate::linalg::expm::zoh(&a_cl, &col, period);
            (0..n).map(|i| g[(i, 0)]).collect()
        };
        let m = nu + ny;
        Ok(LinearObserver {
            n,
            m,
            a_cl: (0..n * n).map(|k| a_cl[(k / n, k % n)]).collect(),
            inputs: (0..n * m).map(|k| inputs[(k / m, k % m)]).collect(),
            phi: (0..n * n).map(|k| phi[(k / n, k % n)]).collect(),
            gamma: (0..n * m).map(|k| gamma[(k / m, k % m)]).collect(),
            z: vec![0.0; n],
            next: vec![0.0; n],
            scale: d.clone(),
            drift,
            drift_step,
            error_poles: poles,
        })
    }

    /// Takes the estimate of another observer of the same model (a mode switch).
    pub fn take(&mut self, other: &LinearObserver) {
        self.z.copy_from_slice(&other.z);
    }

    /// Sets state i of the estimate (in the model's units).
    pub fn set_state(&mut self, i: usize, value: f64) {
        self.z[i] = value / self.scale[i];
    }

    /// Sets the estimate (in the model's units).
    pub fn set(&mut self, z: &[f64]) {
        for ((zi, v), d) in self.z.iter_mut().zip(z).zip(&self.scale) {
            *zi = v / d;
        }
    }

    /// One update with the inputs and measurements held over the last period.
    #[inline]
    pub fn update(&mut self, uy: &[f64]) {
        debug_assert_eq!(uy.len(), self.m);
        let (n, m) = (self.n, self.m);
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            let mut s: f64 = row.iter().zip(&self.z).map(|(p, z)| p * z).sum();
            let g = &self.gamma[i * m..(i + 1) * m];
            s += g.iter().zip(uy).map(|(p, v)| p * v).sum::<f64>();
            self.next[i] = s;
        }
        for (v, c) in self.next.iter_mut().zip(&self.drift_step) {
            *v += c;
        }
        std::mem::swap(&mut self.z, &mut self.next);
    }

    /// State i of the estimate, in the model's units.
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        self.z[i] * self.scale[i]
    }

    /// The estimate in scaled states (each of order one).
    pub fn scaled(&self) -> &[f64] {
        &self.z
    }

    /// Sets the estimate in scaled states.
    pub fn set_scaled(&mut self, z: &[f64]) {
        self.z.copy_from_slice(z);
    }

    /// The continuous observer's rate ż = (A − L C) z + [B L] uy at the current estimate,
    /// in scaled states.
    pub fn derivative(&self, uy: &[f64], dz: &mut [f64]) {
        let (n, m) = (self.n, self.m);
        for (i, d) in dz.iter_mut().enumerate().take(n) {
            let row = &self.a_cl[i * n..(i + 1) * n];
            let g = &self.inputs[i * m..(i + 1) * m];
            *d = row.iter().zip(&self.z).map(|(p, z)| p * z).sum::<f64>()
                + g.iter().zip(uy).map(|(p, v)| p * v).sum::<f64>();
        }
        for (d, c) in dz.iter_mut().zip(&self.drift) {
            *d += c;
        }
    }
}

/// What the observer knows at its last update.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Estimates {
    /// Bit speed now (rad/s): the adaptive design's predictor, or the Kalman filter's.
    pub bit_speed_rad_s: f64,
    /// The bit speed an observer-fed drive reads: the torsional chain observer's (or the
    /// Kalman filter's), the estimate `analysis::stability` linearises.
    pub feedback_bit_speed_rad_s: f64,
    /// Table angle − bit angle (rad).
    pub twist_rad: f64,
    /// Torque on bit (N m).
    pub tob_n_m: f64,
    /// Weight on bit (N).
    pub wob_n: f64,
    /// Bit axial velocity (m/s, down).
    pub bit_axial_velocity_m_s: f64,
    /// The estimate of μ₀ (the paper's law; NaN under another).
    pub friction_mu0: f64,
    /// The estimate of α (the paper's law; NaN under another).
    pub friction_alpha: f64,
    /// The estimates of the fitted parameters, in the fit set's order
    /// ([`Observer::fit_names`]; the first `fit.len`).
    #[serde(skip)]
    pub fitted: [f64; MAX_FIT],
    /// Stick detected.
    pub stuck: bool,
    /// Bit bounce detected.
    pub bouncing: bool,
    /// The pipe's middle (for the two-mode LQR): its speed, and the twist from the table
    /// to it (rad).
    pub middle_speed_rad_s: f64,
    /// Twist from the table to the pipe's middle (rad).
    pub middle_twist_rad: f64,
    /// The bit one travel time ago, from the surface data up to now.
    pub lagged: lagged::Lagged,
}

/// The observer of a run: both linear observers, the estimator, the detectors.
#[derive(Clone, Debug)]
pub struct Observer {
    torsional: LinearObserver,
    /// The same observer with the stuck bit's speed, 0, as one more measurement: the mode
    /// while the estimates say the bit is stuck (the Karnopp stick state of SPEC §4, seen
    /// from the surface).
    torsional_stuck: LinearObserver,
    stuck_mode: bool,
    axial: LinearObserver,
    torsional_model: LinearModel,
    axial_model: LinearModel,
    /// The friction parameters' fit.
    pub estimator: FrictionEstimator,
    surface_torque: bool,
    /// Update period (s).
    pub period: f64,
    /// Time of the next update (s).
    pub next_update: f64,
    q_mean: f64,
    q_amplitude: f64,
    q_omega: f64,
    stick_speed: f64,
    restart_speed: f64,
    bounce_wob: f64,
    /// The estimates of the last update.
    pub estimates: Estimates,
    /// The observer's view of the measurements (`[observer.measurement]`).
    pub channels: crate::controllers::channels::Channels,
    uy_t: [f64; 6],
    uy_a: [f64; 4],
    /// The pipe's middle on the observer's chain: node k and the fraction below it.
    middle: (usize, f64),
    /// The Kalman baseline, when `observer.design = "kalman"`: it replaces the torsional
    /// observers and the parameter fit (the axial observer is shared).
    kalman: Option<kalman::KalmanFilter>,
    /// The lagged reconstruction (both designs).
    pub reconstruction: lagged::Reconstruction,
    /// The real-time predictor of the bit (the adaptive design's bit speed now).
    pub predictor: predictor::BitPredictor,
}

/// The stuck bit's speed as a pseudo-measurement: 0, trusted to this (rad/s). Loose enough
/// that the surface data can pull a falsely stuck estimate free (it is released once its
/// speed passes twice the detection threshold, or its torque the rock's capacity).
const STUCK_SPEED_NOISE: f64 = 0.3;

/// The measurement noise an observer assumes for a channel: its configured noise, or a
/// floor that keeps the design well posed for noise-free channels.
fn assumed_noise(sigma: f64, floor: f64) -> f64 {
    sigma.max(floor)
}

impl Observer {
    /// Designs the observer of a validated scenario (its `[observer]` section).
    pub fn new(s: &Params) -> Result<Self, CareError> {
        let o = s.observer();
        let period = 1.0 / o.rate_hz;
        let surface_torque = s.observer_reads(ChannelId::SurfaceTorque);
        let tm = chain::torsional(s, surface_torque);
        let am = chain::axial(s);
        let ms = &o.measurement;
        let mut noise_t = vec![
            assumed_noise(ms.table_speed.noise, 1e-3),
            assumed_noise(ms.current.noise, 0.1),
        ];
        if surface_torque {
            noise_t.push(assumed_noise(ms.surface_torque.noise, 10.0));
        }
        let noise_a = [assumed_noise(ms.hook_load.noise, 100.0)];
        let torsional = LinearObserver::design(&tm, &noise_t, period)?;
        let mut stuck_model = tm.clone();
        let ny = tm.c.nrows();
        stuck_model.c = Mat::from_fn(ny + 1, tm.a.nrows(), |i, j| {
            if i < ny {
                tm.c[(i, j)]
            } else if j == tm.bit_speed {
                1.0
            } else {
                0.0
            }
        });
        let mut noise_stuck = noise_t.clone();
        noise_stuck.push(STUCK_SPEED_NOISE);
        let torsional_stuck = LinearObserver::design(&stuck_model, &noise_stuck, period)?;
        let axial = LinearObserver::design(&am, &noise_a, period)?;
        let (start, fit) = s.observer_start();
        let kalman = (o.design == crate::scenario::ObserverDesign::Kalman).then(|| {
            kalman::KalmanFilter::new(&tm, &noise_t, start, fit, o.stick_speed_rad_s, period)
        });
        let (mu0, alpha) = estimator::paper_values(&start);
        let mut fitted = [0.0; MAX_FIT];
        for (k, &i) in fit.indices().iter().enumerate() {
            fitted[k] = start.fit_parameter(i);
        }
        let segments = chain::observer_segments(s);
        let delay = |c: &crate::scenario::Channel| {
            if c.sample_rate_hz > 0.0 {
                c.delay_s
            } else {
                0.0
            }
        };
        let reconstruction = lagged::Reconstruction::new(
            &lagged::Setup {
                segments: &segments,
                period,
                smoothing_s: o.lagged_smoothing_s,
                rate_window_s: o.lagged_rate_window_s,
                torque_sub: surface_torque,
                torque_per_amp: s.motor().gear_ratio * s.motor().torque_constant_n_m_a,
                derrick_stiffness: s.rig().derrick_stiffness_n_m,
                pulsation: if s.mud().flow_mean_m3_s > 0.0 {
                    (s.mud().flow_amplitude_m3_s, s.mud().flow_frequency_rad_s)
                } else {
                    (0.0, 0.0)
                },
                delays: (delay(&ms.table_speed), delay(&ms.hook_load)),
                stick_speed: o.stick_speed_rad_s,
                bounce_wob: o.bounce_lagged_wob_fraction * s.operation().wob_n,
            },
            &tm,
            &am,
        );
        // The BHA the predictor turns: the collars' nodes and the bit (the chain's last).
        let collar_nodes: Vec<usize> = segments
            .iter()
            .enumerate()
            .filter(|(_, g)| g.section == crate::model::geometry::SectionKind::Collar)
            .map(|(i, _)| i)
            .chain(std::iter::once(tm.inertia.len() - 1))
            .collect();
        let predictor = predictor::BitPredictor::new(
            collar_nodes.iter().map(|&i| tm.inertia[i]).sum(),
            collar_nodes.iter().map(|&i| tm.ground[i]).sum(),
            reconstruction.pipe_impedance,
            period,
            s.operation().rotary_speed_rad_s,
        )
        .with_wall(collar_nodes.iter().map(|&i| tm.force[i]).sum());
        Ok(Observer {
            torsional,
            torsional_stuck,
            stuck_mode: false,
            axial,
            torsional_model: tm,
            axial_model: am,
            estimator: FrictionEstimator::new(s, start, fit, period),
            surface_torque,
            period,
            next_update: 0.0,
            q_mean: s.mud().flow_mean_m3_s,
            q_amplitude: s.mud().flow_amplitude_m3_s,
            q_omega: s.mud().flow_frequency_rad_s,
            stick_speed: o.stick_speed_rad_s,
            restart_speed: s.operation().rotary_speed_rad_s,
            bounce_wob: o.bounce_wob_fraction * s.operation().wob_n,
            estimates: Estimates {
                friction_mu0: mu0,
                friction_alpha: alpha,
                fitted,
                ..Default::default()
            },
            channels: crate::controllers::channels::Channels::new(&o.measurement),
            uy_t: [0.0; 6],

            uy_a: [0.0; 4],
            middle: crate::model::geometry::middle_of_pipe(&segments),
            kalman,
            reconstruction,
            predictor,
        })
    }

    /// Starts both observers at the states their models give for the first measurements:
    /// the string turning steadily at the table's speed with the load the current carries,
    /// and hanging at rest at the measured hook load.
    pub fn start(&mut self, m: &Measurements, torque_per_amp: f64, derrick_stiffness: f64) {
        let z = self
            .torsional_model
            .torsional_steady(m.table_speed, m.current, torque_per_amp);
        self.torsional.set(&z);
        if let Some(k) = &mut self.kalman {
            k.start(&z);
        }
        let za = self
            .axial_model
            .axial_static(m.hook_load, derrick_stiffness);
        self.axial.set(&za);
        self.next_update = m.t + self.period;
        self.read_out();
    }

    /// One update at a sample time: the inputs and measurements `m` (through the channels:
    /// sampled, noisy, delayed), the block speed, and the time for the pump's pulsation.
    pub fn update(&mut self, m: &Measurements, block_speed: f64) {
        let (nu_t, nu_a) = (1, 3);
        self.uy_t[0] = m.voltage;
        self.uy_t[nu_t] = m.table_speed;
        self.uy_t[nu_t + 1] = m.current;
        let ny_t = if self.surface_torque {
            self.uy_t[nu_t + 2] = m.surface_torque;
            3
        } else {
            2
        };
        if let Some(k) = &mut self.kalman {
            let wob = self.estimates.wob_n;
            k.update(m.voltage, &self.uy_t[nu_t..nu_t + ny_t], wob);
        } else if self.stuck_mode {
            self.uy_t[nu_t + ny_t] = 0.0;
            self.torsional_stuck.update(&self.uy_t[..nu_t + ny_t + 1]);
        } else {
            self.torsional.update(&self.uy_t[..nu_t + ny_t]);
        }
        let dq = self.q_amplitude
            * (self.q_omega * m.t).sin()
            * if self.q_mean > 0.0 { 1.0 } else { 0.0 };
        self.uy_a[0] = 1.0;
        self.uy_a[1] = dq;
        self.uy_a[2] = block_speed;
        self.uy_a[nu_a] = m.hook_load;
        self.axial.update(&self.uy_a);
        self.next_update = m.t + self.period;
        self.read_out();
        self.reconstruction.update(m, block_speed, self.period);
        let lagged = self.reconstruction.out;
        self.estimates.lagged = lagged;
        if let Some(k) = &self.kalman {
            self.estimates.stuck = k.stuck;
            self.estimates.friction_mu0 = k.mu0();
            self.estimates.friction_alpha = k.alpha();
            for (v, j) in self.estimates.fitted.iter_mut().zip(0..k.fit().len) {
                *v = k.value(j);
            }
            return;
        }
        let e = self.estimates;
        // Mode: stuck once the bit speed estimate falls into the band; slipping again when the
        // torque the stuck bit takes exceeds what the rock can hold (the law's capacity at
        // the estimated WOB and parameters).
        let load = self.torsional_model.load[0].0;
        if !self.stuck_mode && e.bit_speed_rad_s.abs() < self.stick_speed {
            // Stuck: the bit's speed joins the measurements.
            self.stuck_mode = true;
            self.torsional_stuck.take(&self.torsional);
            self.torsional_stuck.set_state(load, e.tob_n_m);
        } else if self.stuck_mode
            && (e.tob_n_m.abs() > self.estimator.capacity(e.wob_n.max(0.0), e.tob_n_m)
                || e.bit_speed_rad_s.abs() > 2.0 * self.stick_speed)
        {
            // Free: at release the torque on bit falls from the capacity to the sliding law,
            // lower the faster the bit turns (SPEC §4). The restart value is the sliding law
            // at the start parameters and the set speed (restarting at the band's edge, at the
            // peak, makes the estimate lag the release: docs/observer.md, measured).
            self.stuck_mode = false;
            self.torsional.take(&self.torsional_stuck);
            let restart = self
                .estimator
                .sliding_torque(e.wob_n.max(0.0), self.restart_speed);
            self.torsional.set_state(load, restart);
        }
        self.estimates.stuck = self.stuck_mode;
        // The friction fit on the lagged loop: the pairs (TOB, ω_b) the surface data
        // determine (docs/observer.md).
        if lagged.valid {
            self.estimator
                .update(lagged.bit_speed_rad_s, lagged.tob_n_m, lagged.wob_n);
        }
        self.estimates.friction_mu0 = self.estimator.mu0();
        self.estimates.friction_alpha = self.estimator.alpha();
        for (v, j) in self
            .estimates
            .fitted
            .iter_mut()
            .zip(0..self.estimator.fit().len)
        {
            *v = self.estimator.value(j);
        }
        // The bit now: predicted from the wave arriving at the pipe's bottom.
        let alpha = self.reconstruction.incoming(m.t);
        if lagged.valid {
            self.predictor
                .correct(lagged.time_s, lagged.stuck, lagged.bit_speed_rad_s);
        }
        self.predictor
            .step(m.t, alpha, e.wob_n, &self.estimator.fitted_law());
        self.estimates.bit_speed_rad_s = self.predictor.omega;
        self.estimates.tob_n_m = self.predictor.tob;
    }

    fn read_out(&mut self) {
        let tm = &self.torsional_model;
        let am = &self.axial_model;
        let t = if self.stuck_mode {
            &self.torsional_stuck
        } else {
            &self.torsional
        };
        let e = &mut self.estimates;
        // The chain's layout (both designs): current, node speeds from 1, twists from
        // `twists.start`.
        let (k, f) = self.middle;
        let (iw, it) = (1, tm.twists.start);
        let get = |i: usize| match &self.kalman {
            Some(kf) => kf.state(i),
            None => t.get(i),
        };
        e.middle_speed_rad_s = (1.0 - f) * get(iw + k) + f * get(iw + k + 1);
        e.middle_twist_rad = (0..k).map(|j| get(it + j)).sum::<f64>() + f * get(it + k);
        if let Some(k) = &self.kalman {
            e.feedback_bit_speed_rad_s = k.bit_speed();
            e.bit_speed_rad_s = k.bit_speed();
            e.twist_rad = k.twist();
            e.tob_n_m = k.tob;
        } else {
            e.feedback_bit_speed_rad_s = t.get(tm.bit_speed);
            e.bit_speed_rad_s = t.get(tm.bit_speed);
            e.twist_rad = tm.twists.clone().map(|i| t.get(i)).sum();
            e.tob_n_m = tm.load.iter().map(|&(i, k)| k * t.get(i)).sum::<f64>();
        }
        e.wob_n = am.load.iter().map(|&(i, k)| k * self.axial.get(i)).sum();
        // In the frame of the hole bottom, as the simulator reports it: less the ROP the law
        // gives at the estimates.
        e.bit_axial_velocity_m_s =
            self.axial.get(am.bit_speed) - self.estimator.rop(e.wob_n.max(0.0), e.bit_speed_rad_s);
        e.bouncing = e.wob_n < self.bounce_wob;
    }

    /// The torsional observer's estimate in scaled states (sliding mode: the one a
    /// linearisation about steady drilling sees).
    pub fn torsional_scaled(&self) -> &[f64] {
        self.torsional.scaled()
    }

    /// Sets the sliding-mode torsional estimate (scaled states) and the estimates read from it.
    pub fn set_torsional_scaled(&mut self, z: &[f64]) {
        self.torsional.set_scaled(z);
        self.read_out();
    }

    /// One sampled update of the sliding-mode torsional observer with the inputs and
    /// measurements `uy` = [voltage, table speed, current(, surface torque)], and the
    /// estimates read from it (the sampled loop's map, `analysis::stability`).
    pub fn torsional_step(&mut self, uy: &[f64]) {
        self.torsional.update(uy);
        self.read_out();
    }

    /// The number of torsional inputs and measurements: voltage, table speed, current, and
    /// the surface torque when read.
    pub fn torsional_channels(&self) -> usize {
        if self.surface_torque {
            4
        } else {
            3
        }
    }

    /// The sliding-mode torsional observer's continuous rate at the measurements `m`
    /// (motor voltage, table speed, current, surface torque: the undelayed, noise-free
    /// channels of a linearisation).
    pub fn torsional_derivative(&self, m: &Measurements, dz: &mut [f64]) {
        let uy = [m.voltage, m.table_speed, m.current, m.surface_torque];
        self.torsional
            .derivative(&uy[..self.torsional_channels()], dz);
    }

    /// The fitted parameters' names, in [`Estimates::fitted`]'s order.
    pub fn fit_names(&self) -> Vec<&'static str> {
        let all = self.estimator.fitted_law().fit_parameters();
        self.estimator
            .fit()
            .indices()
            .iter()
            .map(|&i| all[i].name)
            .collect()
    }

    /// Poles of the torsional observer's error dynamics ([re, im], 1/s).
    pub fn torsional_poles(&self) -> &[[f64; 2]] {
        &self.torsional.error_poles
    }
    /// Poles of the axial observer's error dynamics ([re, im], 1/s).
    pub fn axial_poles(&self) -> &[[f64; 2]] {
        &self.axial.error_poles
    }
}
