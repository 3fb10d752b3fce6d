//! ROS34PW2 (Rang & Angermann, *BIT* 45, 2005): a Rosenbrock–W method of order 3 with an
//! embedded order-2 solution, four stages, stiffly accurate and L-stable.
//!
//! A W-method keeps its order with *any* matrix in place of the Jacobian; the Jacobian only
//! decides how stiff a problem it steps over stably. That is what lets this solver refresh
//! its difference Jacobian only when the dynamics switch (contact, stick, schedule), treat
//! time-dependence explicitly (the autonomised system's matrix has a zero time column),
//! leave dense controller couplings out (`jacobian.rs`), and reuse one LU while the step
//! changes by less than a fifth (`d·I − J` with `d = 1/(γ h_f)` stands for `1/(γ h) − J̃`
//! with `J̃ = (h_f/h) J`, another admissible matrix).
//!
//! The stages are in the transformed variables uᵢ = Σⱼ γᵢⱼ kⱼ (Hairer & Wanner, *Solving
//! ODEs II*, §IV.7), which need no Jacobian–vector products:
//! (I/(γh) − J) uᵢ = f(t + αᵢh, y + Σⱼ aᵢⱼ uⱼ) + Σⱼ (cᵢⱼ/h) uⱼ, y₁ = y + Σ mᵢ uᵢ.

// The coefficients carry the digits as published, a few beyond what an f64 holds.
#![allow(clippy::excessive_precision)]

use super::jacobian::{BandJacobian, SavedMatrix};
use super::HybridSystem;
use crate::linalg::banded::Singular;

/// The method's coefficients as published: αᵢⱼ, γᵢⱼ (strictly lower), γ, b and b̂.
const ALPHA: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [8.717_330_430_169_180_1e-1, 0.0, 0.0],
    [8.445_706_001_536_942_3e-1, -1.129_906_423_648_418_5e-1, 0.0],
    [0.0, 0.0, 1.0],
];
const GAMMA_LOWER: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [-8.717_330_430_169_180_1e-1, 0.0, 0.0],
    [-9.033_805_701_304_408_2e-1, 5.418_067_238_809_532_6e-2, 0.0],
    [
        2.421_238_070_609_534_6e-1,
        -1.223_250_583_904_514_7,
        5.452_602_553_351_021_4e-1,
    ],
];
/// γ, the diagonal.
pub const GAMMA: f64 = 4.358_665_215_084_590_0e-1;
const B: [f64; 4] = [
    2.421_238_070_609_534_6e-1,
    -1.223_250_583_904_514_7,
    1.545_260_255_335_102_0,
    4.358_665_215_084_590_0e-1,
];
const B_HAT: [f64; 4] = [
    3.781_090_314_581_936_9e-1,
    -9.604_229_221_242_317_8e-2,
    5.0e-1,
    2.179_332_607_542_295_0e-1,
];

/// The coefficients in transformed variables, derived from the published ones.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tableau {
    a: [[f64; 3]; 4],
    c: [[f64; 3]; 4],
    alpha: [f64; 4],
    m: [f64; 4],
    /// m − m̂: the error estimate's weights.
    e: [f64; 4],
}

impl Tableau {
    // 4 × 4 triangular algebra reads best with its indices.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn ros34pw2() -> Self {
        // Γ⁻¹ by forward substitution (Γ lower triangular with γ on the diagonal).
        let mut g = [[0.0; 4]; 4];
        let gamma = |i: usize, j: usize| {
            if i == j {
                GAMMA
            } else if j < i {
                GAMMA_LOWER[i][j]
            } else {
                0.0
            }
        };
        for col in 0..4 {
            for i in 0..4 {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= gamma(i, k) * g[k][col];
                }
                g[i][col] = s / GAMMA;
            }
        }
        let mut t = Tableau {
            a: [[0.0; 3]; 4],
            c: [[0.0; 3]; 4],
            alpha: [0.0; 4],
            m: [0.0; 4],
            e: [0.0; 4],
        };
        for i in 0..4 {
            t.alpha[i] = ALPHA[i].iter().sum();
            for j in 0..i {
                t.a[i][j] = (0..i).map(|k| ALPHA[i][k] * g[k][j]).sum();
                t.c[i][j] = -g[i][j];
            }
        }
        for j in 0..4 {
            t.m[j] = (0..4).map(|i| B[i] * g[i][j]).sum();
            let m_hat: f64 = (0..4).map(|i| B_HAT[i] * g[i][j]).sum();
            t.e[j] = t.m[j] - m_hat;
        }
        t
    }
}

/// The implicit method's state between steps: the Jacobian, its LU, the stage vectors.
pub(super) struct Implicit {
    tab: Tableau,
    pub(super) jac: BandJacobian,
    u: [Vec<f64>; 4],
    /// The step the LU was formed with; 0 when there is none.
    h_factored: f64,
    /// Take a new Jacobian at the next step (the start, or a rejection with a matrix not
    /// taken there).
    pub(super) stale: bool,
    /// An event switched the dynamics: the next step takes its switching state's matrix.
    pub(super) switched: bool,
    /// The Jacobian was taken at the current step's start (a rejection cannot be its fault).
    pub(super) fresh_here: bool,
    /// The switching state ([`HybridSystem::mode`]) the matrix in use was taken in.
    mode: Option<u64>,
    /// The matrices (and factors) of the switching states seen, most recent use last.
    cache: Vec<CachedMatrix>,
}

