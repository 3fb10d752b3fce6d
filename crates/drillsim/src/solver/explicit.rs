//! The explicit pairs as data: Bogacki–Shampine 3(2) and Dormand–Prince 5(4) (Hairer,
//! Nørsett & Wanner, *Solving ODEs I*, §II.4–II.6 and the DOPRI5 code), and the weighted
//! sums their stages, error estimates and dense output are made of.
//!
//! A sum adds the tableau's nonzero terms in the tableau's order, each `weight * k`: the
//! order of the floating-point operations is part of a run's result, and this one is the
//! order the stages were written in by hand before they were tables (so the results did
//! not change by a bit).

/// The most stages of a tableau here (DOPRI5's six; its seventh is the next step's first).
pub(super) const MAX_STAGES: usize = 6;

/// An explicit Runge–Kutta pair whose last stage is the next step's first (FSAL). With
/// k₀ = f(t, y) (the previous step's last): kᵢ = f(t + cᵢh, y + h Σⱼ aᵢⱼ kⱼ) for
/// 0 < i < `stages`, j < i; y₁ = y + h Σ bⱼ kⱼ; the error estimate h (Σ eⱼ kⱼ + e_end f₁)
/// with f₁ = f(t + h, y₁).
pub(super) struct ExplicitTableau {
    /// Stages, k₀ included.
    pub(super) stages: usize,
    /// aᵢⱼ, j < i (the rest zero).
    pub(super) a: [[f64; MAX_STAGES]; MAX_STAGES],
    /// Stage i's time, t + cᵢh.
    pub(super) c: [f64; MAX_STAGES],
    /// The solution's weights.
    pub(super) b: [f64; MAX_STAGES],
    /// b − b̂ on the stages.
    pub(super) e: [f64; MAX_STAGES],
    /// b − b̂ on f₁.
    pub(super) e_end: f64,
    /// A 4th-order dense output's correction h (Σ dⱼ kⱼ + d_end f₁) to the cubic Hermite,
    /// as (d, d_end); None: the cubic Hermite alone.
    pub(super) dense: Option<([f64; MAX_STAGES], f64)>,
}

/// Bogacki–Shampine 3(2): three evaluations a step.
pub(super) const BS3: ExplicitTableau = ExplicitTableau {
    stages: 3,
    a: [
        [0.0; MAX_STAGES],
        [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.75, 0.0, 0.0, 0.0, 0.0],
        [0.0; MAX_STAGES],
        [0.0; MAX_STAGES],
        [0.0; MAX_STAGES],
    ],
    c: [0.0, 0.5, 0.75, 0.0, 0.0, 0.0],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0, 0.0, 0.0],
    e: [-5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, 0.0, 0.0, 0.0],
    e_end: -0.125,
    dense: None,
};

/// Dormand–Prince 5(4): six evaluations a step, 4th-order dense output.
pub(super) const DOPRI5: ExplicitTableau = ExplicitTableau {
    stages: 6,
    a: [
        [0.0; MAX_STAGES],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
    ],
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
    e: [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
    ],
    e_end: -1.0 / 40.0,
    dense: Some((
        [
            -12715105075.0 / 11282082432.0,
            0.0,
            87487479700.0 / 32700410799.0,
            -10690763975.0 / 1880347072.0,
            701980252875.0 / 199316789632.0,
            -1453857185.0 / 822651844.0,
        ],
        69997945.0 / 29380423.0,
    )),
};

/// The most terms of a sum: every stage and f₁.
const MAX_TERMS: usize = MAX_STAGES + 1;

/// The nonzero terms of a weighted sum Σ wⱼ kⱼ, in the order given.
pub(super) struct Terms<'a> {
    w: [f64; MAX_TERMS],
    k: [&'a [f64]; MAX_TERMS],
    len: usize,
}

impl<'a> Terms<'a> {
    /// The terms of `weights` (zeros left out) on `ks`, paired in order.
    pub(super) fn new(weights: &[f64], ks: impl IntoIterator<Item = &'a [f64]>) -> Self {
        let mut terms = Terms {
            w: [0.0; MAX_TERMS],
            k: [&[]; MAX_TERMS],
            len: 0,
        };
        for (&w, k) in weights.iter().zip(ks) {
            terms.push(w, k);
        }
        terms
    }

    /// One more term, after the others (left out if w is zero).
    pub(super) fn push(&mut self, w: f64, k: &'a [f64]) {
        if w != 0.0 && self.len < MAX_TERMS {
            self.w[self.len] = w;
            self.k[self.len] = k;
            self.len += 1;
        }
    }

