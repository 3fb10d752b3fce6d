//! The Kalman baseline (docs/observer.md): an extended Kalman filter on the adaptive
//! observer's torsional chain ([`super::chain::torsional`] without its random-walk torque), with
//! the torque on bit given by the bit–rock law (Eqs. 3–8, SPEC §4) at the estimated bit
//! speed and WOB, and the law's friction parameters θ = (μ₀, μ₀ α) as random-walk states.
//!
//! Discrete–discrete at the observer's period h: the chain's linear part is exact (ZOH, as
//! in the adaptive observer), the torque on bit is held over the period at its value at the
//! estimate, and its Jacobian (∂T/∂ω_b by a central difference, ∂T/∂θ = the regressors of
//! [`estimator::regressors`], linear in θ) enters the covariance's propagation. The stick
//! state is the law's own Karnopp rule seen through the estimates: stuck when the estimated
//! bit speed enters the stick band while the string torque at the bit is below the law's
//! capacity at θ̂; then the torque on bit is what keeps the bit at rest, the bit speed is
//! held at 0 and the parameters are not excited. Written by hand: 26 states, one update a
//! few dense products, no allocation; no crate provides a hybrid EKF of this kind.

use super::chain::LinearModel;
use super::estimator;
use crate::model::bit_rock::BitRock;
use faer::Mat;

/// Random walk of the friction parameters, relative to their start value per √s: a change
/// of ±10 % in about 10 s is what a formation change asks the filter to follow.
const PARAMETER_WALK: f64 = 0.03;
/// The start's standard deviation: chain states 30 % of their scale, parameters 50 %.
const START_STATE: f64 = 0.3;
const START_PARAMETER: f64 = 0.5;
/// Projection of the parameters (as the adaptive estimator's).
const MU0_RANGE: (f64, f64) = (0.005, 0.5);
const ALPHA_RANGE: (f64, f64) = (0.0, 20.0);

#[derive(Clone, Debug)]
/// The baseline observer: an extended Kalman filter with the bit–rock law inside and (μ₀, μ₀α) as states.
pub struct KalmanFilter {
    /// Chain states (the torsional model's without the torque on bit) and all states.
    n: usize,
    nt: usize,
    ny: usize,
    phi: Vec<f64>,
    /// The voltage's column and the held torque on bit's column over one period (scaled).
    g_u: Vec<f64>,
    g_t: Vec<f64>,
    c: Vec<f64>,
    /// The torque on bit that holds the bit node at rest, as a row on the scaled chain.
    stuck_row: Vec<f64>,
    x: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    f: Vec<f64>,
    fp: Vec<f64>,
    ph: Vec<f64>,
    next: Vec<f64>,
    scale: Vec<f64>,
    theta0: [f64; 2],
    bit_speed: usize,
    twists: std::ops::Range<usize>,
    law: BitRock,
    stick_speed: f64,
    /// Whether the filter holds the bit in the stick state.
    pub stuck: bool,
    /// The torque on bit of the last update (N m).
    pub tob: f64,
}

impl KalmanFilter {
    /// The filter on the torsional model `tm` (the adaptive observer's, whose last state is
    /// the torque on bit), measurement noise `noise`, the law with the start parameters
    /// `law`, the period `h`.
    pub fn new(tm: &LinearModel, noise: &[f64], law: BitRock, stick_speed: f64, h: f64) -> Self {
        let nz = tm.a.nrows();
        let ib = tm.load[0].0;
        debug_assert_eq!(ib, nz - 1);
        let n = nz - 1;
        let nt = n + 2;
        let ny = tm.c.nrows();
        let d = &tm.scale;
        let a = Mat::<f64>::from_fn(n, n, |i, j| tm.a[(i, j)] * d[j] / d[i]);
        // Inputs: the voltage and the torque on bit in N m.
        let inputs = Mat::<f64>::from_fn(n, 2, |i, j| {
            if j == 0 {
                tm.b[(i, 0)] / d[i]
            } else {
                tm.a[(i, ib)] / d[i]
            }
        });
        let (phi, gamma) = crate::linalg::expm::zoh(&a, &inputs, h);
        let b = tm.bit_speed;
        // ω̇_b = Σ A_bj z_j + A_b,ib T = 0  ⇒  T = −Σ A_bj z_j / A_b,ib.
        let stuck_row = (0..n)
            .map(|j| {
                if j == b {
                    0.0
                } else {
                    -tm.a[(b, j)] * d[j] / tm.a[(b, ib)]
                }
            })
            .collect();
        let theta0 = [law.mu0, law.mu0 * law.alpha.max(1e-3)];
        let mut q = vec![0.0; nt];
        for (i, qi) in q.iter_mut().enumerate().take(n) {
            *qi = tm.process[i] / (d[i] * d[i]) * h;
        }
        q[n] = PARAMETER_WALK * PARAMETER_WALK * h;
        q[n + 1] = q[n];
        let mut p = vec![0.0; nt * nt];
        for i in 0..nt {
            let s = if i < n { START_STATE } else { START_PARAMETER };
            p[i * nt + i] = s * s;
        }
        let mut x = vec![0.0; nt];
        x[n] = 1.0;
        x[n + 1] = law.mu0 * law.alpha / theta0[1];
        KalmanFilter {
            n,
            nt,
            ny,
            phi: (0..n * n).map(|k| phi[(k / n, k % n)]).collect(),
            g_u: (0..n).map(|i| gamma[(i, 0)]).collect(),
            g_t: (0..n).map(|i| gamma[(i, 1)]).collect(),
            c: (0..ny * n)
                .map(|k| tm.c[(k / n, k % n)] * d[k % n])
                .collect(),
            stuck_row,
            x,
            p,
            q,
            r: noise.iter().map(|s| s * s).collect(),
            f: vec![0.0; nt * nt],
            fp: vec![0.0; nt * nt],
            ph: vec![0.0; nt],
            next: vec![0.0; n],
            scale: d[..n].to_vec(),
            theta0,
            bit_speed: b,
            twists: tm.twists.clone(),
            law,
            stick_speed,
            stuck: false,
            tob: 0.0,
        }
    }

