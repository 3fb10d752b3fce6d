//! Fitting the bit–rock law's named parameters (`observer.fit_parameters`, by default the
//! law's own set: [`crate::bitlaws::Fittable`]) to the observer's estimates.
//!
//! The paper's law, fitting μ₀ and α (its default): while the bit slips forward, the
//! friction part of the torque on bit is linear in θ = (μ₀, μ₀ α):
//! TOB − TOB_c = φᵀ θ,  φ = W r (tanh ω + ν ω, ω / (1 + β ω^{2γ})), with the cutting part
//! TOB_c (Eq. 7, 9, 10) and β, γ, ν taken as known. θ is the exponentially weighted
//! least-squares fit over the estimator's memory, regularised towards its own last value
//! (a Levenberg–Marquardt anchor): along a direction the data do not excite the
//! information decays with the memory and the anchor holds the estimate; along the excited
//! directions the data decide. At one speed (steady drilling) the excited direction mixes
//! μ₀ and μ₀ α, and the level's bias moved α along it to its bound: there μ₀ alone is
//! fitted at the α held ([`MIN_SPEED_SPREAD`]). Projection keeps μ₀ ∈ [0.005, 0.5] and
//! α ∈ [0, 20].
//!
//! Any other law or fit set: the same weighted, anchored least squares on the named
//! parameters p scaled by their start values (z = p / p_start, each of order one),
//! linearised at every sample about the current estimate (a recursive Gauss–Newton): the
//! regressors are the torque's derivatives ∂TOB/∂z by central differences of the law, and
//! the sample enters as TOB − TOB(ẑ) + Jᵀ ẑ. Projection keeps each parameter in the range
//! its law gives. A law with memory is evaluated at its steady cut: the observer's bit
//! model has no cut history.
//!
//! Why it converges: with persistent excitation (stick-slip sweeps the bit speed over
//! 0…70 rad/s, so the regressors vary independently) the information matrix R is
//! uniformly positive definite and θ → R⁻¹ f, the least-squares solution, which equals the
//! true θ when the estimates are exact; `tests/observer.rs` checks this on a synthetic
//! signal with known parameters.

use crate::bitlaws::fit::MAX_FIT;
use crate::bitlaws::{BitLaw, BitRock, FitSet, Fittable, YigitChristoforou};
use crate::model::Params;

/// The friction torque's regressors φ at WOB `wob` and bit speed `w` (TOB_f = φᵀ θ,
/// θ = (μ₀, μ₀ α)); `law` gives β, γ, ν and the radius.
pub fn regressors(law: &YigitChristoforou, wob: f64, w: f64) -> [f64; 2] {
    law.friction_regressors(wob, w)
}

/// The relative step of the central differences of the generic fit (in scaled units).
const DIFFERENCE_STEP: f64 = 1e-6;

#[derive(Clone, Debug)]
/// Exponentially weighted least squares of the law's named parameters from the estimated
/// bit speed, torque on bit and WOB.
pub struct FrictionEstimator {
    /// The law at the start parameters (steady cut): the base the fit sets its
    /// parameters on.
    law: BitRock,
    /// The law with the start parameters: what the torsional observer is fed (the fitted
    /// parameters are reported beside it, not fed back: docs/observer.md, measured).
    prior: BitRock,
    fit: FitSet,
    /// The paper's law fitting (μ₀, α): the exact regression on θ = (μ₀, μ₀ α).
    linear: bool,
    enabled: bool,
    forget: f64,
    r: [[f64; MAX_FIT]; MAX_FIT],
    f: [f64; MAX_FIT],
    /// The linear fit's θ, or the generic fit's scaled parameters z.
    theta: [f64; MAX_FIT],
    /// The generic fit's scales (the start values).
    scale: [f64; MAX_FIT],
    /// Least bit speed (rad/s) at which a sample is used: above the stick band.
    min_speed: f64,
    max_speed: f64,
    /// The used samples' bit speeds over the memory: weight, weighted sum and sum of
    /// squares (their spread decides whether α is seen: [`MIN_SPEED_SPREAD`]).
    speed_weight: f64,
    speed_sum: f64,
    speed_square_sum: f64,
}

/// The paper's law's α (the friction's weakening with speed) is fitted only while the used
/// samples' bit speeds, weighted as the fit weights them, spread by at least this fraction
/// of their mean (standard deviation over mean; the paper's law on its exact path only); below it — steady drilling, one speed and its noise — the torque sees the
/// friction at one speed, a level, and only μ₀ is fitted at the α held. Without this the
/// level's bias moved θ = (μ₀, μ₀ α) along the one excited direction and took α to its
/// bound 0 in 33 s of steady drilling (`scenarios/observer-formation.toml`, starting at the
/// truth). Stick-slip sweeps the bit speed over 2–45 rad/s (a spread near 0.6 of the mean).
pub const MIN_SPEED_SPREAD: f64 = 0.2;