    /// The first K terms as arrays, for the kernels below (K constant: unrolled loops).
    fn first<const K: usize>(&self) -> ([&'a [f64]; K], [f64; K]) {
        (
            std::array::from_fn(|j| self.k[j]),
            std::array::from_fn(|j| self.w[j]),
        )
    }
}

/// Calls `$kernel(.., ks, ws)` with the terms as arrays of their own length, so that the
/// kernel's inner loop is over a constant count.
macro_rules! with_terms {
    ($terms:expr, |$k:ident, $w:ident| $call:expr) => {
        match $terms.len {
            0 => {
                let ($k, $w) = $terms.first::<0>();
                $call
            }
            1 => {
                let ($k, $w) = $terms.first::<1>();
                $call
            }
            2 => {
                let ($k, $w) = $terms.first::<2>();
                $call
            }
            3 => {
                let ($k, $w) = $terms.first::<3>();
                $call
            }
            4 => {
                let ($k, $w) = $terms.first::<4>();
                $call
            }
            5 => {
                let ($k, $w) = $terms.first::<5>();
                $call
            }
            6 => {
                let ($k, $w) = $terms.first::<6>();
                $call
            }
            _ => {
                let ($k, $w) = $terms.first::<MAX_TERMS>();
                $call
            }
        }
    };
}

/// out = y + h (0 + w₁k₁ + w₂k₂ + …): a stage's argument or the solution.
pub(super) fn stage(out: &mut [f64], y: &[f64], h: f64, terms: &Terms) {
    with_terms!(terms, |ks, ws| stage_kernel(out, y, h, ks, ws))
}

/// out = h (w₁k₁ + w₂k₂ + …), the sum from its first term: an error estimate or a dense
/// output's correction.
pub(super) fn weighted(out: &mut [f64], h: f64, terms: &Terms) {
    with_terms!(terms, |ks, ws| weighted_kernel(out, h, ks, ws))
}

/// The slices are cut to one length first, so the loops run without bounds checks.
#[inline(always)]
fn stage_kernel<const K: usize>(out: &mut [f64], y: &[f64], h: f64, ks: [&[f64]; K], a: [f64; K]) {
    let n = out.len();
    let y = &y[..n];
    let ks = ks.map(|k| &k[..n]);
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..K {
            s += a[j] * ks[j][i];
        }
        out[i] = y[i] + h * s;
    }
}

#[inline(always)]
fn weighted_kernel<const K: usize>(out: &mut [f64], h: f64, ks: [&[f64]; K], w: [f64; K]) {
    let n = out.len();
    let ks = ks.map(|k| &k[..n]);
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..K {
            let term = w[j] * ks[j][i];
            s = if j == 0 { term } else { s + term };
        }
        out[i] = h * s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σb = 1, Σbc = 1/2, Σbc² = 1/3 (order 3 and up), the rows summing to c, and the
    /// embedded weights b̂ = b − e (with e_end on the FSAL stage, whose c is 1) of order 2.
    #[test]
    fn the_tableaux_meet_their_order_conditions() {
        for (tab, order) in [(&BS3, 3), (&DOPRI5, 5)] {
            let s = tab.stages;
            for i in 0..s {
                let row: f64 = tab.a[i][..i].iter().sum();
                assert!((row - tab.c[i]).abs() < 1e-14, "row {i}");
            }
            let moment = |w: &[f64], w_end: f64, p: i32| {
                (0..s).map(|j| w[j] * tab.c[j].powi(p)).sum::<f64>() + w_end
            };
            for p in 0..order {
                let want = 1.0 / (p + 1) as f64;
                assert!((moment(&tab.b, 0.0, p) - want).abs() < 1e-14, "b, p = {p}");
            }
            let b_hat: Vec<f64> = (0..s).map(|j| tab.b[j] - tab.e[j]).collect();
            for p in 0..2 {
                let want = 1.0 / (p + 1) as f64;
                assert!(
                    (moment(&b_hat, -tab.e_end, p) - want).abs() < 1e-14,
                    "b̂, p = {p}"
                );
            }
        }
    }

    #[test]
    fn sums_skip_zero_weights_and_keep_the_order() {
        let (k1, k2, k3) = ([1.0, -0.0], [2.0, 5.0], [3.0, 7.0]);
        let terms = Terms::new(&[0.5, 0.0, 0.25], [&k1[..], &k2[..], &k3[..]]);
        assert_eq!(terms.len, 2);
        let mut out = [0.0; 2];
        stage(&mut out, &[1.0, 1.0], 2.0, &terms);
        assert_eq!(out, [1.0 + 2.0 * (0.5 + 0.75), 1.0 + 2.0 * 1.75]);
        weighted(&mut out, 2.0, &terms);
        assert_eq!(out, [2.0 * 1.25, 2.0 * 1.75]);
        // The weighted sum starts at its first term, so a lone -0 keeps its sign.
        let lone = Terms::new(&[1.0], [&k1[..]]);
        weighted(&mut out, 1.0, &lone);
        assert!(out[1] == 0.0 && out[1].is_sign_negative());
    }
}