    /// Starts at the chain state `z` (model units, the torsional model's layout).
    pub fn start(&mut self, z: &[f64]) {
        for ((x, z), d) in self.x.iter_mut().zip(z).zip(&self.scale) {
            *x = z / d;
        }
    }

    /// The estimate of μ₀.
    pub fn mu0(&self) -> f64 {
        self.x[self.n] * self.theta0[0]
    }
    /// The estimate of α.
    pub fn alpha(&self) -> f64 {
        self.x[self.n + 1] * self.theta0[1] / self.mu0()
    }
    /// Chain state i in the model's units (the torsional model's layout).
    pub fn state(&self, i: usize) -> f64 {
        self.x[i] * self.scale[i]
    }
    /// The estimated bit speed (rad/s).
    pub fn bit_speed(&self) -> f64 {
        self.x[self.bit_speed] * self.scale[self.bit_speed]
    }
    /// The estimated twist, table angle − bit angle (rad).
    pub fn twist(&self) -> f64 {
        self.twists.clone().map(|i| self.x[i] * self.scale[i]).sum()
    }

    /// The string torque that a stuck bit takes (N m).
    fn stuck_torque(&self) -> f64 {
        self.stuck_row.iter().zip(&self.x).map(|(r, x)| r * x).sum()
    }

    /// One update at a sample: the measurements `y` (table speed, current(, surface
    /// torque)), then the prediction over the period with the voltage `u` and the WOB
    /// estimate `wob` held.
    pub fn update(&mut self, u: f64, y: &[f64], wob: f64) {
        self.correct(y);
        self.mode(wob);
        self.tob = if self.stuck {
            self.stuck_torque()
        } else {
            self.sliding(wob, self.bit_speed())
        };
        self.predict(u, wob);
    }

    /// The filter's model as a simulator (for tests on its own model): the mode by the
    /// Karnopp rule, the torque on bit from the law at the current parameters, one step.
    pub fn model_step(&mut self, u: f64, wob: f64) {
        self.mode(wob);
        self.tob = if self.stuck {
            self.stuck_torque()
        } else {
            self.sliding(wob, self.bit_speed())
        };
        let n = self.n;
        for i in 0..n {
            let row = &self.phi[i * n..(i + 1) * n];
            self.next[i] = row.iter().zip(&self.x).map(|(a, b)| a * b).sum::<f64>()
                + self.g_u[i] * u
                + self.g_t[i] * self.tob;
        }
        self.x[..n].copy_from_slice(&self.next);
        if self.stuck {
            self.x[self.bit_speed] = 0.0;
        }
    }

    /// The model's measurements C x at the estimate.
    pub fn outputs(&self, y: &mut [f64]) {
        let n = self.n;
        for (m, v) in y.iter_mut().enumerate().take(self.ny) {
            *v = (0..n).map(|j| self.c[m * n + j] * self.x[j]).sum();
        }
    }

    fn law_at(&self) -> BitRock {
        let mut l = self.law;
        l.mu0 = self.mu0();
        l.alpha = self.alpha();
        l
    }

    fn sliding(&self, wob: f64, w: f64) -> f64 {
        self.law_at().slipping(wob, w, 1.0).total
    }

