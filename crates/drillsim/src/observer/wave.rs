//! Travelling waves on the string (d'Alembert): the machinery of the lagged reconstruction
//! (docs/observer.md, "The bit at lag").
//!
//! On a uniform lossless line of impedance Z (torsion Z = J_p G / c = √(ρ G) J_p, axial
//! Z = √(ρ E) A) the Riemann invariants α = v + F/Z (travelling down) and β = v − F/Z
//! (travelling up) are carried unchanged across the line's travel time τ, with v the speed
//! and F the load the part above applies to the part below (string torque, or compression).
//! So the bottom's state at t' follows from the top's at t' − τ and t' + τ:
//!
//!   v(L, t') = ½[v(0, t'−τ) + v(0, t'+τ)] + (1/2Z)[F(0, t'−τ) − F(0, t'+τ)],
//!   F(L, t') = ½[F(0, t'−τ) + F(0, t'+τ)] + (Z/2)[v(0, t'−τ) − v(0, t'+τ)].
//!
//! A [`Line`] is a cascade of such cells, each followed by a junction that carries the
//! ground loads of its length lumped (mud damping, weight and mud drag): each level of the
//! cascade is the state one cell further down, one cell's travel time further in the past,
//! kept in a short [`History`]. Crossing an impedance step (pipe to collars) is a change of
//! Z between cells. Nothing allocates after construction.

/// A history of (speed, load) pairs at a fixed period, newest last.
#[derive(Clone, Debug)]
pub struct History {
    period: f64,
    data: Vec<[f64; 2]>,
    /// Index of the newest entry.
    head: usize,
    filled: usize,
    newest_time: f64,
}

impl History {
    /// A history holding at least `span_s` seconds at `period`.
    pub fn new(period: f64, span_s: f64) -> Self {
        let n = (span_s / period).ceil() as usize + 3;
        History {
            period,
            data: vec![[0.0; 2]; n],
            head: 0,
            filled: 0,
            newest_time: f64::NEG_INFINITY,
        }
    }

    /// Appends the value at time `t` (one period after the last).
    #[inline]
    pub fn push(&mut self, t: f64, v: [f64; 2]) {
        if self.filled == 0 {
            // The state before the first sample is taken as the first sample's: the run
            // starts from a steady state.
            self.data.fill(v);
            self.filled = self.data.len();
        }
        self.head = (self.head + 1) % self.data.len();
        self.data[self.head] = v;
        self.newest_time = t;
    }

    /// Time of the newest entry.
    pub fn newest_time(&self) -> f64 {
        self.newest_time
    }

    /// The newest entry.
    #[inline]
    pub fn newest(&self) -> [f64; 2] {
        self.data[self.head]
    }

    /// The value `back_s` seconds before the newest, linearly interpolated (clamped to the
    /// span held).
    #[inline]
    pub fn back(&self, back_s: f64) -> [f64; 2] {
        let n = self.data.len();
        let x = (back_s / self.period).clamp(0.0, (n - 2) as f64);
        let k = x.floor();
        let f = x - k;
        let i0 = (self.head + n - k as usize) % n;
        let i1 = (i0 + n - 1) % n;
        let (a, b) = (self.data[i0], self.data[i1]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }

    /// The value at time `t` (at most the newest).
    #[inline]
    pub fn at(&self, t: f64) -> [f64; 2] {
        self.back((self.newest_time - t).max(0.0))
    }

    /// Σ_j w_j · value(back_s − dt_j) for a kernel of consecutive sample offsets,
    /// dt_j = (j − m) · period with m = (len − 1)/2 (a [`gaussian_kernel`]): the
    /// entries share one interpolation fraction, so the sum walks the ring once, without a
    /// division or a floor per entry. The same as summing [`History::back`] per entry,
    /// to rounding; entries that would be clamped take that path.
    #[inline]
    pub fn back_kernel(&self, back_s: f64, weights: &[f64]) -> [f64; 2] {
        let n = self.data.len();
        let m = (weights.len() - 1) / 2;
        let x0 = back_s / self.period + m as f64;
        let x_last = x0 - (weights.len() - 1) as f64;
        if x_last < 0.0 || x0 > (n - 2) as f64 {
            return weights.iter().enumerate().fold([0.0; 2], |acc, (j, &w)| {
                let b = self.back(back_s - (j as f64 - m as f64) * self.period);
                [acc[0] + w * b[0], acc[1] + w * b[1]]
            });
        }
        let k = x0.floor();
        let f = x0 - k;
        // Entry j is k − j samples back: its index moves one towards the newest per entry.
        let mut i0 = (self.head + n - k as usize) % n;
        let mut i1 = if i0 == 0 { n - 1 } else { i0 - 1 };
        let mut acc = [0.0; 2];
        for &w in weights {
            let (a, b) = (self.data[i0], self.data[i1]);
            acc[0] += w * (a[0] + f * (b[0] - a[0]));
            acc[1] += w * (a[1] + f * (b[1] - a[1]));
            i1 = i0;
            i0 = if i0 + 1 == n { 0 } else { i0 + 1 };
        }
        acc
    }
}

/// One cell of a line: a uniform lossless stretch and, at its bottom, the ground loads of
/// its length lumped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Travel time (s).
    pub tau: f64,
    /// Impedance (N m s/rad, or N s/m).
    pub z: f64,
    /// Ground damping at the junction (load per speed).
    pub ground: f64,
    /// Constant load added at the junction (weight less the mud drag at rest; 0 in torsion).
    pub load: f64,
    /// Load per unit of the pump's flow pulsation δQ (axial mud drag).
    pub pulse: f64,
    /// The material damping's time c/k (s): a wave crossing the cell is spread into a
    /// Gaussian of variance (c/k) τ ([`gaussian_kernel`]).
    pub spread: f64,
}

