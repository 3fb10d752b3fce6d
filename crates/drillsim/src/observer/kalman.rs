//! The Kalman baseline (docs/observer.md): an extended Kalman filter on the adaptive
//! observer's torsional chain ([`super::chain::torsional`] without its random-walk torque), with
//! the torque on bit given by the bit–rock law (Eqs. 3–8, SPEC §4) at the estimated bit
//! speed and WOB, and the law's fitted parameters as random-walk states: for the paper's
//! law fitting μ₀ and α, θ = (μ₀, μ₀ α); for any other law or fit set, the named
//! parameters themselves ([`crate::bitlaws::Fittable`], `observer.fit_parameters`), each
//! scaled by its start value. A law with memory is evaluated at its steady cut.
//!
//! Discrete–discrete at the observer's period h: the chain's linear part is exact (ZOH, as
//! in the adaptive observer), the torque on bit is held over the period at its value at the
//! estimate, and its Jacobian (∂T/∂ω_b by a central difference; ∂T/∂θ = the regressors of
//! [`estimator::regressors`] for the paper's θ, in which the torque is linear, else central
//! differences in each parameter) enters the covariance's propagation. The stick
//! state is the law's own Karnopp rule seen through the estimates: stuck when the estimated
//! bit speed enters the stick band while the string torque at the bit is below the law's
//! capacity at θ̂; then the torque on bit is what keeps the bit at rest, the bit speed is
//! held at 0 and the parameters are not excited. Written by hand: 26 states, one update a
//! few dense products, no allocation; no crate provides a hybrid EKF of this kind.
//!
//! The covariance's step P ← F P Fᵀ + Q is most of an update's cost (2 × 26³ multiply–adds
//! as plain loops). It is done in register blocks of 4 × 8 entries (`accumulate`), on the
//! lower triangle of P only, each entry summed over k in the plain loops' order: the same
//! operations on the same numbers, so the results are the plain loops' to the last bit.
//! That matters: on the Fig. 10 scenario this filter's trajectory amplifies round-off (its
//! mode switches), so any other order of the sums changes the run, not only its last digits.
//! Measured on fig10-observer: computing the (mathematically equal) upper triangle of
//! F P Fᵀ instead of the lower one moves the summary's RMS bit-speed error by 13 % and μ₀ by
//! 4 %; dropping F's entries below 1e-13 of their row's largest (a third of them: Φ is a
//! chain's step, its far couplings fall to 1e-26) moves them by 1 % and 8 %. Neither can be
//! told from a change of the filter by its results, so neither is done; the blocks, AVX2
//! where the CPU has it, and no allocation bring an update from about 45 µs to about 5 µs
//! (measured, `drillsim bench`'s loop, the filter alone).

use super::chain::LinearModel;
use super::estimator;
use crate::bitlaws::fit::MAX_FIT;
use crate::bitlaws::{BitLaw, BitRock, FitSet, Fittable, YigitChristoforou};
use faer::Mat;

