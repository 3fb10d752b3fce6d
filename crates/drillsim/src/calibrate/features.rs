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

/// A slip shorter than this (s) is the noise of a stuck bit, not a slip (a field string's;
/// a shorter string's is [`TimeScale::min_slip_s`]).
pub const MIN_SLIP_S: f64 = 0.2;

/// The times the features are taken over, from the string's first torsional period T₁:
/// the field values cap them, so a laboratory shaft's tenths of a second are resolved and a
/// string with T₁ ≥ 2.5 s (Fig. 10's 7.9 s, the 2500 m J well's 3.8 s) keeps the field
/// values exactly; a shorter field string (under about 1600 m) gets shorter times.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScale {
    /// The moving average taken before the features (s): min([`FEATURE_SMOOTHING_S`], T₁/5).
    pub smoothing_s: f64,
    /// The shortest slip (s): min([`MIN_SLIP_S`], T₁/12.5).
    pub min_slip_s: f64,
    /// The features are taken once the window reaches this far past the onset (s):
    /// min([`MIN_FEATURE_SPAN_S`], T₁).
    pub min_span_s: f64,
}

impl TimeScale {
    /// The field string's: the constants as they are.
    pub const FIELD: TimeScale = TimeScale {
        smoothing_s: FEATURE_SMOOTHING_S,
        min_slip_s: MIN_SLIP_S,
        min_span_s: MIN_FEATURE_SPAN_S,
    };

    /// The scale of a string whose first torsional period is `t1_s` (s); not finite or
    /// not positive: [`TimeScale::FIELD`].
    pub fn of_period(t1_s: f64) -> TimeScale {
        if !(t1_s.is_finite() && t1_s > 0.0) {
            return TimeScale::FIELD;
        }
        TimeScale {
            smoothing_s: FEATURE_SMOOTHING_S.min(t1_s / 5.0),
            min_slip_s: MIN_SLIP_S.min(t1_s / 12.5),
            min_span_s: MIN_FEATURE_SPAN_S.min(t1_s),
        }
    }
}

/// The stuck threshold relative to the trace's mean speed.
pub const THRESHOLD_OF_MEAN: f64 = 0.1;