/// The matrix of one switching state, kept while the dynamics are in another.
struct CachedMatrix {
    mode: u64,
    saved: SavedMatrix,
    h_factored: f64,
}

/// Switching states whose matrices are kept: contact × stick × a stall, with room for
/// the previous epoch's (a schedule entry or a layer starts a new one).
const CACHED_MODES: usize = 8;

/// Work counts of the implicit method.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Work {
    pub(super) rhs: u64,
    pub(super) jacobians: u64,
    pub(super) factorizations: u64,
    pub(super) solves: u64,
    /// Switches served by a kept matrix instead of a new Jacobian.
    pub(super) reused: u64,
}

impl Implicit {
    pub(super) fn new(jac: BandJacobian, n: usize) -> Self {
        Implicit {
            tab: Tableau::ros34pw2(),
            jac,
            u: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            h_factored: 0.0,
            stale: true,
            switched: false,
            fresh_here: false,
            mode: None,
            cache: Vec::with_capacity(CACHED_MODES),
        }
    }

    /// Forgets every kept matrix and takes a new one at the next step: the system may have
    /// changed (a new call of the integrator, a new pattern).
    pub(super) fn reset(&mut self) {
        self.cache.clear();
        self.mode = None;
        self.stale = true;
        self.switched = false;
    }

    /// Keeps the matrix in use under its switching state. A full cache recycles its least
    /// recently used entry, buffers and all: no allocation once eight are kept.
    fn stash(&mut self) {
        let Some(mode) = self.mode else { return };
        let mut c = match self.cache.iter().position(|c| c.mode == mode) {
            Some(at) => self.cache.remove(at),
            None if self.cache.len() == CACHED_MODES => self.cache.remove(0),
            None => CachedMatrix {
                mode,
                saved: SavedMatrix::default(),
                h_factored: 0.0,
            },
        };
        c.mode = mode;
        self.jac.save(&mut c.saved);
        c.h_factored = self.h_factored;
        self.cache.push(c);
    }

    /// After a switch: the new state's kept matrix if there is one (true), else false (the
    /// caller then takes a new Jacobian, and stashes the one in use first).
    fn take_cached<S: HybridSystem>(&mut self, sys: &S, work: &mut Work) -> bool {
        let Some(mode) = sys.mode() else { return false };
        if self.mode == Some(mode) {
            return true;
        }
        let Some(at) = self.cache.iter().position(|c| c.mode == mode) else {
            return false;
        };
        // Out of the cache while the matrix in use goes in, so that it cannot be evicted.
        let c = self.cache.remove(at);
        self.stash();
        self.jac.restore(&c.saved);
        self.h_factored = c.h_factored;
        self.mode = Some(mode);
        self.cache.push(c);
        work.reused += 1;
        true
    }

    /// Order of the system.
    pub(super) fn dim(&self) -> usize {
        self.u[0].len()
    }