/// Splits a uniform section of travel time `tau`, impedance `z` and lumped totals into cells
/// of whole sample periods where it can: cells of 2τ a multiple of `period` need no
/// interpolation (which would smooth the waves); one remainder cell takes the rest.
#[allow(clippy::too_many_arguments)]
pub fn cells_of_section(
    tau: f64,
    z: f64,
    ground: f64,
    load: f64,
    pulse: f64,
    spread: f64,
    cells: usize,
    period: f64,
) -> Vec<Cell> {
    let cells = cells.max(1);
    let whole = ((2.0 * tau / cells as f64) / period).floor();
    let mut taus = vec![];
    if whole >= 1.0 && cells > 1 {
        let t_cell = 0.5 * whole * period;
        for _ in 0..cells - 1 {
            taus.push(t_cell);
        }
        taus.push(tau - t_cell * (cells - 1) as f64);
    } else {
        taus.push(tau);
    }
    taus.iter()
        .map(|&t| {
            let share = t / tau;
            Cell {
                tau: t,
                z,
                ground: ground * share,
                load: load * share,
                pulse: pulse * share,
                spread,
            }
        })
        .collect()
}

/// A cascade of cells with the history of each level (level 0 the top, level k below cell
/// k − 1, lagged by the travel time above it).
#[derive(Clone, Debug)]
pub struct Line {
    cells: Vec<Cell>,
    /// Each cell's spread of the downgoing wave (the upgoing one reaches the surface spread
    /// already, and cannot be sharpened without amplifying the noise): the weights of a
    /// kernel over consecutive samples ([`History::back_kernel`]).
    weights: Vec<Vec<f64>>,
    levels: Vec<History>,
    /// The pump's flow pulsation δQ(t) = amplitude · sin(ω t): (amplitude, ω).
    pulsation: (f64, f64),
}

impl Line {
    /// A line of `cells` read at `period`; `reach_s` more history is kept for a kernel
    /// around the incoming wave's time ([`Line::incoming`]).
    pub fn new(cells: Vec<Cell>, period: f64, pulsation: (f64, f64), reach_s: f64) -> Self {
        // Each level spans its cell's two travel times (the cascade) and the whole line's
        // travel time and the reach (what `incoming` looks back).
        let total: f64 = cells.iter().map(|c| c.tau).sum::<f64>() + reach_s.max(0.0);
        let kernels: Vec<Vec<(f64, f64)>> = cells
            .iter()
            .map(|c| {
                // At most 2τ ahead of the older sample: the newer one bounds what is known.
                let k = gaussian_kernel((c.spread * c.tau).sqrt(), period);
                let reach = k.last().map_or(0.0, |p| p.0);
                if reach <= 2.0 * c.tau {
                    k
                } else {
                    vec![(0.0, 1.0)]
                }
            })
            .collect();
        let mut levels = Vec::with_capacity(cells.len() + 1);
        for (c, k) in cells.iter().zip(&kernels) {
            let back = k.last().map_or(0.0, |p| p.0);
            levels.push(History::new(
                period,
                (2.0 * c.tau + back).max(total) + period,
            ));
        }
        levels.push(History::new(period, total + 4.0 * period));
        let weights = kernels
            .iter()
            .map(|k| k.iter().map(|p| p.1).collect())
            .collect();
        Line {
            cells,
            weights,
            levels,
            pulsation,
        }
    }