/// The register block of the covariance products: `BR` rows × `BC` columns of accumulators
/// (4 × 8 doubles: sixteen 128-bit or eight 256-bit registers), the rows and the columns
/// padded to multiples of these.
const BR: usize = 4;
const BC: usize = 8;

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
/// The baseline observer: an extended Kalman filter with the bit–rock law inside and its
/// fitted parameters as states.
pub struct KalmanFilter {
    /// Chain states (the torsional model's without the torque on bit) and all states.
    n: usize,
    nt: usize,
    ny: usize,
    /// The row length of `p`, `fp_t` and `ft`: `nt` padded to a multiple of [`BC`] (zeros).
    ld: usize,
    /// The chain's step Φ, transposed (row j is Φ's column j, n × n).
    phi_t: Vec<f64>,
    /// The voltage's column and the held torque on bit's column over one period (scaled).
    g_u: Vec<f64>,
    g_t: Vec<f64>,
    /// The step of the model's constant load (empty without one).
    g_c: Vec<f64>,
    c: Vec<f64>,
    /// The torque on bit that holds the bit node at rest, as a row on the scaled chain.
    stuck_row: Vec<f64>,
    /// The measurement rows' nonzero entries (on the Fig. 10 model each reads one state).
    c_nz: Vec<Vec<usize>>,
    x: Vec<f64>,
    /// The covariance's lower triangle P_ij, j ≤ i (P is exactly symmetric: the plain
    /// loops mirrored it), row-major with rows of `ld`, rows up to `nt` padded to a
    /// multiple of [`BR`]; the padding stays 0, above the diagonal is scratch.
    p: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    /// Fᵀ at the current linearisation, nt rows of `ld`.
    ft: Vec<f64>,
    /// The rows of `ft` that differ from Φ's columns (the Jacobian's), of capacity n.
    ft_patched: Vec<usize>,
    /// The states the stuck torque reads (its row's nonzero entries).
    stuck_reads: Vec<usize>,
    /// (F P)ᵀ, laid out as `p` (all of it: F P is not symmetric).
    fp_t: Vec<f64>,
    ph: Vec<f64>,
    next: Vec<f64>,
    scale: Vec<f64>,
    /// The parameter states' scales: a state is its parameter (or θ's entry) over this.
    theta0: [f64; MAX_FIT],
    /// The fitted parameters (the states after the chain's).
    fit: FitSet,
    /// The paper's law fitting (μ₀, α): the states are θ = (μ₀, μ₀ α), linear in the torque.
    linear: bool,
    bit_speed: usize,
    twists: std::ops::Range<usize>,
    law: BitRock,
    stick_speed: f64,
    /// Whether the CPU has AVX2: then the update runs compiled for it (the same operations
    /// four lanes wide instead of two; measured 1.4 × faster).
    avx2: bool,
    /// Whether the filter holds the bit in the stick state.
    pub stuck: bool,
    /// The torque on bit of the last update (N m).
    pub tob: f64,
}

