//! Stick-slip features of a bit-speed trace: the period (from one stick's start to the
//! next) and the slip peaks (the largest speed between two sticks), for comparing a
//! calibrated model with a record where the phase of the cycles may drift.

use serde::Serialize;

/// The features of one trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StickSlip {
    /// The times (s) the bit stuck: its speed fell below the threshold after at least
    /// [`MIN_SLIP_S`] above it.
    pub stick_starts_s: Vec<f64>,
    /// The mean time between successive stick starts (s); None with fewer than two.
    pub period_s: Option<f64>,
    /// The largest speed of each slip between two sticks (rad/s).
    pub slip_peaks_rad_s: Vec<f64>,
    /// Their mean.
    pub mean_slip_peak_rad_s: Option<f64>,
    /// The threshold used (rad/s).
    pub threshold_rad_s: f64,
}

/// A slip shorter than this (s) is the noise of a stuck bit, not a slip.
pub const MIN_SLIP_S: f64 = 0.2;

/// The stuck threshold relative to the trace's mean speed.
pub const THRESHOLD_OF_MEAN: f64 = 0.1;

/// The features of the bit speed `w` at the times `t`.
pub fn stick_slip(t: &[f64], w: &[f64]) -> StickSlip {
    let n = t.len().min(w.len());
    let mean = if n > 0 {
        w[..n].iter().sum::<f64>() / n as f64
    } else {
        0.0
    };
    let threshold = (THRESHOLD_OF_MEAN * mean.abs()).max(0.05);
    let mut starts = vec![];
    let mut peaks = vec![];
    let mut above_since: Option<f64> = None;
    let mut peak = f64::NEG_INFINITY;
    for k in 0..n {
        if w[k] >= threshold {
            above_since.get_or_insert(t[k]);
            peak = peak.max(w[k]);
        } else {
            if let Some(since) = above_since.take() {
                if t[k] - since >= MIN_SLIP_S {
                    if !starts.is_empty() {
                        peaks.push(peak);
                    }
                    starts.push(t[k]);
                }
            }
            peak = f64::NEG_INFINITY;
        }
    }
    let period_s = (starts.len() >= 2)
        .then(|| (starts[starts.len() - 1] - starts[0]) / (starts.len() - 1) as f64);
    let mean_slip_peak_rad_s =
        (!peaks.is_empty()).then(|| peaks.iter().sum::<f64>() / peaks.len() as f64);
    StickSlip {
        stick_starts_s: starts,
        period_s,
        slip_peaks_rad_s: peaks,
        mean_slip_peak_rad_s,
        threshold_rad_s: threshold,
    }
}

/// A record channel's stick-slip cycles: where they begin and the levels that define
/// them. A model driven by a noisy record follows it sample by sample through steady
/// drilling and the growth of the oscillation, but once the bit sticks and slips, the
/// slips' timing drifts by tenths of a second from cycle to cycle (the noise is
/// amplified at every breakaway): compared sample by sample, even the true parameters
/// misfit there. The cycles' levels and period do not drift, so after the onset the
/// channel is compared by them.
#[derive(Clone, Debug, PartialEq)]
pub struct Cycles {
    /// The simulation time (s) the smoothed record first reaches halfway from its starting
    /// level to its peak.
    pub onset_s: f64,
    /// The starting level (the mean of the first [`START_FRACTION`] of the window).
    pub level: f64,
    /// Halfway from `level` to the peak: a cycle starts where the channel rises through it.
    pub halfway: f64,
}

/// The moving average (s) both the record and the model are smoothed by before their
/// features are taken: the record's noise would otherwise raise its peaks.
pub const FEATURE_SMOOTHING_S: f64 = 0.5;

/// The share of the window whose mean is the starting level.
pub const START_FRACTION: f64 = 0.05;

/// Peaks smaller than this fraction of the starting level are no stick-slip.
pub const MIN_RISE: f64 = 0.25;

/// The features are taken once the stage's window reaches this far past the onset (s).
pub const MIN_FEATURE_SPAN_S: f64 = 2.0;

