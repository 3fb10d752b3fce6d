//! Helpers shared by the integration tests.

use drillsim::bondgraph::Plan;

/// Deterministic pseudo-random numbers in [-1, 1) (xorshift), so tests need no seed crate.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The stored energy's rate equals the power delivered by the sources minus the power
/// dissipated in the R elements, at random states (Tellegen's theorem on the compiled
/// junction structure). The rate is taken two ways: the chain rule on the storage laws, and
/// (where the states are of one scale) central differences of the stored energy along ẋ.
#[allow(dead_code)]
pub fn check_power_balance<L: drillsim::bondgraph::Law>(
    plan: &Plan<L>,
    u: &[f64],
    scales: &[f64],
    seed: u64,
) {
    let n = plan.n_states();
    let mut ws = plan.workspace();
    let mut rng = Rng(seed);
    for _ in 0..10 {
        let x: Vec<f64> = (0..n)
            .map(|i| rng.next() * scales.get(i).copied().unwrap_or(1.0))
            .collect();
        let mut dx = vec![0.0; n];
        plan.rhs(0.3, &x, u, &mut ws, &mut dx);
        let report = plan.power_report(&ws);
        let scale: f64 = report
            .sources
            .iter()
            .chain(&report.dissipated)
            .map(|p| p.1.abs())
            .sum::<f64>()
            .max(1e-12);
        let de = plan.storage_power(&x, &dx);
        assert!(
            (de - report.net()).abs() <= 1e-9 * scale,
            "dE/dt {de} vs net power {} (scale {scale})",
            report.net()
        );
        if scales.is_empty() {
            // E is quadratic in the states (a one-sided spring on each side of zero), so the
            // central difference is exact up to round-off.
            let vmax = dx.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let eps = 1e-3 / (1.0 + vmax);
            let xp: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + eps * b).collect();
            let xm: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a - eps * b).collect();
            let fd = (plan.stored_energy(&xp) - plan.stored_energy(&xm)) / (2.0 * eps);
            assert!(
                (fd - de).abs() <= 1e-9 * scale,
                "finite-difference dE/dt {fd} vs chain rule {de}"
            );
        }
    }
}