impl KalmanFilter {
    /// The filter on the torsional model `tm` (the adaptive observer's, whose last state is
    /// the torque on bit), measurement noise `noise`, the law with the start parameters
    /// `law` and the parameters `fit` to estimate, the period `h`.
    pub fn new(
        tm: &LinearModel,
        noise: &[f64],
        law: BitRock,
        fit: FitSet,
        stick_speed: f64,
        h: f64,
    ) -> Self {
        let law = law.with_cut(0.0, 0.0, 0.0);
        let linear = matches!(law, BitRock::YigitChristoforou(_))
            && YigitChristoforou::is_linear_fit(fit.indices());
        let nz = tm.a.nrows();
        let ib = tm.load[0].0;
        debug_assert_eq!(ib, nz - 1);
        let n = nz - 1;
        let nt = n + fit.len;
        let ny = tm.c.nrows();
        let d = &tm.scale;
        let a = Mat::<f64>::from_fn(n, n, |i, j| tm.a[(i, j)] * d[j] / d[i]);
        // Inputs: the voltage and the torque on bit in N m.
        // A constant load (the wall's friction in an inclined well) as a third input at 1.
        let columns = if tm.drift.is_empty() { 2 } else { 3 };
        let inputs = Mat::<f64>::from_fn(n, columns, |i, j| match j {
            0 => tm.b[(i, 0)] / d[i],
            1 => tm.a[(i, ib)] / d[i],
            _ => tm.drift[i] / d[i],
        });
        let (phi, gamma) = crate::linalg::expm::zoh(&a, &inputs, h);
        let b = tm.bit_speed;
        // ω̇_b = Σ A_bj z_j + A_b,ib T = 0  ⇒  T = −Σ A_bj z_j / A_b,ib.
        let stuck_row: Vec<f64> = (0..n)
            .map(|j| {
                if j == b {
                    0.0
                } else {
                    -tm.a[(b, j)] * d[j] / tm.a[(b, ib)]
                }
            })
            .collect();
        let mut theta0 = [1.0; MAX_FIT];
        let mut start = [0.0; MAX_FIT];
        match (linear, &law) {
            (true, BitRock::YigitChristoforou(l)) => {
                theta0[..2].copy_from_slice(&[l.mu0, l.mu0 * l.alpha.max(1e-3)]);
                start[..2].copy_from_slice(&[1.0, l.mu0 * l.alpha / theta0[1]]);
            }
            _ => {
                for (k, &i) in fit.indices().iter().enumerate() {
                    let p = law.fit_parameter(i);
                    theta0[k] = if p.abs() > 0.0 { p.abs() } else { 1.0 };
                    start[k] = p / theta0[k];
                }
            }
        }
        let mut q = vec![0.0; nt];
        for (i, qi) in q.iter_mut().enumerate().take(n) {
            *qi = tm.process[i] / (d[i] * d[i]) * h;
        }
        for qi in &mut q[n..] {
            *qi = PARAMETER_WALK * PARAMETER_WALK * h;
        }
        let ld = nt.div_ceil(BC) * BC;
        let rows = nt.div_ceil(BR) * BR;
        let mut p = vec![0.0; rows * ld];
        for i in 0..nt {
            let s = if i < n { START_STATE } else { START_PARAMETER };
            p[i * ld + i] = s * s;
        }
        // Fᵀ's columns n, n + 1 (F's parameter rows) are the identity's; the rest is set at
        // each update.
        let mut ft = vec![0.0; nt * ld];
        for k in 0..n {
            for i in 0..n {
                ft[k * ld + i] = phi[(i, k)];
            }
        }
        for i in n..nt {
            ft[i * ld + i] = 1.0;
        }
        let stuck_reads = (0..n).filter(|&j| stuck_row[j] != 0.0).collect();
        let c: Vec<f64> = (0..ny * n)
            .map(|k| tm.c[(k / n, k % n)] * d[k % n])
            .collect();
        let c_nz = (0..ny)
            .map(|m| (0..n).filter(|&j| c[m * n + j] != 0.0).collect())
            .collect();
        let mut x = vec![0.0; nt];
        x[n..].copy_from_slice(&start[..fit.len]);
        KalmanFilter {
            n,
            nt,
            ny,
            ld,
            phi_t: (0..n * n).map(|k| phi[(k % n, k / n)]).collect(),
            g_u: (0..n).map(|i| gamma[(i, 0)]).collect(),
            g_t: (0..n).map(|i| gamma[(i, 1)]).collect(),
            g_c: if columns == 3 {
                (0..n).map(|i| gamma[(i, 2)]).collect()
            } else {
                vec![]
            },
            c,
            stuck_row,
            c_nz,
            x,
            p,
            q,
            r: noise.iter().map(|s| s * s).collect(),
            ft,
            ft_patched: Vec::with_capacity(n),
            stuck_reads,
            fp_t: vec![0.0; rows * ld],
            ph: vec![0.0; nt],
            next: vec![0.0; n],
            scale: d[..n].to_vec(),
            theta0,
            fit,
            linear,
            bit_speed: b,
            twists: tm.twists.clone(),
            law,
            stick_speed,
            avx2: has_avx2(),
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

    /// The estimate of μ₀ (the paper's law; NaN under another).
    pub fn mu0(&self) -> f64 {
        if self.linear {
            self.x[self.n] * self.theta0[0]
        } else {
            super::estimator::paper_values(&self.law_at()).0
        }
    }
    /// The estimate of α (the paper's law; NaN under another).
    pub fn alpha(&self) -> f64 {
        if self.linear {
            self.x[self.n + 1] * self.theta0[1] / self.mu0()
        } else {
            super::estimator::paper_values(&self.law_at()).1
        }
    }
    /// The estimate of fitted parameter `k` (in the fit set's order).
    pub fn value(&self, k: usize) -> f64 {
        if self.linear {
            [self.mu0(), self.alpha()][k]
        } else {
            self.x[self.n + k] * self.theta0[k]
        }
    }
    /// The parameters fitted.
    pub fn fit(&self) -> FitSet {
        self.fit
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
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 (`has_avx2`).
            unsafe { self.update_avx2(u, y, wob) };
            return;
        }
        self.update_any(u, y, wob);
    }

    /// [`Self::update`] compiled for AVX2: the same operations in the same order (no fused
    /// multiply–add), so the same results, with twice the lanes.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn update_avx2(&mut self, u: f64, y: &[f64], wob: f64) {
        self.update_any(u, y, wob);
    }

