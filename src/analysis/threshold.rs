//! Threshold rotary speed (SPEC §8, the paper's Figs. 14–16): the lowest ω_d at which no
//! stick-slip occurs, for a given WOB, depth and drive.
//!
//! Two criteria: `linear` (steady drilling is linearly stable, `stability`) and `simulated`
//! (a run from the scenario's initial state shows no stick-slip in its metrics window). Both
//! assume one crossing in the searched range: a coarse scan finds the first speed that
//! passes, then bisection narrows the bracket to the tolerance.

use crate::model::{Drillstring, ModelError};
use crate::scenario::Scenario;
use crate::sim::SimError;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    Linear,
    Simulated,
}

/// The threshold at one WOB, or none when every speed in the range fails (or passes).
#[derive(Clone, Debug, Serialize)]
pub struct Threshold {
    pub wob_n: f64,
    /// Lowest passing speed, to within `tolerance_rad_s`; None if no speed in range passes.
    pub threshold_rad_s: Option<f64>,
    /// True when even the lowest speed of the range passes (the threshold lies below it).
    pub below_range: bool,
    pub tolerance_rad_s: f64,
    pub evaluations: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum ThresholdError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Sim(#[from] SimError),
}

fn passes(s: &Scenario, omega: f64, c: Criterion) -> Result<bool, ThresholdError> {
    let mut s = s.clone();
    s.operation.rotary_speed_rad_s = omega;
    Ok(match c {
        Criterion::Linear => crate::analysis::stability::stability(&s)?.stable,
        Criterion::Simulated => {
            !crate::sim::run(&Drillstring::new(&s)?, |_| {})?
                .metrics
                .stick_slip
        }
    })
}

/// Threshold speed at the scenario's WOB, searched over [lo, hi] with `coarse` scan points.
pub fn threshold(
    s: &Scenario,
    lo: f64,
    hi: f64,
    coarse: usize,
    tolerance: f64,
    c: Criterion,
) -> Result<Threshold, ThresholdError> {
    let mut evaluations = 0;
    let mut check = |w: f64| {
        evaluations += 1;
        passes(s, w, c)
    };
    let n = coarse.max(2);
    let grid: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    let mut result = Threshold {
        wob_n: s.operation.wob_n,
        threshold_rad_s: None,
        below_range: false,
        tolerance_rad_s: tolerance,
        evaluations: 0,
    };
    let mut last_fail = None;
    for &w in &grid {
        if check(w)? {
            match last_fail {
                None => {
                    result.below_range = true;
                    result.threshold_rad_s = Some(w);
                }
                Some(mut a) => {
                    let mut b = w;
                    while b - a > tolerance {
                        let m = 0.5 * (a + b);
                        if check(m)? {
                            b = m;
                        } else {
                            a = m;
                        }
                    }
                    result.threshold_rad_s = Some(b);
                }
            }
            break;
        }
        last_fail = Some(w);
    }
    result.evaluations = evaluations;
    Ok(result)
}