/// The features of the bit speed `w` at the times `t`, a slip lasting at least
/// `min_slip_s` ([`MIN_SLIP_S`] for a field string).
pub fn stick_slip(t: &[f64], w: &[f64], min_slip_s: f64) -> StickSlip {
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
                if t[k] - since >= min_slip_s {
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
    /// The times the features are taken over.
    pub scale: TimeScale,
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
    pub fn of_record(t: &[f64], v: &[f64], scale: TimeScale) -> Option<Cycles> {
        if t.len() < 10 {
            return None;
        }
        let s = crate::drives::recorded::moving_average(t, v, 0.5 * scale.smoothing_s);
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
            scale,
        })
    }

    /// The features' residuals over the samples after the onset: the smoothed channel's
    /// mean, peak and trough (in units of `scale`) and its period (relative), model less
    /// record; none until the window reaches the scale's `min_span_s` past the onset.
    pub fn residuals(&self, t: &[f64], record: &[f64], model: &[f64], scale: f64) -> Vec<f64> {
        let k = t.partition_point(|&x| x <= self.onset_s);
        if t.len() < k + 2 || t[t.len() - 1] - self.onset_s < self.scale.min_span_s {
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

    /// Mean, peak, trough and period of the smoothed series, each taken so that the
    /// cycles' phase does not move it. The period is the lag of the autocorrelation's
    /// first maximum after its first zero (refined by a parabola through the three lags
    /// around it); with no such maximum, the span itself: a model that does not cycle is a
    /// long period, not a missing one. The peaks are the breakaways (maxima above
    /// `halfway`, at least half a period apart); over the whole cycles between the first
    /// and the last of them, the features are the mean of the later peaks, of the troughs
    /// between them and of each cycle's mean. With fewer than two peaks, the span's mean
    /// and its [`UPPER_QUANTILE`] and 1 − [`UPPER_QUANTILE`] quantiles.
    fn levels(&self, t: &[f64], v: &[f64]) -> [f64; 4] {
        let s = crate::drives::recorded::moving_average(t, v, 0.5 * self.scale.smoothing_s);
        let n = s.len();
        let mean = s.iter().sum::<f64>() / n as f64;
        let mut sorted = s.clone();
        sorted.sort_by(f64::total_cmp);
        let quantile = |q: f64| sorted[((n - 1) as f64 * q).round() as usize];
        let span = t[n - 1] - t[0];
        let dt = span / (n - 1) as f64;
        let d: Vec<f64> = s.iter().map(|x| x - mean).collect();
        let r = |lag: usize| -> f64 {
            d[..n - lag]
                .iter()
                .zip(&d[lag..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / (n - lag) as f64
        };
        let max_lag = ((n as f64) * MAX_LAG_FRACTION) as usize;
        let mut period = span;
        let mut crossed = false;
        let mut prev = (r(0), r(1));
        for lag in 2..max_lag {
            let now = r(lag);
            if prev.1 < 0.0 {
                crossed = true;
            }
            if crossed && prev.1 > prev.0 && prev.1 >= now && prev.1 > 0.0 {
                // The maximum at lag − 1, refined.
                let (a, b, c) = (prev.0, prev.1, now);
                let den = a - 2.0 * b + c;
                let shift = if den != 0.0 { 0.5 * (a - c) / den } else { 0.0 };
                period = ((lag - 1) as f64 + shift.clamp(-0.5, 0.5)) * dt;
                break;
            }
            prev = (prev.1, now);
        }
        // The breakaways: maxima above halfway, at least half a period apart; each
        // cycle's trough lies between two of them.
        let min_gap = ((0.5 * period / dt) as usize).max(1);
        let mut peaks: Vec<usize> = vec![];
        for k in 1..n.saturating_sub(1) {
            if s[k] >= self.halfway && s[k] >= s[k - 1] && s[k] > s[k + 1] {
                match peaks.last() {
                    Some(&j) if k - j < min_gap => {
                        if s[k] > s[j] {
                            *peaks.last_mut().expect("non-empty") = k;
                        }
                    }
                    _ => peaks.push(k),
                }
            }
        }
        if peaks.len() < 2 {
            return [
                mean,
                quantile(UPPER_QUANTILE),
                quantile(1.0 - UPPER_QUANTILE),
                period,
            ];
        }
        let cycles = (peaks.len() - 1) as f64;
        let mut peak = 0.0;
        let mut trough = 0.0;
        let mut whole = 0.0;
        for w in peaks.windows(2) {
            let part = &s[w[0]..=w[1]];
            peak += s[w[1]] / cycles;
            trough += part.iter().copied().fold(f64::INFINITY, f64::min) / cycles;
            whole += part.iter().sum::<f64>() / part.len() as f64 / cycles;
        }
        [whole, peak, trough, period]
    }
}

/// The quantile taken as the cycles' peak (and its complement as their trough).
pub const UPPER_QUANTILE: f64 = 0.95;

/// The longest lag searched for the period, as a fraction of the span: beyond it the
/// autocorrelation rests on too few products.
pub const MAX_LAG_FRACTION: f64 = 0.75;

#[cfg(test)]
mod tests {
    use super::*;

    /// Field strings keep the constants; a laboratory shaft's are its period's fractions.
    #[test]
    fn the_time_scale_follows_the_first_torsional_period_below_the_field_values() {
        // Fig. 10's T₁ (0.794 rad/s) and the J well's (1.637 rad/s): the constants.
        for w in [0.794, 1.637] {
            assert_eq!(
                TimeScale::of_period(2.0 * std::f64::consts::PI / w),
                TimeScale::FIELD
            );
        }
        let lab = TimeScale::of_period(0.25);
        assert_eq!(
            (lab.smoothing_s, lab.min_slip_s, lab.min_span_s),
            (0.05, 0.02, 0.25)
        );
        assert_eq!(TimeScale::of_period(f64::NAN), TimeScale::FIELD);
        assert_eq!(TimeScale::of_period(0.0), TimeScale::FIELD);
    }

    /// A torque that is steady for 10 s and then cycles (a slow wind-up, a sharp drop, a
    /// trough) with period 7 s: the onset is found, the period comes back from the
    /// autocorrelation, and the same cycles shifted by 0.4 s give the same features to a
    /// few per cent of their swing (the phase does not move them).
    #[test]
    fn cycles_give_their_period_and_levels_whatever_their_phase() {
        let dt = 0.01;
        let t: Vec<f64> = (0..6000).map(|i| i as f64 * dt).collect();
        let torque = |shift: f64| -> Vec<f64> {
            t.iter()
                .map(|&t| {
                    if t < 10.0 {
                        return 5000.0;
                    }
                    let phase = (t - 10.0 + shift) % 7.0;
                    if phase < 5.0 {
                        5000.0 + 8000.0 * phase / 5.0
                    } else {
                        13000.0 - 18000.0 * ((phase - 5.0) / 2.0).sin()
                    }
                })
                .collect()
        };
        let record = torque(0.0);
        let c = Cycles::of_record(&t, &record, TimeScale::FIELD).unwrap();
        assert!((10.0..16.0).contains(&c.onset_s), "{c:?}");
        let a = c.levels(
            &t[t.partition_point(|&x| x <= c.onset_s)..],
            &record[t.partition_point(|&x| x <= c.onset_s)..],
        );
        assert!((a[3] - 7.0).abs() < 0.05, "period {}", a[3]);
        let k = t.partition_point(|&x| x <= c.onset_s);
        let shifted = torque(0.4);
        let b = c.levels(&t[k..], &shifted[k..]);
        for i in 0..3 {
            assert!((a[i] - b[i]).abs() < 0.03 * 18000.0, "{i}: {a:?} vs {b:?}");
        }
        assert!((a[3] - b[3]).abs() < 0.05);
        // Steady drilling has no cycles.
        assert!(Cycles::of_record(&t, &vec![5000.0; t.len()], TimeScale::FIELD).is_none());
    }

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
        let f = stick_slip(&t, &w, MIN_SLIP_S);
        assert!((f.period_s.unwrap() - 7.0).abs() < 0.02, "{f:?}");
        assert!(
            (f.mean_slip_peak_rad_s.unwrap() - 40.0).abs() < 0.01,
            "{f:?}"
        );
        let steady = stick_slip(&t, &vec![15.0; t.len()], MIN_SLIP_S);
        assert!(steady.period_s.is_none() && steady.slip_peaks_rad_s.is_empty());
    }
}