impl Cycles {
    /// The record's cycles, or None if it does not stick-slip.
    pub fn of_record(t: &[f64], v: &[f64]) -> Option<Cycles> {
        if t.len() < 10 {
            return None;
        }
        let s = crate::drives::recorded::moving_average(t, v, 0.5 * FEATURE_SMOOTHING_S);
        let span = t[t.len() - 1] - t[0];
        let k = t
            .partition_point(|&x| x <= t[0] + START_FRACTION * span)
            .max(1);
        let level = s[..k].iter().sum::<f64>() / k as f64;
        let peak = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if peak - level < MIN_RISE * level.abs().max(f64::MIN_POSITIVE) {
            return None;
        }
        let halfway = level + 0.5 * (peak - level);
        let onset = s.iter().position(|&x| x >= halfway)?;
        Some(Cycles {
            onset_s: t[onset],
            level,
            halfway,
        })
    }

    /// The features' residuals over the samples after the onset: the smoothed channel's
    /// mean, peak and trough (in units of `scale`) and its period (relative), model less
    /// record; none until the window reaches [`MIN_FEATURE_SPAN_S`] past the onset.
    pub fn residuals(&self, t: &[f64], record: &[f64], model: &[f64], scale: f64) -> Vec<f64> {
        let k = t.partition_point(|&x| x <= self.onset_s);
        if t.len() < k + 2 || t[t.len() - 1] - self.onset_s < MIN_FEATURE_SPAN_S {
            return vec![];
        }
        let a = self.levels(&t[k..], &record[k..]);
        let b = self.levels(&t[k..], &model[k..]);
        vec![
            (b[0] - a[0]) / scale,
            (b[1] - a[1]) / scale,
            (b[2] - a[2]) / scale,
            (b[3] - a[3]) / a[3],
        ]
    }

    /// Mean, peak, trough and period of the smoothed series. The period is the mean time
    /// between rises through `halfway` (re-armed below the midpoint of `level` and
    /// `halfway`); with fewer than two rises, the span itself, so that a model that does
    /// not cycle is a long period, not a missing one.
    fn levels(&self, t: &[f64], v: &[f64]) -> [f64; 4] {
        let s = crate::drives::recorded::moving_average(t, v, 0.5 * FEATURE_SMOOTHING_S);
        let n = s.len() as f64;
        let mean = s.iter().sum::<f64>() / n;
        let peak = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let trough = s.iter().copied().fold(f64::INFINITY, f64::min);
        let rearm = 0.5 * (self.level + self.halfway);
        let mut rises = vec![];
        let mut armed = false;
        for (x, tk) in s.iter().zip(t) {
            if *x < rearm {
                armed = true;
            } else if armed && *x >= self.halfway {
                rises.push(*tk);
                armed = false;
            }
        }
        let span = t[t.len() - 1] - t[0];
        let period = if rises.len() >= 2 {
            (rises[rises.len() - 1] - rises[0]) / (rises.len() - 1) as f64
        } else {
            span
        };
        [mean, peak, trough, period]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sawtooth-like cycle: stuck for 4 s, then a half-sine slip of peak 40 rad/s for
    /// 3 s; period 7 s.
    #[test]
    fn a_made_cycle_gives_its_period_and_peak() {
        let dt = 0.01;
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * dt).collect();
        let w: Vec<f64> = t
            .iter()
            .map(|&t| {
                let phase = (t + 1.0) % 7.0;
                if phase < 4.0 {
                    0.0
                } else {
                    40.0 * (std::f64::consts::PI * (phase - 4.0) / 3.0).sin()
                }
            })
            .collect();
        let f = stick_slip(&t, &w);
        assert!((f.period_s.unwrap() - 7.0).abs() < 0.02, "{f:?}");
        assert!(
            (f.mean_slip_peak_rad_s.unwrap() - 40.0).abs() < 0.01,
            "{f:?}"
        );
        let steady = stick_slip(&t, &vec![15.0; t.len()]);
        assert!(steady.period_s.is_none() && steady.slip_peaks_rad_s.is_empty());
    }
}