    /// The travel time from the top to the bottom (s).
    pub fn travel_time(&self) -> f64 {
        self.cells.iter().map(|c| c.tau).sum()
    }

    /// The cells.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The spread (s, a standard deviation) the material damping gives a wave crossing the
    /// first `cells` cells.
    pub fn spread(&self, cells: usize) -> f64 {
        self.cells[..cells]
            .iter()
            .map(|c| c.spread * c.tau)
            .sum::<f64>()
            .sqrt()
    }

    /// The top's state at `t` (speed, load): returns the bottom's state and its time,
    /// t less the travel time.
    #[inline]
    pub fn push(&mut self, t: f64, top: [f64; 2]) -> (f64, [f64; 2]) {
        self.levels[0].push(t, top);
        let mut a = top;
        let mut tj = t;
        let (amp, w) = self.pulsation;
        for (j, c) in self.cells.iter().enumerate() {
            // The downgoing wave that left the cell's top 2τ before, spread as the material
            // damping spreads it on the way down.
            let b = self.levels[j].back_kernel(2.0 * c.tau, &self.weights[j]);
            let alpha = b[0] + b[1] / c.z;
            let beta = a[0] - a[1] / c.z;
            let v = 0.5 * (alpha + beta);
            tj -= c.tau;
            let mut f = 0.5 * c.z * (alpha - beta);
            f += c.load - c.ground * v;
            if c.pulse != 0.0 {
                f += c.pulse * amp * (w * tj).sin();
            }
            a = [v, f];
            self.levels[j + 1].push(tj, a);
        }
        (tj, a)
    }

    /// The downgoing invariant α arriving at the bottom of the first `cells` cells at time
    /// `t` (at most one travel time after the newest top sample): the top's α one travel
    /// time before, averaged over `kernel` ((time offset, weight) pairs, weights summing to
    /// 1: the spread the material damping gives a wave on its way down), less the ground
    /// losses met on the way (each junction's speed taken at the latest time its level
    /// knows, up to the time the wave passes it). What a real-time predictor of the bottom
    /// knows at t.
    pub fn incoming(&self, cells: usize, t: f64, weights: &[f64]) -> f64 {
        let down: f64 = self.cells[..cells].iter().map(|c| c.tau).sum();
        let z0 = self.cells[0].z;
        let top = &self.levels[0];
        let b = top.back_kernel(top.newest_time() - (t - down), weights);
        let mut alpha = b[0] + b[1] / z0;
        let mut passed = 0.0;
        let (amp, w) = self.pulsation;
        for (j, c) in self.cells[..cells].iter().enumerate() {
            passed += c.tau;
            let at = t - down + passed;
            let v = self.levels[j + 1].at(at)[0];
            let mut df = c.load - c.ground * v;
            if c.pulse != 0.0 {
                df += c.pulse * amp * (w * at).sin();
            }
            alpha += df / c.z;
        }
        alpha
    }
}

/// A Gaussian kernel of standard deviation `sigma` (s) sampled at `period` over ±3σ, as
/// (time offset, weight) pairs with weights summing to 1; a single tap at 0 for σ below a
/// period. The material damping (Kelvin–Voigt, T = k q + c q̇) spreads a wave travelling a
/// time τ into such a Gaussian of variance (c/k) τ: the wave number of ρφ_tt = Gφ_xx + ηφ_xxt
/// is (ω/c)(1 + iηω/2G) to first order, an amplitude exp(−ω² (η/G) τ / 2) over τ.
pub fn gaussian_kernel(sigma: f64, period: f64) -> Vec<(f64, f64)> {
    if sigma < period {
        return vec![(0.0, 1.0)];
    }
    let n = (3.0 * sigma / period).ceil() as i64;
    let mut k: Vec<(f64, f64)> = (-n..=n)
        .map(|i| {
            let dt = i as f64 * period;
            (dt, (-0.5 * (dt / sigma).powi(2)).exp())
        })
        .collect();
    let total: f64 = k.iter().map(|p| p.1).sum();
    k.iter_mut().for_each(|p| p.1 /= total);
    k
}