    /// One step of size h from (t, y) with f0 = f(t, y): the solution into `ynew`, the
    /// error estimate into `err`, f(t + h, ynew) into `f1`; `ystage` is scratch.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        f0: &[f64],
        h: f64,
        scale: &[f64],
        ynew: &mut [f64],
        err: &mut [f64],
        f1: &mut [f64],
        ystage: &mut [f64],
        work: &mut Work,
    ) -> Result<(), Singular> {
        let n = y.len();
        if self.switched {
            self.switched = false;
            if !self.stale && !self.take_cached(sys, work) {
                self.stale = true;
            }
        }
        if self.stale {
            if sys.mode() != self.mode {
                self.stash();
            }
            work.rhs += self.jac.evaluate(y, f0, scale, |x, dx| sys.rhs(t, x, dx));
            work.jacobians += 1;
            self.stale = false;
            self.fresh_here = true;
            self.h_factored = 0.0;
            self.mode = sys.mode();
        }
        let ratio = h / self.h_factored;
        if !(0.8..=1.25).contains(&ratio) {
            self.jac.factor(1.0 / (GAMMA * h))?;
            work.factorizations += 1;
            self.h_factored = h;
        }
        // The LU stands for (h_f/h)(I/(γh) − J̃): solutions scale by h/h_f.
        let scale_solve = h / self.h_factored;
        let tab = self.tab;
        let [u0, u1, u2, u3] = &mut self.u;
        let inv_h = 1.0 / h;
        // Stage 1.
        u0.copy_from_slice(&f0[..n]);
        self.jac.solve(u0);
        scale_in_place(u0, scale_solve);
        // Stage 2.
        for i in 0..n {
            ystage[i] = y[i] + tab.a[1][0] * u0[i];
        }
        sys.rhs(t + tab.alpha[1] * h, ystage, u1);
        for i in 0..n {
            u1[i] += tab.c[1][0] * inv_h * u0[i];
        }
        self.jac.solve(u1);
        scale_in_place(u1, scale_solve);
        // Stage 3.
        for i in 0..n {
            ystage[i] = y[i] + tab.a[2][0] * u0[i] + tab.a[2][1] * u1[i];
        }
        sys.rhs(t + tab.alpha[2] * h, ystage, u2);
        for i in 0..n {
            u2[i] += (tab.c[2][0] * u0[i] + tab.c[2][1] * u1[i]) * inv_h;
        }
        self.jac.solve(u2);
        scale_in_place(u2, scale_solve);
        // Stage 4.
        for i in 0..n {
            ystage[i] = y[i] + tab.a[3][0] * u0[i] + tab.a[3][1] * u1[i] + tab.a[3][2] * u2[i];
        }
        sys.rhs(t + tab.alpha[3] * h, ystage, u3);
        for i in 0..n {
            u3[i] += (tab.c[3][0] * u0[i] + tab.c[3][1] * u1[i] + tab.c[3][2] * u2[i]) * inv_h;
        }
        self.jac.solve(u3);
        scale_in_place(u3, scale_solve);
        let (m, e) = (tab.m, tab.e);
        for i in 0..n {
            ynew[i] = y[i] + m[0] * u0[i] + m[1] * u1[i] + m[2] * u2[i] + m[3] * u3[i];
            err[i] = e[0] * u0[i] + e[1] * u1[i] + e[2] * u2[i] + e[3] * u3[i];
        }
        // The error estimate filtered by (I − γhJ)⁻¹ (Hairer & Wanner, *Solving ODEs II*,
        // §IV.8, as RADAU5 does): a stiff component's estimate shrinks by 1/(γh|λ|), so
        // the damped contact mode the slip phases excite no longer sets the step. Measured
        // on Fig. 10: 8 % fewer steps, 28 % fewer rejections, 38 % fewer Jacobians.
        self.jac.solve(err);
        scale_in_place(err, 1.0 / (GAMMA * self.h_factored));
        sys.rhs(t + h, ynew, f1);
        work.rhs += 4;
        work.solves += 5;
        Ok(())
    }

    /// The step was rejected: a Jacobian not taken here may be why.
    pub(super) fn rejected(&mut self) {
        // Measured on Fig. 10: refreshing only after large errors (10×, 3× the tolerance)
        // rejected more steps than it saved Jacobians; the friction's slope at the bit
        // changes fast enough in a slip phase that a stale matrix fails steps. Again with
        // the kept matrices, on 1/100/100 at 20 ms steps: 2 359 rejections with a
        // threshold of 5× the tolerance against 644 refreshing at every one.
        if !self.fresh_here {
            self.stale = true;
        }
    }

    /// The step was accepted: the next one starts elsewhere.
    pub(super) fn accepted(&mut self) {
        self.fresh_here = false;
    }
}

#[inline]
fn scale_in_place(v: &mut [f64], s: f64) {
    if s != 1.0 {
        for x in v {
            *x *= s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published coefficients satisfy the order conditions up to order 3 (the
    /// Rosenbrock ones: Σb = 1, Σbβ = 1/2 − γ, Σbα² = 1/3, Σb βᵢⱼβⱼ = 1/6 − γ + γ²,
    /// with β = α + γ row sums) and the embedded ones to order 2.
    #[test]
    fn order_conditions() {
        let beta_full = |i: usize, j: usize| -> f64 {
            if i == j {
                GAMMA
            } else if j < i {
                ALPHA[i][j] + GAMMA_LOWER[i][j]
            } else {
                0.0
            }
        };
        let alpha: Vec<f64> = (0..4).map(|i| ALPHA[i].iter().sum()).collect();
        let betap: Vec<f64> = (0..4)
            .map(|i| (0..i).map(|j| beta_full(i, j)).sum())
            .collect();
        for (w, order) in [(B, 3), (B_HAT, 2)] {
            let s1: f64 = w.iter().sum();
            let s2: f64 = (0..4).map(|i| w[i] * betap[i]).sum();
            assert!((s1 - 1.0).abs() < 1e-14, "Σb = {s1}");
            assert!((s2 - (0.5 - GAMMA)).abs() < 1e-14, "Σbβ' = {s2}");
            if order == 3 {
                let s3: f64 = (0..4).map(|i| w[i] * alpha[i] * alpha[i]).sum();
                let s4: f64 = (0..4)
                    .map(|i| w[i] * (0..i).map(|j| beta_full(i, j) * betap[j]).sum::<f64>())
                    .sum();
                assert!((s3 - 1.0 / 3.0).abs() < 1e-14, "Σbα² = {s3}");
                assert!(
                    (s4 - (1.0 / 6.0 - GAMMA + GAMMA * GAMMA)).abs() < 1e-14,
                    "Σbβββ = {s4}"
                );
            }
        }
        // Stiffly accurate: b is the last row of α + Γ.
        for j in 0..3 {
            assert!((B[j] - ALPHA[3][j] - GAMMA_LOWER[3][j]).abs() < 1e-15);
        }
    }
}
