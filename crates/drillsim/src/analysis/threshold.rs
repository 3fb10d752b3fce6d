//! Threshold rotary speed (SPEC §8, the paper's Figs. 14–16): the lowest ω_d at which no
//! stick-slip occurs, for a given WOB, depth and drive.
//!
//! Two criteria: `linear` (steady drilling is linearly stable, `stability`) and `simulated`
//! (a run from the scenario's initial state shows no stick-slip in its metrics window). Both
//! assume one crossing in the searched range: a coarse scan finds the first value whose
//! verdict differs from the range's start, then bisection narrows the bracket to the
//! tolerance. Any scenario field can be searched (`--vary`), e.g. the target of a schedule
//! entry: the speed a ramp must reach to leave an established stick-slip cycle.

use crate::model::{Drillstring, ModelError};
use crate::scenario::Scenario;
use crate::sim::SimError;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
/// How a case is judged: from the linearisation, or by a simulation.
pub enum Criterion {
    /// Steady drilling is stable (`stability`'s spectrum): the linear threshold.
    Linear,
    /// A simulation from steady drilling shows no stick-slip over the metrics window.
    Simulated,
}

/// The field searched by default: the rotary speed set point ω_d.
pub const SPEED_FIELD: &str = "operation.rotary_speed_rad_s";

/// The threshold at one WOB, or none when every value in the range fails (or passes).
#[derive(Clone, Debug, Serialize)]
pub struct Threshold {
    /// The applied WOB (N) of this threshold.
    pub wob_n: f64,
    /// The field searched (`--vary`); by default the rotary speed.
    pub field: String,
    /// The passing end of the boundary (the lowest passing speed, for the rotary speed), to
    /// within `tolerance`; None if no value in range passes.
    pub threshold: Option<f64>,
    /// True when even the first value of the range passes (the threshold lies beyond it).
    pub below_range: bool,
    /// Whether the values above the threshold pass (true for the rotary speed; false for
    /// a WOB: stick-slip ends below it).
    pub passes_above: bool,
    /// The bisection's tolerance on the field's value.
    pub tolerance: f64,
    /// Cases evaluated (linearisations or simulations).
    pub evaluations: usize,
}

#[derive(Debug, thiserror::Error)]
/// Errors of a threshold search.
pub enum ThresholdError {
    #[error(transparent)]
    /// A case's model could not be built or linearised.
    Model(#[from] ModelError),
    #[error(transparent)]
    /// A case's simulation failed.
    Sim(#[from] SimError),
    #[error(transparent)]
    /// The scenario or a searched value is invalid.
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("--criterion linear linearises steady drilling at the scenario's operating point; searching '{0}' needs --criterion simulated")]
    /// The linear criterion cannot search this field.
    NotLinearisable(String),
}

fn passes(s: &Scenario, field: &str, value: f64, c: Criterion) -> Result<bool, ThresholdError> {
    let mut s = s.clone();
    s.set(&format!("{field}={value}"))?;
    crate::scenario::validate(&s)?;
    Ok(match c {
        Criterion::Linear => {
            // An observer-fed drive must also be stable as it runs, sampled and delayed.
            let r = crate::analysis::stability::stability(&s)?;
            r.stable && r.sampled.as_ref().is_none_or(|l| l.stable)
        }
        Criterion::Simulated => {
            !crate::sim::run(&Drillstring::new(&s)?, |_| {})?
                .metrics
                .stick_slip
        }
    })
}

/// Threshold of `field` at the scenario's WOB, searched over [lo, hi] with `coarse` scan
/// points: the scan goes up from `lo` to the first value whose verdict differs from the one
/// at `lo`, then bisection narrows that bracket to the tolerance.
pub fn threshold(
    s: &Scenario,
    field: &str,
    lo: f64,
    hi: f64,
    coarse: usize,
    tolerance: f64,
    c: Criterion,
) -> Result<Threshold, ThresholdError> {
    if c == Criterion::Linear && !field.starts_with("operation.") {
        return Err(ThresholdError::NotLinearisable(field.into()));
    }
    if !s.drive.has_set_point() {
        return Err(ThresholdError::Scenario(
            crate::scenario::ScenarioError::Invalid {
                field: "drive.kind".into(),
                value: format!("\"{}\"", s.drive.name()),
                rule: "imposes a record, not a speed set point: a threshold speed means nothing for it (search with a drive that has a set point)".into(),
            },
        ));
    }
    let invalid = |field: &str, value: f64, rule: String| {
        ThresholdError::Scenario(crate::scenario::ScenarioError::Invalid {
            field: field.into(),
            value: if value != 0.0 && (value.abs() < 1e-6 || value.abs() >= 1e15) {
                format!("{value:e}")
            } else {
                value.to_string()
            },
            rule,
        })
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(invalid(
            "range",
            lo,
            format!("must be finite with lo < hi (got {lo}:{hi})"),
        ));
    }
    // A tolerance below 1e-9 of the range cannot be reached in doubles near the range (the
    // bisection would loop on adjacent numbers); 60 halvings reach 1e-18 of the bracket.
    let least = 1e-9 * (hi - lo).abs().max(lo.abs()).max(hi.abs());
    if !(tolerance.is_finite() && tolerance >= least) {
        return Err(invalid(
            "tolerance",
            tolerance,
            format!("must be a finite number ≥ {least:.3e} (1e-9 of the range's magnitude)"),
        ));
    }
    if !(2..=1000).contains(&coarse) {
        return Err(invalid(
            "coarse",
            coarse as f64,
            "the coarse scan takes 2 to 1000 points".into(),
        ));
    }
    let mut evaluations = 0;
    let mut check = |w: f64| {
        evaluations += 1;
        passes(s, field, w, c)
    };
    let n = coarse.max(2);
    let grid: Vec<f64> = (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect();
    let mut result = Threshold {
        wob_n: s.operation.wob_n,
        field: field.into(),
        threshold: None,
        below_range: false,
        passes_above: true,
        tolerance,
        evaluations: 0,
    };
    let first = check(grid[0])?;
    for pair in grid.windows(2) {
        let (mut a, mut b) = (pair[0], pair[1]);
        if check(b)? == first {
            continue;
        }
        // The verdict changes in (a, b]: passing above if the first value failed.
        for _ in 0..60 {
            if b - a <= tolerance {
                break;
            }
            let m = 0.5 * (a + b);
            if check(m)? == first {
                a = m;
            } else {
                b = m;
            }
        }
        result.passes_above = !first;
        result.threshold = Some(if first { a } else { b });
        break;
    }
    if result.threshold.is_none() && first {
        result.below_range = true;
        result.threshold = Some(lo);
    }
    result.evaluations = evaluations;
    Ok(result)
}