/// Centred Savitzky–Golay filters (quadratic fits) sharing one window: the value over
/// 2 w_v + 1 samples, the first and second derivatives over 2 w_d + 1, all at the same
/// sample, max(w_v, w_d) behind the newest. Two widths because the derivatives need the
/// wider window: the top drive's inertia times the table's acceleration enters the surface
/// torque, and over the pipe's impedance (128 N m s at 4000 m) a 2400 kg m² top drive
/// turns 0.15 rad/s of speed noise into tens of rad/s unless the acceleration is averaged
/// over a few tenths of a second. The lag it adds is max(w_v, w_d) periods.
#[derive(Clone, Debug)]
pub struct Smoother {
    w: usize,
    raw: Vec<f64>,
    head: usize,
    started: bool,
    c0: Vec<f64>,
    c1: Vec<f64>,
    c2: Vec<f64>,
}

/// Quadratic-fit coefficients over k = −w … w: value, first and second derivative.
fn savitzky_golay(w: usize, period: f64) -> [Vec<f64>; 3] {
    if w == 0 {
        return [vec![1.0], vec![0.0], vec![0.0]];
    }
    let n = 2 * w + 1;
    let nf = n as f64;
    let ks: Vec<f64> = (0..n).map(|i| i as f64 - w as f64).collect();
    let s2: f64 = ks.iter().map(|k| k * k).sum();
    let s4: f64 = ks.iter().map(|k| k.powi(4)).sum();
    let den = s4 - s2 * s2 / nf;
    // y ≈ a k² + b k + c: c at k = 0, b / h, 2 a / h².
    [
        ks.iter()
            .map(|k| (s4 - s2 * k * k) / (nf * s4 - s2 * s2))
            .collect(),
        ks.iter().map(|k| k / (s2 * period)).collect(),
        ks.iter()
            .map(|k| 2.0 * (k * k - s2 / nf) / (den * period * period))
            .collect(),
    ]
}

impl Smoother {
    /// Filters of half-widths `w_value` (the value) and `w_rate` (the derivatives), in
    /// samples at `period`.
    pub fn new(w_value: usize, w_rate: usize, period: f64) -> Self {
        let w = w_value.max(w_rate);
        let n = 2 * w + 1;
        // Each filter centred in the common window, zeros outside its own.
        let pad = |c: &[f64], wc: usize| -> Vec<f64> {
            let mut out = vec![0.0; n];
            out[w - wc..w + wc + 1].copy_from_slice(c);
            out
        };
        let [v, _, _] = savitzky_golay(w_value, period);
        let [_, d1, d2] = savitzky_golay(w_rate, period);
        Smoother {
            w,
            raw: vec![0.0; n],
            head: 0,
            started: false,
            c0: pad(&v, w_value),
            c1: pad(&d1, w_rate),
            c2: pad(&d2, w_rate),
        }
    }

    /// The delay it adds, in samples.
    pub fn half_width(&self) -> usize {
        self.w
    }

