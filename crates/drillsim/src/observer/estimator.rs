//! Fitting the friction law's μ₀ and α (Eq. 8) to the observer's estimates.
//!
//! While the bit slips forward, the friction part of the torque on bit is linear in
//! θ = (μ₀, μ₀ α):  TOB − TOB_c = φᵀ θ,  φ = W r (tanh ω + ν ω, ω / (1 + β ω^{2γ})),
//! with the cutting part TOB_c (Eq. 7, 9, 10) and β, γ, ν taken as known. θ is the
//! exponentially weighted least-squares fit over the estimator's memory, regularised
//! towards its own last value (a Levenberg–Marquardt anchor): along a direction the data do
//! not excite (steady drilling, one speed) the information decays with the memory and the
//! anchor keeps the estimate where it was instead of letting it drift; along the excited
//! directions the data decide. Projection keeps μ₀ ∈ [0.005, 0.5] and α ∈ [0, 20].
//!
//! Why it converges: with persistent excitation (stick-slip sweeps the bit speed over
//! 0…70 rad/s, so both regressors vary independently) the information matrix R is
//! uniformly positive definite and θ → R⁻¹ f, the least-squares solution, which equals the
//! true θ when the estimates are exact; `tests/observer.rs` checks this on a synthetic
//! signal with known parameters.

use crate::bitlaws::{BitLaw, YigitChristoforou as BitRock};
use crate::model::Params;

/// The friction torque's regressors φ at WOB `wob` and bit speed `w` (TOB_f = φᵀ θ,
/// θ = (μ₀, μ₀ α)); `law` gives β, γ, ν and the radius.
pub fn regressors(law: &BitRock, wob: f64, w: f64) -> [f64; 2] {
    let p = if law.gamma == 1.0 {
        w * w
    } else {
        w.abs().powf(2.0 * law.gamma)
    };
    let k = wob * law.radius;
    [k * (w.tanh() + law.nu * w), k * w / (1.0 + law.beta * p)]
}

#[derive(Clone, Debug)]
/// Exponentially weighted least squares of μ₀ and μ₀α from the estimated bit speed and torque on bit.
pub struct FrictionEstimator {
    law: BitRock,
    /// The law with the start parameters: what the torsional observer is fed (the fitted
    /// parameters are reported beside it, not fed back: docs/observer.md, measured).
    prior: BitRock,
    enabled: bool,
    forget: f64,
    r: [[f64; 2]; 2],
    f: [f64; 2],
    theta: [f64; 2],
    /// Least bit speed (rad/s) at which a sample is used: above the stick band.
    min_speed: f64,
    max_speed: f64,
}

impl FrictionEstimator {
    /// An estimator starting from (`mu0`, `alpha`) that updates every `period` seconds.
    pub fn new(s: &Params, mu0: f64, alpha: f64, period: f64) -> Self {
        let mut law = crate::model::yigit_christoforou_of(s.rock(), s.bit());
        law.mu0 = mu0;
        law.alpha = alpha;
        FrictionEstimator {
            law,
            prior: law,
            enabled: s.observer().estimate_parameters,
            forget: (-period / s.observer().memory_s).exp(),
            r: [[0.0; 2]; 2],
            f: [0.0; 2],
            theta: [mu0, mu0 * alpha],
            min_speed: 2.0 * s.observer().stick_speed_rad_s,
            max_speed: 3.0 * s.operation().rotary_speed_rad_s,
        }
    }

    /// The two regressors at WOB `wob` and bit speed `w`.
    pub fn regressors(&self, wob: f64, w: f64) -> [f64; 2] {
        regressors(&self.law, wob, w)
    }

    /// One sample: the estimated bit speed, torque on bit and WOB.
    pub fn update(&mut self, w: f64, tob: f64, wob: f64) {
        // Forward slip only, above the stick band's neighbourhood and below the speeds a
        // release overshoot reaches (where the estimates lag most).
        let usable = w > self.min_speed && w < self.max_speed && wob > self.law.threshold_force;
        if !self.enabled || !usable {
            return;
        }
        let cutting = self.law.sliding(wob, w).cutting;
        let y = tob - cutting;
        let phi = self.regressors(wob, w);
        let lam = self.forget;
        for i in 0..2 {
            for j in 0..2 {
                self.r[i][j] = lam * self.r[i][j] + phi[i] * phi[j];
            }
            self.f[i] = lam * self.f[i] + phi[i] * y;
        }
        // (R + ρ I) θ = f + ρ θ_last, ρ a small fraction of R's scale.
        let rho = 1e-3 * (self.r[0][0] + self.r[1][1]) + 1e-30;
        let (a, b, c, d) = (
            self.r[0][0] + rho,
            self.r[0][1],
            self.r[1][0],
            self.r[1][1] + rho,
        );
        let (g0, g1) = (
            self.f[0] + rho * self.theta[0],
            self.f[1] + rho * self.theta[1],
        );
        let det = a * d - b * c;
        if det.abs() <= 1e-300 || !det.is_finite() {
            return;
        }
        let t0 = (d * g0 - b * g1) / det;
        let t1 = (a * g1 - c * g0) / det;
        let mu0 = t0.clamp(0.005, 0.5);
        let alpha = (t1 / mu0).clamp(0.0, 20.0);
        if mu0.is_finite() && alpha.is_finite() {
            self.theta = [mu0, mu0 * alpha];
        }
    }

    /// The torque the rock holds a stuck bit against (SPEC §4's capacity) with the start
    /// parameters.
    pub fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        self.prior.capacity(wob, t_str)
    }

    /// The sliding law's torque (Eqs. 3, 5–7) with the start parameters.
    pub fn sliding_torque(&self, wob: f64, w: f64) -> f64 {
        self.prior.sliding(wob, w).total
    }

    /// The ROP of Eq. 10 (known coefficients).
    pub fn rop(&self, wob: f64, w: f64) -> f64 {
        self.law.rop(wob, w)
    }

    /// The law with the fitted μ₀ and α (the real-time predictor's).
    pub fn fitted_law(&self) -> BitRock {
        let mut law = self.law;
        law.mu0 = self.mu0();
        law.alpha = self.alpha();
        law
    }

    /// The current estimate of μ₀.
    pub fn mu0(&self) -> f64 {
        self.theta[0]
    }
    /// The current estimate of α.
    pub fn alpha(&self) -> f64 {
        self.theta[1] / self.theta[0]
    }
}