impl FrictionEstimator {
    /// An estimator of the parameters `fit` of `start` (the law at the start values, at its
    /// steady cut) that updates every `period` seconds.
    pub fn new(s: &Params, start: BitRock, fit: FitSet, period: f64) -> Self {
        let law = start.with_cut(0.0, 0.0, 0.0);
        let linear = matches!(law, BitRock::YigitChristoforou(_))
            && YigitChristoforou::is_linear_fit(fit.indices());
        let mut theta = [0.0; MAX_FIT];
        let mut scale = [1.0; MAX_FIT];
        if let (true, BitRock::YigitChristoforou(l)) = (linear, &law) {
            theta[0] = l.mu0;
            theta[1] = l.mu0 * l.alpha;
        } else {
            for (k, &i) in fit.indices().iter().enumerate() {
                let p = law.fit_parameter(i);
                scale[k] = if p.abs() > 0.0 { p.abs() } else { 1.0 };
                theta[k] = p / scale[k];
            }
        }
        FrictionEstimator {
            law,
            prior: law,
            fit,
            linear,
            enabled: s.observer().estimate_parameters && fit.len > 0,
            forget: (-period / s.observer().memory_s).exp(),
            r: [[0.0; MAX_FIT]; MAX_FIT],
            f: [0.0; MAX_FIT],
            theta,
            scale,
            min_speed: 2.0 * s.observer().stick_speed_rad_s,
            max_speed: 3.0 * s.operation().rotary_speed_rad_s,
            speed_weight: 0.0,
            speed_sum: 0.0,
            speed_square_sum: 0.0,
        }
    }

    /// The paper's two regressors at WOB `wob` and bit speed `w` (zeros under another law).
    pub fn regressors(&self, wob: f64, w: f64) -> [f64; 2] {
        match &self.law {
            BitRock::YigitChristoforou(l) => l.friction_regressors(wob, w),
            _ => [0.0; 2],
        }
    }

    /// The parameters fitted, as indices into the law's [`Fittable::fit_parameters`].
    pub fn fit(&self) -> FitSet {
        self.fit
    }

    /// One sample: the estimated bit speed, torque on bit and WOB.
    pub fn update(&mut self, w: f64, tob: f64, wob: f64) {
        // Forward slip only, above the stick band's neighbourhood and below the speeds a
        // release overshoot reaches (where the estimates lag most).
        let usable = w > self.min_speed && w < self.max_speed && wob > self.law.threshold_force();
        if !self.enabled || !usable {
            return;
        }
        if self.linear {
            self.update_linear(w, tob, wob);
        } else {
            self.update_generic(w, tob, wob);
        }
    }

    fn update_linear(&mut self, w: f64, tob: f64, wob: f64) {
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
        self.speed_weight = lam * self.speed_weight + 1.0;
        self.speed_sum = lam * self.speed_sum + w;
        self.speed_square_sum = lam * self.speed_square_sum + w * w;
        let mean = self.speed_sum / self.speed_weight;
        let variance = (self.speed_square_sum / self.speed_weight - mean * mean).max(0.0);
        if variance.sqrt() < MIN_SPEED_SPREAD * mean {
            // One speed: the level alone, μ₀ at the α held (θ = μ₀ (1, α)).
            let alpha = self.alpha();
            let u = [1.0, alpha];
            let ruu = u[0] * (self.r[0][0] * u[0] + self.r[0][1] * u[1])
                + u[1] * (self.r[1][0] * u[0] + self.r[1][1] * u[1]);
            let fu = self.f[0] * u[0] + self.f[1] * u[1];
            let rho = 1e-3 * ruu + 1e-30;
            let mu0 = ((fu + rho * self.theta[0]) / (ruu + rho)).clamp(0.005, 0.5);
            if mu0.is_finite() {
                self.theta = [mu0, mu0 * alpha, 0.0, 0.0];
            }
            return;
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
            self.theta = [mu0, mu0 * alpha, 0.0, 0.0];
        }
    }