    /// Takes a sample; returns (value, first derivative, second derivative) w samples ago.
    #[inline]
    pub fn push(&mut self, y: f64) -> [f64; 3] {
        let n = self.raw.len();
        if !self.started {
            self.raw.fill(y);
            self.started = true;
        }
        self.head = (self.head + 1) % n;
        self.raw[self.head] = y;
        let mut out = [0.0; 3];
        // Oldest first: index (head + 1 + i) mod n holds sample k = i − w.
        for i in 0..n {
            let v = self.raw[(self.head + 1 + i) % n];
            out[0] += self.c0[i] * v;
            out[1] += self.c1[i] * v;
            out[2] += self.c2[i] * v;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn savitzky_golay_is_exact_on_a_parabola() {
        let h = 0.01;
        let mut s = Smoother::new(3, 5, h);
        let f = |t: f64| 3.0 + 2.0 * t - 7.0 * t * t;
        let mut last = [0.0; 3];
        for k in 0..40 {
            last = s.push(f(k as f64 * h));
        }
        let t = (39 - 5) as f64 * h;
        assert!((last[0] - f(t)).abs() < 1e-9, "{last:?}");
        assert!((last[1] - (2.0 - 14.0 * t)).abs() < 1e-8, "{last:?}");
        assert!((last[2] + 14.0).abs() < 1e-6, "{last:?}");
    }

    /// The kernel sum in one walk equals the per-entry interpolations, inside the span,
    /// across the ring's wrap and where entries are clamped at either end.
    #[test]
    fn a_kernel_sum_walks_the_ring_like_each_entry() {
        let h = 0.01;
        let mut hist = History::new(h, 0.5);
        for k in 0..137 {
            let t = k as f64 * h;
            hist.push(t, [(3.0 * t).sin(), t * t]);
        }
        let kernel = gaussian_kernel(0.04, h);
        let weights: Vec<f64> = kernel.iter().map(|p| p.1).collect();
        for back in [0.0, 0.013, 0.1, 0.2371, 0.4, 0.55, 0.9] {
            let direct = kernel.iter().fold([0.0; 2], |acc, &(dt, w)| {
                let b = hist.back(back - dt);
                [acc[0] + w * b[0], acc[1] + w * b[1]]
            });
            let walked = hist.back_kernel(back, &weights);
            for i in 0..2 {
                assert!(
                    (direct[i] - walked[i]).abs() < 1e-14,
                    "{back}: {direct:?} {walked:?}"
                );
            }
        }
    }

    #[test]
    fn history_interpolates_between_samples() {
        let mut h = History::new(0.1, 1.0);
        for k in 0..20 {
            let t = k as f64 * 0.1;
            h.push(t, [t, -t]);
        }
        let v = h.back(0.25);
        assert!((v[0] - 1.65).abs() < 1e-12 && (v[1] + 1.65).abs() < 1e-12);
        assert!((h.at(1.0)[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_lossless_line_carries_a_downgoing_wave_to_the_bottom() {
        // A wave v = g(t − x/c), F = Z g travels down: the bottom sees the top's speed one
        // travel time late, whatever the cell split.
        let h = 0.01;
        let g = |t: f64| (-(t - 2.0).powi(2) * 4.0).exp();
        let cells = cells_of_section(1.234, 50.0, 0.0, 0.0, 0.0, 0.0, 7, h);
        assert!((cells.iter().map(|c| c.tau).sum::<f64>() - 1.234).abs() < 1e-12);
        let mut line = Line::new(cells, h, (0.0, 0.0), 0.0);
        let mut worst: f64 = 0.0;
        for k in 0..600 {
            let t = k as f64 * h;
            // Top: the downgoing wave plus an upgoing one leaving the bottom at t − τ.
            let (tb, bottom) = line.push(t, [g(t), 50.0 * g(t)]);
            if tb > 0.0 {
                worst = worst.max((bottom[0] - g(tb - 1.234)).abs());
            }
        }
        // Only the remainder cell interpolates: its error is O(h² g'').
        assert!(worst < 1e-3, "{worst}");
    }

    /// A uniform lossless lumped chain (J = Z τ, K = Z / τ in n segments) turned at a constant
    /// speed at the top while its bottom is driven through a prescribed speed pulse: the
    /// surface speed and torque, reconstructed down one line of travel time τ, give the
    /// bottom's speed and torque one travel time late, to the lumping's dispersion.
    fn chain_error(n: usize) -> (f64, f64) {
        damped_chain_error(n, 0.0, 0.0, (1.0, 4.0))
    }

    /// The same chain with Kelvin–Voigt dampers c = `spread` · k in its springs, the
    /// reconstruction's cell taking `model_spread` as its c/k; the largest errors over the
    /// bit times `window` (s; the pulse's reflection from the top reaches the bit again at
    /// 4.5 s).
    fn damped_chain_error(
        n: usize,
        spread: f64,
        model_spread: f64,
        window: (f64, f64),
    ) -> (f64, f64) {
        let (from, until) = window;
        let (tau, z) = (1.0, 100.0);
        let (j, k) = (z * tau / n as f64, z / tau * n as f64);
        let c = spread * k;
        let bit = |t: f64| 1.0 + 2.0 * (-((t - 2.5) / 0.3f64).powi(2)).exp();
        let top = 1.0;
        // States: twists q_0 … q_{n−1}, node speeds ω_1 … ω_{n−1} (node 0 is the top).
        let rate = |t: f64, x: &[f64], dx: &mut [f64]| {
            let w = |i: usize| {
                if i == 0 {
                    top
                } else if i == n {
                    bit(t)
                } else {
                    x[n + i - 1]
                }
            };
            for (i, d) in dx.iter_mut().enumerate().take(n) {
                *d = w(i) - w(i + 1);
            }
            let torque = |i: usize| k * x[i] + c * (w(i) - w(i + 1));
            for i in 1..n {
                dx[n + i - 1] = (torque(i - 1) - torque(i)) / j;
            }
        };
        let m = 2 * n - 1;
        let mut x = vec![0.0; m];
        x[n..].fill(1.0);
        let (dt, every) = (2e-4, 50);
        let h = dt * every as f64;
        let mut line = Line::new(
            vec![Cell {
                tau,
                z,
                ground: 0.0,
                load: 0.0,
                pulse: 0.0,
                spread: model_spread,
            }],
            h,
            (0.0, 0.0),
            0.0,
        );
        let mut bottom_torque = History::new(h, 10.0);
        let (mut k1, mut k2, mut k3, mut k4, mut y) = (
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
            vec![0.0; m],
        );
        let (mut speed_err, mut torque_err): (f64, f64) = (0.0, 0.0);
        for step in 0..((until + 2.0) / dt) as usize {
            let t = step as f64 * dt;
            if step % every == 0 {
                let w1 = if n > 1 { x[n] } else { bit(t) };
                let wn = if n > 1 { x[2 * n - 2] } else { top };
                bottom_torque.push(t, [k * x[n - 1] + c * (wn - bit(t)), 0.0]);
                let (tb, est) = line.push(t, [top, k * x[0] + c * (top - w1)]);
                if (from..until).contains(&tb) {
                    speed_err = speed_err.max((est[0] - bit(tb)).abs());
                    torque_err = torque_err.max((est[1] - bottom_torque.at(tb)[0]).abs());
                }
            }
            rate(t, &x, &mut k1);
            y.iter_mut()
                .zip(&x)
                .zip(&k1)
                .for_each(|((y, x), k)| *y = x + 0.5 * dt * k);
            rate(t + 0.5 * dt, &y, &mut k2);
            y.iter_mut()
                .zip(&x)
                .zip(&k2)
                .for_each(|((y, x), k)| *y = x + 0.5 * dt * k);
            rate(t + 0.5 * dt, &y, &mut k3);
            y.iter_mut()
                .zip(&x)
                .zip(&k3)
                .for_each(|((y, x), k)| *y = x + dt * k);
            rate(t + dt, &y, &mut k4);
            for i in 0..m {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        (speed_err, torque_err)
    }

    #[test]
    fn the_lagged_reconstruction_of_a_lumped_chain_converges_to_the_prescribed_bit() {
        let (coarse, coarse_t) = chain_error(25);
        let (fine, fine_t) = chain_error(100);
        // A pulse of 2 rad/s (and the torque it makes, Z · 2 = 200 N m).
        assert!(fine < 0.02 * 2.0, "speed error {fine} at 100 segments");
        assert!(
            fine_t < 0.04 * 200.0,
            "torque error {fine_t} at 100 segments"
        );
        // The lumping's dispersion: the error falls as the segments shorten.
        assert!(fine < 0.5 * coarse, "{coarse} → {fine}");
        assert!(fine_t < 0.5 * coarse_t, "{coarse_t} → {fine_t}");
    }

    #[test]
    fn the_spread_of_the_downgoing_wave_follows_the_material_damping() {
        // A Gaussian kernel adds its variance to a pulse's and keeps its area.
        let k = gaussian_kernel(0.15, 0.01);
        let (sum, mean, var) = k.iter().fold((0.0, 0.0, 0.0), |(s, m, v), &(t, w)| {
            (s + w, m + w * t, v + w * t * t)
        });
        assert!((sum - 1.0).abs() < 1e-12 && mean.abs() < 1e-12);
        // (cut at ±3σ, its standard deviation is 1.4 % short)
        assert!((var.sqrt() - 0.15).abs() < 0.15 * 0.02, "{}", var.sqrt());
        // On a chain with Kelvin–Voigt dampers (c/k = 0.02 s, so a pulse spreads by
        // σ = 0.14 s over τ = 1 s) the reconstruction that spreads the downgoing wave finds
        // the bit's speed better than the one that does not, once the pulse's reflection
        // from the top comes down again (the upgoing wave arrives spread, and is left so).
        // At this bit, whose speed is imposed, the torque is the other way round: unspread,
        // the two waves' errors cancel to second order (measured: 6.3 against 14.6 N m on a
        // 200 N m pulse); on the Fig. 10 case the spread lowers the lagged TOB's RMS error
        // too (docs/observer.md).
        let (plain, _) = damped_chain_error(100, 0.02, 0.0, (4.0, 6.5));
        let (spread, _) = damped_chain_error(100, 0.02, 0.02, (4.0, 6.5));
        assert!(spread < 0.8 * plain, "speed error {plain} → {spread}");
    }
}