    #[inline(always)]
    fn update_any(&mut self, u: f64, y: &[f64], wob: f64) {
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
        self.step_state(u);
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

    /// The chain's exact step with the voltage and the torque on bit held: x ← Φ x + g_u u +
    /// g_t T. Φ x as a sum of Φ's columns (contiguous in `phi_t`, so it vectorises), each
    /// entry summed over j in a row's order from −0 as `Iterator::sum` does: the same sums.
    #[inline(always)]
    fn step_state(&mut self, u: f64) {
        let n = self.n;
        let next = &mut self.next;
        next.fill(-0.0);
        for (col, &xj) in self.phi_t.chunks_exact(n).zip(&self.x[..n]) {
            for (v, a) in next.iter_mut().zip(col) {
                *v += a * xj;
            }
        }
        for ((v, gu), gt) in next.iter_mut().zip(&self.g_u).zip(&self.g_t) {
            *v = *v + gu * u + gt * self.tob;
        }
        for (v, gc) in next.iter_mut().zip(&self.g_c) {
            *v += gc;
        }
        self.x[..n].copy_from_slice(next);
    }

    /// The law at the estimated parameters.
    pub fn law_at(&self) -> BitRock {
        let mut l = self.law;
        if self.linear {
            l.set_fit_parameter(0, self.mu0());
            l.set_fit_parameter(1, self.alpha());
        } else {
            for (k, &i) in self.fit.indices().iter().enumerate() {
                l.set_fit_parameter(i, self.x[self.n + k] * self.theta0[k]);
            }
        }
        l
    }

    fn sliding(&self, wob: f64, w: f64) -> f64 {
        self.law_at().slipping(wob, w, 1.0).total
    }

    /// ∂T/∂(parameter states) at WOB `wob` and bit speed `w` (outside the stick band): the
    /// paper's regressors scaled, or central differences of the law.
    fn parameter_jacobian(&self, wob: f64, w: f64, dtheta: &mut [f64; MAX_FIT]) {
        if let (true, BitRock::YigitChristoforou(l)) = (self.linear, &self.law) {
            let phi = estimator::regressors(l, wob.max(0.0), w);
            dtheta[0] = phi[0] * self.theta0[0];
            dtheta[1] = phi[1] * self.theta0[1];
            return;
        }
        let base = self.law_at();
        for (k, &i) in self.fit.indices().iter().enumerate() {
            let h = 1e-6 * self.theta0[k];
            let p = base.fit_parameter(i);
            let (mut up, mut down) = (base, base);
            up.set_fit_parameter(i, p + h);
            down.set_fit_parameter(i, p - h);
            let t = |l: &BitRock| l.slipping(wob, w, 1.0).total;
            dtheta[k] = (t(&up) - t(&down)) / 2e-6;
        }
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
        let (b, nt, ld) = (self.bit_speed, self.nt, self.ld);
        self.x[b] = 0.0;
        self.p[b * ld..b * ld + b].fill(0.0);
        for k in b..nt {
            self.p[k * ld + b] = 0.0;
        }
    }

    #[inline(always)]
    fn correct(&mut self, y: &[f64]) {
        let (n, ny, ld) = (self.n, self.ny, self.ld);
        // One measurement at a time (the noises are independent): K = P hᵀ / (h P hᵀ + r).
        // h's sums run over its nonzero entries only (the others add exact zeros). P_ij for
        // j > i is read as P_ji, and only j ≤ i is updated (the same numbers: P is symmetric).
        let (p, ph) = (&mut self.p, &mut self.ph);
        for (m, &ym) in y.iter().enumerate().take(ny) {
            let h = &self.c[m * n..(m + 1) * n];
            let nz = &self.c_nz[m];
            for (i, phi) in ph.iter_mut().enumerate() {
                *phi = nz.iter().map(|&j| p[i.max(j) * ld + i.min(j)] * h[j]).sum();
            }
            let s = nz.iter().map(|&j| h[j] * ph[j]).sum::<f64>() + self.r[m];
            let innovation = ym - nz.iter().map(|&j| h[j] * self.x[j]).sum::<f64>();
            for (x, p) in self.x.iter_mut().zip(ph.iter()) {
                *x += p * innovation / s;
            }
            for (i, (row, &phi)) in p.chunks_exact_mut(ld).zip(ph.iter()).enumerate() {
                for (p, &phj) in row[..=i].iter_mut().zip(ph.iter()) {
                    *p -= phi * phj / s;
                }
            }
        }
        self.project();
    }

    fn project(&mut self) {
        let n = self.n;
        if !self.linear {
            let ranges = self.law.fit_parameters();
            for (k, &i) in self.fit.indices().iter().enumerate() {
                let (lo, hi) = ranges[i].range;
                let p = (self.x[n + k] * self.theta0[k]).clamp(lo, hi);
                self.x[n + k] = p / self.theta0[k];
            }
            return;
        }
        let mu0 = (self.x[n] * self.theta0[0]).clamp(MU0_RANGE.0, MU0_RANGE.1);
        let alpha = (self.x[n + 1] * self.theta0[1] / mu0).clamp(ALPHA_RANGE.0, ALPHA_RANGE.1);
        self.x[n] = mu0 / self.theta0[0];
        self.x[n + 1] = mu0 * alpha / self.theta0[1];
    }

    #[inline(always)]
    fn predict(&mut self, u: f64, wob: f64) {
        let (n, nt) = (self.n, self.nt);
        // F = [Φ + g_t ∂T/∂z, g_t ∂T/∂θ; 0, I].
        let (dz, dtheta) = if self.stuck {
            (None, [0.0; MAX_FIT])
        } else {
            let w = self.bit_speed();
            let dw = 1e-4 * (1.0 + w.abs());
            let slope = (self.sliding(wob, w + dw) - self.sliding(wob, w - dw)) / (2.0 * dw);
            let band = self.law.band(wob.max(0.0));
            let mut dtheta = [0.0; MAX_FIT];
            if w.abs() >= band {
                self.parameter_jacobian(wob, w, &mut dtheta);
            }
            (Some(slope * self.scale[self.bit_speed]), dtheta)
        };
        // Fᵀ: row k < n is Φ's column k plus g_t times the Jacobian's entry k; rows n, n + 1
        // are g_t ∂T/∂θ (F's columns of the parameters). Φ's columns stay from update to
        // update; the rows the Jacobian touched are restored, then the new ones patched
        // (the bit speed's, or the states the stuck torque reads: elsewhere it adds g_t · 0).
        let ld = self.ld;
        for &k in &self.ft_patched {
            self.ft[k * ld..k * ld + n].copy_from_slice(&self.phi_t[k * n..(k + 1) * n]);
        }
        self.ft_patched.clear();
        if self.stuck {
            self.ft_patched.extend_from_slice(&self.stuck_reads);
        } else if dz.is_some() {
            self.ft_patched.push(self.bit_speed);
        }
        for &k in &self.ft_patched {
            let s = if self.stuck {
                self.stuck_row[k]
            } else {
                dz.unwrap_or(0.0)
            };
            for (f, g) in self.ft[k * ld..k * ld + n].iter_mut().zip(&self.g_t) {
                *f += g * s;
            }
        }
        for (l, dt) in dtheta.iter().enumerate().take(nt - n) {
            let row = &mut self.ft[(n + l) * ld..(n + l) * ld + n];
            for (f, g) in row.iter_mut().zip(&self.g_t) {
                *f = g * dt;
            }
        }
        // The state: the chain's exact step with the torque held.
        self.step_state(u);
        // P ← F P Fᵀ + Q, each entry a sum over k = 0.. in order, as the plain loops:
        // (F P)_ik = Σ_l F_il P_lk, then (F P Fᵀ)_ij = Σ_k (F P)_ik F_jk for j ≤ i. Both as
        // blocks of Aᵀ B (A, B row-major, so a block reads rows of both): (F P)ᵀ = Pᵀ Fᵀ,
        // then (F P) Fᵀ = ((F P)ᵀ)ᵀ Fᵀ. A block's 4 × 8 sums stay in registers over k.
        let (p, fp_t, ft) = (&mut self.p, &mut self.fp_t, &self.ft);
        // (F P)ᵀ's columns i ≥ n are P's rows (F's rows are the identity's there).
        for kb in (0..nt).step_by(BR) {
            let ends = (kb, (kb + BR).min(nt));
            for ib in (0..n).step_by(BC) {
                // P's columns kb.. from the lower triangle: along rows kb + r up to the
                // diagonal block, the diagonal block entry by entry, then down the columns.
                let b = |row: &[f64]| -> [f64; BC] { row[ib..ib + BC].try_into().expect("padded") };
                let mut acc = [[0.0; BC]; BR];
                let along: [&[f64]; BR] = std::array::from_fn(|r| &p[(kb + r) * ld..][..kb]);
                for (l, f) in ft.chunks_exact(ld).take(kb).enumerate() {
                    accumulate(&mut acc, std::array::from_fn(|r| along[r][l]), b(f));
                }
                for l in ends.0..ends.1 {
                    let a = std::array::from_fn(|r| {
                        let k = kb + r;
                        p[l.max(k) * ld + l.min(k)]
                    });
                    accumulate(&mut acc, a, b(&ft[l * ld..(l + 1) * ld]));
                }
                let down = p.chunks_exact(ld).zip(ft.chunks_exact(ld));
                for (row, f) in down.take(nt).skip(ends.1) {
                    let a = row[kb..kb + BR].try_into().expect("padded");
                    accumulate(&mut acc, a, b(f));
                }
                for (r, a) in acc.iter().enumerate() {
                    fp_t[(kb + r) * ld + ib..][..BC].copy_from_slice(a);
                }
            }
        }
        for k in 0..nt {
            for i in n..nt {
                fp_t[k * ld + i] = p[i.max(k) * ld + i.min(k)];
            }
        }
        // (F P) Fᵀ, the blocks that hold the lower triangle (whole blocks are stored:
        // above the diagonal is scratch, the padding gets zeros); its columns j ≥ n are
        // (F P)'s (F's rows are the identity's there).
        for ib in (0..nt).step_by(BR) {
            for jb in (0..n).step_by(BC).take_while(|&jb| jb < ib + BR) {
                let mut acc = [[0.0; BC]; BR];
                for (t, f) in fp_t.chunks_exact(ld).zip(ft.chunks_exact(ld)).take(nt) {
                    let a = t[ib..ib + BR].try_into().expect("padded");
                    accumulate(&mut acc, a, f[jb..jb + BC].try_into().expect("padded"));
                }
                for (r, a) in acc.iter().enumerate() {
                    p[(ib + r) * ld + jb..][..BC].copy_from_slice(a);
                }
            }
        }
        for j in n..nt {
            for i in j..nt {
                p[i * ld + j] = fp_t[j * ld + i];
            }
        }
        for (i, q) in self.q.iter().enumerate() {
            p[i * ld + i] += q;
        }
        if self.stuck {
            self.hold_bit();
        }
    }
}

/// One step of a register block of Aᵀ B: acc[r][c] += a[r] b[c], with `a` and `b` A's and B's
/// row l at the block's rows and columns (a multiply and an add: no fused multiply–add, which
/// would round differently).
#[inline(always)]
fn accumulate(acc: &mut [[f64; BC]; BR], a: [f64; BR], b: [f64; BC]) {
    for (acc, a) in acc.iter_mut().zip(a) {
        for (s, b) in acc.iter_mut().zip(b) {
            *s += a * b;
        }
    }
}

/// Whether the CPU has AVX2 (tested once per filter).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