    /// The Karnopp rule on the estimates.
    fn mode(&mut self, wob: f64) {
        // The capacity (a golden-section search) only where the rule can switch.
        if !self.stuck && self.bit_speed().abs() >= self.stick_speed {
            return;
        }
        let t_str = self.stuck_torque();
        let cap = self.law_at().capacity(wob.max(0.0), t_str);
        if self.stuck {
            if t_str.abs() > cap || wob <= 0.0 {
                self.stuck = false;
            }
        } else if self.bit_speed().abs() < self.stick_speed && t_str.abs() < cap {
            self.stuck = true;
        }
        if self.stuck {
            self.hold_bit();
        }
    }

    /// A stuck bit's speed is 0, and known to be.
    fn hold_bit(&mut self) {
        let (b, nt) = (self.bit_speed, self.nt);
        self.x[b] = 0.0;
        for k in 0..nt {
            self.p[b * nt + k] = 0.0;
            self.p[k * nt + b] = 0.0;
        }
    }

    fn correct(&mut self, y: &[f64]) {
        let (n, nt, ny) = (self.n, self.nt, self.ny);
        // One measurement at a time (the noises are independent): K = P hᵀ / (h P hᵀ + r).
        let ph = &mut self.ph;
        for (m, &ym) in y.iter().enumerate().take(ny) {
            let h = &self.c[m * n..(m + 1) * n];
            for (i, phi) in ph.iter_mut().enumerate().take(nt) {
                *phi = (0..n).map(|j| self.p[i * nt + j] * h[j]).sum();
            }
            let s = (0..n).map(|j| h[j] * ph[j]).sum::<f64>() + self.r[m];
            let innovation = ym - (0..n).map(|j| h[j] * self.x[j]).sum::<f64>();
            for (x, p) in self.x.iter_mut().zip(ph.iter()) {
                *x += p * innovation / s;
            }
            for i in 0..nt {
                for j in 0..nt {
                    self.p[i * nt + j] -= ph[i] * ph[j] / s;
                }
            }
        }
        self.project();
    }

    fn project(&mut self) {
        let n = self.n;
        let mu0 = (self.x[n] * self.theta0[0]).clamp(MU0_RANGE.0, MU0_RANGE.1);
        let alpha = (self.x[n + 1] * self.theta0[1] / mu0).clamp(ALPHA_RANGE.0, ALPHA_RANGE.1);
        self.x[n] = mu0 / self.theta0[0];
        self.x[n + 1] = mu0 * alpha / self.theta0[1];
    }

    fn predict(&mut self, u: f64, wob: f64) {
        let (n, nt) = (self.n, self.nt);
        // F = [Φ + g_t ∂T/∂z, g_t ∂T/∂θ; 0, I].
        let (dz, dtheta) = if self.stuck {
            (None, [0.0; 2])
        } else {
            let w = self.bit_speed();
            let dw = 1e-4 * (1.0 + w.abs());
            let slope = (self.sliding(wob, w + dw) - self.sliding(wob, w - dw)) / (2.0 * dw);
            let phi = estimator::regressors(&self.law, wob.max(0.0), w);
            let band = self.law.band(wob.max(0.0));
            let phi = if w.abs() < band { [0.0; 2] } else { phi };
            (
                Some(slope * self.scale[self.bit_speed]),
                [phi[0] * self.theta0[0], phi[1] * self.theta0[1]],
            )
        };
        self.f.fill(0.0);
        for i in 0..n {
            self.f[i * nt..i * nt + n].copy_from_slice(&self.phi[i * n..(i + 1) * n]);
            let g = self.g_t[i];
            if self.stuck {
                for j in 0..n {
                    self.f[i * nt + j] += g * self.stuck_row[j];
                }
            } else if let Some(s) = dz {
                self.f[i * nt + self.bit_speed] += g * s;
            }
            self.f[i * nt + n] = g * dtheta[0];
            self.f[i * nt + n + 1] = g * dtheta[1];
        }
        for i in n..nt {
            self.f[i * nt + i] = 1.0;
        }
        // The state: the chain's exact step with the torque held.
        let next = &mut self.next;
        for (i, v) in next.iter_mut().enumerate() {
            let row = &self.phi[i * n..(i + 1) * n];
            *v = row.iter().zip(&self.x).map(|(a, b)| a * b).sum::<f64>()
                + self.g_u[i] * u
                + self.g_t[i] * self.tob;
        }
        self.x[..n].copy_from_slice(next);
        // P ← F P Fᵀ + Q.
        for i in 0..nt {
            for j in 0..nt {
                let mut s = 0.0;
                for k in 0..nt {
                    s += self.f[i * nt + k] * self.p[k * nt + j];
                }
                self.fp[i * nt + j] = s;
            }
        }
        for i in 0..nt {
            for j in 0..=i {
                let mut s = 0.0;
                for k in 0..nt {
                    s += self.fp[i * nt + k] * self.f[j * nt + k];
                }
                self.p[i * nt + j] = s;
                self.p[j * nt + i] = s;
            }
            self.p[i * nt + i] += self.q[i];
        }
        if self.stuck {
            self.hold_bit();
        }
    }
}