    fn update_generic(&mut self, w: f64, tob: f64, wob: f64) {
        let n = self.fit.len;
        let base = self.fitted_law();
        let torque = |law: &BitRock| law.sliding(wob, w).total;
        // ∂TOB/∂z_k by central differences about the current estimate.
        let mut jac = [0.0; MAX_FIT];
        for (k, &i) in self.fit.indices().iter().enumerate() {
            let h = DIFFERENCE_STEP * self.scale[k];
            let p = base.fit_parameter(i);
            let (mut up, mut down) = (base, base);
            up.set_fit_parameter(i, p + h);
            down.set_fit_parameter(i, p - h);
            jac[k] = (torque(&up) - torque(&down)) / (2.0 * DIFFERENCE_STEP);
        }
        let y = tob - torque(&base) + (0..n).map(|k| jac[k] * self.theta[k]).sum::<f64>();
        let lam = self.forget;
        for i in 0..n {
            for j in 0..n {
                self.r[i][j] = lam * self.r[i][j] + jac[i] * jac[j];
            }
            self.f[i] = lam * self.f[i] + jac[i] * y;
        }
        let rho = 1e-3 * (0..n).map(|i| self.r[i][i]).sum::<f64>() + 1e-30;
        let mut a = self.r;
        let mut z = [0.0; MAX_FIT];
        for i in 0..n {
            a[i][i] += rho;
            z[i] = self.f[i] + rho * self.theta[i];
        }
        if !solve(&mut a, &mut z, n) {
            return;
        }
        let ranges = self.law.fit_parameters();
        for (k, &i) in self.fit.indices().iter().enumerate() {
            let (lo, hi) = ranges[i].range;
            let p = (z[k] * self.scale[k]).clamp(lo, hi);
            if !p.is_finite() {
                return;
            }
            z[k] = p / self.scale[k];
        }
        self.theta[..n].copy_from_slice(&z[..n]);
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

    /// The ROP of the law at the start parameters (the paper's: Eq. 10, known coefficients).
    pub fn rop(&self, wob: f64, w: f64) -> f64 {
        self.law.rop(wob, w)
    }

    /// The law with the fitted parameters (the real-time predictor's), at its steady cut.
    pub fn fitted_law(&self) -> BitRock {
        let mut law = self.law;
        if self.linear {
            law.set_fit_parameter(0, self.mu0());
            law.set_fit_parameter(1, self.alpha());
        } else {
            for (k, &i) in self.fit.indices().iter().enumerate() {
                law.set_fit_parameter(i, self.theta[k] * self.scale[k]);
            }
        }
        law
    }

    /// The current estimate of fitted parameter `k` (in the fit set's order).
    pub fn value(&self, k: usize) -> f64 {
        if self.linear {
            [self.mu0(), self.alpha()][k]
        } else {
            self.theta[k] * self.scale[k]
        }
    }

    /// The current estimate of μ₀ (the paper's law; NaN under another).
    pub fn mu0(&self) -> f64 {
        if self.linear {
            self.theta[0]
        } else {
            paper_values(&self.fitted_law()).0
        }
    }
    /// The current estimate of α (the paper's law; NaN under another).
    pub fn alpha(&self) -> f64 {
        if self.linear {
            self.theta[1] / self.theta[0]
        } else {
            paper_values(&self.fitted_law()).1
        }
    }
}

/// μ₀ and α of `law` if it is the paper's, else 0 (the estimates' and the time series'
/// `friction_*` columns are the paper's parameters; a file never holds a NaN, and μ₀ = 0
/// lies outside every fit's range, so it reads as "not this law").
pub fn paper_values(law: &BitRock) -> (f64, f64) {
    match law {
        BitRock::YigitChristoforou(l) => (l.mu0, l.alpha),
        _ => (0.0, 0.0),
    }
}

/// Solves the first `n` rows of a x = b in place (b becomes x) by Gaussian elimination with
/// partial pivoting; false if a is singular.
fn solve(a: &mut [[f64; MAX_FIT]; MAX_FIT], b: &mut [f64; MAX_FIT], n: usize) -> bool {
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        let size = a[pivot][col].abs();
        if size.is_nan() || size <= 1e-300 {
            return false;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let m = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row][col..n].iter_mut().zip(&pivot_row[col..n]) {
                *x -= m * p;
            }
            b[row] -= m * b[col];
        }
    }
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| a[row][k] * b[k]).sum();
        b[row] = (b[row] - s) / a[row][row];
    }
    b[..n].iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_solver_solves() {
        let mut a = [[0.0; MAX_FIT]; MAX_FIT];
        a[0][0] = 1.0;
        a[0][1] = 2.0;
        a[1][0] = 3.0;
        a[1][1] = 1.0;
        let mut b = [5.0, 5.0, 0.0, 0.0];
        assert!(solve(&mut a, &mut b, 2));
        assert!((b[0] - 1.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12);
    }
}
