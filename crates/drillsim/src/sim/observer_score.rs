//! Scores of an observer against the simulator's truth, over the metrics window: RMS
//! errors of the estimates, the parameter estimates against the layer's true values, and
//! the detections: stuck sample-wise (precision, recall, F1, mean delay after a true stick
//! entry), bit-bounce episode-wise (an episode is a slip phase in which the true bit leaves
//! the rock).
//!
//! It sits with the run, not in [`crate::observer`]: it reads the run's rows by their
//! columns ([`super::column`]) and its events, and the observer lies below the simulation.

use super::{column, Event, NCOL};
use crate::model::Drillstring;
use serde::Serialize;

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// RMS estimation errors over the metrics window.
pub struct Rms {
    /// Bit speed (rad/s).
    pub bit_speed_rad_s: f64,
    /// The bit speed's RMS error over the rotary speed set point.
    pub bit_speed_over_omega_d: f64,
    /// Twist (rad).
    pub twist_rad: f64,
    /// Torque on bit (N m).
    pub tob_n_m: f64,
    /// Weight on bit (N).
    pub wob_n: f64,
    /// Bit axial velocity (m/s).
    pub bit_axial_velocity_m_s: f64,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// A parameter's final estimate against the truth.
pub struct Parameter {
    /// The estimate at the end of the run.
    pub estimate: f64,
    /// The true value.
    pub truth: f64,
    /// (estimate − truth) / truth.
    pub error: f64,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// A fitted parameter of the law in force, by its scenario name, against the truth.
pub struct NamedParameter {
    /// Its scenario field name (`rock.friction_mu0`).
    pub name: String,
    /// The estimate at the end of the run.
    pub estimate: f64,
    /// The true value (the last row's layer's).
    pub truth: f64,
    /// (estimate − truth) / truth.
    pub error: f64,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// A detector's score against the true events.
pub struct Detection {
    /// Detected that were true; None without a detection.
    pub precision: Option<f64>,
    /// True that were detected; None without a true event.
    pub recall: Option<f64>,
    /// Harmonic mean of precision and recall.
    pub f1: Option<f64>,
    /// Stick: mean time from a true stick entry to its detection (s); None without one.
    pub mean_delay_s: Option<f64>,
    /// Stick: samples; bounce: episodes.
    pub true_count: usize,
    /// Stick: samples; bounce: episodes detected.
    pub detected_count: usize,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// The lagged estimates' RMS errors against the truth at the same (lagged) time.
pub struct LaggedRms {
    /// Bit speed (rad/s).
    pub bit_speed_rad_s: f64,
    /// The bit speed's RMS error over the rotary speed set point.
    pub bit_speed_over_omega_d: f64,
    /// Torque on bit (N m).
    pub tob_n_m: f64,
    /// Weight on bit (N).
    pub wob_n: f64,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// The slip phases' peak bit speeds, estimated against true.
pub struct Peaks {
    /// Slip phases (runs of the true bit speed above half the set speed) the scored span
    /// holds whole.
    pub count: usize,
    /// Mean of |estimated peak − true peak| / true peak.
    pub mean_relative_error: Option<f64>,
    /// Largest of |estimated peak − true peak| / true peak.
    pub max_relative_error: Option<f64>,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// Stick phases' starts or ends, detected against true (the detected edge nearest the
/// true one within ±0.5 s).
pub struct Edges {
    /// True edges in the scored span.
    pub count: usize,
    /// True edges with no detected edge within ±0.5 s.
    pub missed: usize,
    /// Mean of detected − true (s).
    pub mean_error_s: Option<f64>,
    /// Largest |detected − true| (s).
    pub max_abs_error_s: Option<f64>,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// The lagged estimates (the bit one travel time ago) scored against the truth at the time
/// they are of: the rows whose lagged time falls in the metrics window.
pub struct LaggedScore {
    /// Mean torsional lag (s): channel delay, smoothing and travel time to the bit.
    pub lag_s: f64,
    /// Mean axial lag (s).
    pub axial_lag_s: f64,
    /// RMS errors.
    pub rms: LaggedRms,
    /// Slip phases' peak bit speeds.
    pub slip_peaks: Peaks,
    /// Stick phases' starts.
    pub stick_starts: Edges,
    /// Stick phases' ends.
    pub stick_ends: Edges,
    /// The lagged stick state, sample-wise.
    pub stick: Detection,
    /// Bounce episodes (slip phases in which the bit leaves the rock), from the lagged WOB.
    pub bounce: Detection,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
/// How well the observer did over the metrics window.
pub struct ObserverScore {
    /// Start of the window (s).
    pub window_start_s: f64,
    /// RMS errors.
    pub rms: Rms,
    /// μ₀ against the truth (the paper's law only: absent under another).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_mu0: Option<Parameter>,
    /// α against the truth (the paper's law only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_alpha: Option<Parameter>,
    /// From this time on μ₀ and α stay within ±10 % of the truth (None: never, or another
    /// law than the paper's).
    pub parameters_within_10_percent_from_s: Option<f64>,
    /// The stick detector.
    pub stick: Detection,
    /// The bounce detector.
    pub bounce: Detection,
    /// The lagged estimates.
    pub lagged: LaggedScore,
    /// Every fitted parameter of the law in force, by name ([`named_parameters`]).
    pub fitted_parameters: Vec<NamedParameter>,
}

/// The fitted parameters `names` (the law's fit set) with their final estimates `values`
/// against the truth: the parameters of the law of the last row's layer.
pub fn named_parameters(
    model: &Drillstring,
    rows: &[[f64; NCOL]],
    names: &[&str],
    values: &[f64],
) -> Vec<NamedParameter> {
    use crate::bitlaws::Fittable;
    let layer = rows.last().map_or(0, |r| r[column("layer")] as usize);
    let law = &model.layers()[layer].bit_rock;
    names
        .iter()
        .zip(values)
        .map(|(&name, &estimate)| {
            let truth = law
                .fit_index(name)
                .map_or(f64::NAN, |i| law.fit_parameter(i));
            NamedParameter {
                name: name.to_string(),
                estimate,
                truth,
                error: (estimate - truth) / truth,
            }
        })
        .collect()
}

/// Column `col` of the rows at time `t`, linearly interpolated (clamped to the run).
fn at_time(rows: &[[f64; NCOL]], col: usize, t: f64) -> f64 {
    let k = rows.partition_point(|r| r[0] < t);
    if k == 0 {
        return rows.first().map_or(0.0, |r| r[col]);
    }
    if k >= rows.len() {
        return rows.last().map_or(0.0, |r| r[col]);
    }
    let (a, b) = (&rows[k - 1], &rows[k]);
    let f = if b[0] > a[0] {
        (t - a[0]) / (b[0] - a[0])
    } else {
        0.0
    };
    a[col] + f * (b[col] - a[col])
}

/// Fills the columns of the truth at each row's lag: the bit speed and torque on bit at
/// t − lag_s, the WOB at t − axial_lag_s (linear interpolation of the rows).
pub fn fill_truth_at_lag(rows: &mut [[f64; NCOL]]) {
    let c = |name| column(name);
    let pairs = [
        ("bit_speed_rad_s", "bit_speed_at_lag_rad_s", "lag_s"),
        ("tob_n_m", "tob_at_lag_n_m", "lag_s"),
        ("wob_n", "wob_at_lag_n", "axial_lag_s"),
    ];
    for (truth, shifted, lag) in pairs {
        let values: Vec<f64> = rows
            .iter()
            .map(|r| at_time(rows, c(truth), r[0] - r[c(lag)]))
            .collect();
        for (r, v) in rows.iter_mut().zip(values) {
            r[c(shifted)] = v;
        }
    }
}

/// Runs of `flag` over the samples: (start index, end index exclusive, value).
fn runs(flag: &[bool]) -> Vec<(usize, usize, bool)> {
    let mut out = vec![];
    let mut start = 0;
    for k in 1..=flag.len() {
        if k == flag.len() || flag[k] != flag[start] {
            out.push((start, k, flag[start]));
            start = k;
        }
    }
    out
}

/// The true stick state as a driller counts stick phases: a slip of less than 0.3 s inside
/// a stick phase (the bit's chatter as it sticks) is filled, and a stick of less than 0.3 s
/// inside a slip phase dropped.
fn settled(times: &[f64], flag: &[bool]) -> Vec<bool> {
    let mut out = flag.to_vec();
    for want in [false, true] {
        for (a, b, v) in runs(&out.clone()) {
            let inner = a > 0 && b < out.len();
            if v == want && inner && times[b - 1] - times[a] < 0.3 {
                out[a..b].fill(!want);
            }
        }
    }
    out
}

/// Edges of a flag (indices where it turns to `to`).
fn edges(flag: &[bool], to: bool) -> Vec<usize> {
    (1..flag.len())
        .filter(|&k| flag[k] == to && flag[k - 1] != to)
        .collect()
}

fn edge_score(times: &[f64], truth: &[bool], est: &[bool], to: bool) -> Edges {
    let true_edges = edges(truth, to);
    let est_edges: Vec<f64> = edges(est, to).iter().map(|&k| times[k]).collect();
    let mut errors = vec![];
    let mut missed = 0;
    for &k in &true_edges {
        let t = times[k];
        let nearest = est_edges
            .iter()
            .map(|&te| te - t)
            .filter(|d| d.abs() <= 0.5)
            .min_by(|a, b| a.abs().total_cmp(&b.abs()));
        match nearest {
            Some(d) => errors.push(d),
            None => missed += 1,
        }
    }
    Edges {
        count: true_edges.len(),
        missed,
        mean_error_s: (!errors.is_empty())
            .then(|| errors.iter().sum::<f64>() / errors.len() as f64),
        max_abs_error_s: errors.iter().map(|d| d.abs()).reduce(f64::max),
    }
}

/// Scores the lagged estimates: rows whose lagged time is in the window, against the truth
/// at that time.
fn score_lagged(rows: &[[f64; NCOL]], events: &[Event], window_start: f64) -> LaggedScore {
    let c = |name| column(name);
    let win: Vec<&[f64; NCOL]> = rows
        .iter()
        .filter(|r| r[0] - r[c("lag_s")] >= window_start)
        .collect();
    if win.is_empty() {
        return LaggedScore::default();
    }
    let n = win.len() as f64;
    let mean = |col: usize| win.iter().map(|r| r[col]).sum::<f64>() / n;
    let rms = |truth: usize, est: usize| {
        (win.iter().map(|r| (r[est] - r[truth]).powi(2)).sum::<f64>() / n).sqrt()
    };
    let omega = mean(c("rotary_speed_set_rad_s"));
    let bit = rms(c("bit_speed_at_lag_rad_s"), c("bit_speed_lagged_rad_s"));
    let times: Vec<f64> = win.iter().map(|r| r[0] - r[c("lag_s")]).collect();
    let truth_stuck = settled(
        &times,
        &times
            .iter()
            .map(|&t| at_time(rows, c("stuck"), t) > 0.5)
            .collect::<Vec<_>>(),
    );
    let est_stuck: Vec<bool> = win.iter().map(|r| r[c("stuck_lagged")] > 0.5).collect();
    let tp = truth_stuck
        .iter()
        .zip(&est_stuck)
        .filter(|(a, b)| **a && **b)
        .count();
    let actual = truth_stuck.iter().filter(|a| **a).count();
    let predicted = est_stuck.iter().filter(|a| **a).count();
    let (precision, recall, f1) = scored(tp, predicted, actual);
    // Slip phases at the lagged time: complete ones for the peaks, all for bounce.
    let phases: Vec<(usize, usize)> = runs(&truth_stuck)
        .into_iter()
        .filter(|&(_, _, stuck)| !stuck)
        .map(|(a, b, _)| (a, b))
        .collect();
    // Slip phases' peaks: runs of the true bit speed above half the set speed that the
    // scored span holds whole, settled like the stick phases (the bit's chatter crossing
    // the level makes no phase of its own); the estimate's peak within 0.3 s of the run.
    let fast = settled(
        &times,
        &win.iter()
            .map(|r| r[c("bit_speed_at_lag_rad_s")] > 0.5 * r[c("rotary_speed_set_rad_s")])
            .collect::<Vec<_>>(),
    );
    let mut peak_errors = vec![];
    for (a, b, is_fast) in runs(&fast) {
        if !is_fast || a == 0 || b == win.len() {
            continue;
        }
        let truth = win[a..b]
            .iter()
            .map(|r| r[c("bit_speed_at_lag_rad_s")])
            .fold(f64::MIN, f64::max);
        let (t0, t1) = (times[a] - 0.3, times[b - 1] + 0.3);
        let est = win
            .iter()
            .zip(&times)
            .filter(|(_, &t)| t >= t0 && t <= t1)
            .map(|(r, _)| r[c("bit_speed_lagged_rad_s")])
            .fold(f64::MIN, f64::max);
        if truth > 0.0 {
            peak_errors.push(((est - truth) / truth).abs());
        }
    }
    let lift_offs: Vec<f64> = events
        .iter()
        .filter(|e| e.kind == "lift-off")
        .map(|e| e.time_s)
        .collect();
    let axial_times: Vec<f64> = win.iter().map(|r| r[0] - r[c("axial_lag_s")]).collect();
    let (mut truth_eps, mut said_eps, mut hits) = (0, 0, 0);
    for &(a, b) in &phases {
        let (t0, t1) = (times[a], times[b - 1]);
        let inside = |t: f64| t >= t0 && t <= t1;
        let truly = lift_offs.iter().any(|&t| inside(t));
        let said = win
            .iter()
            .zip(&axial_times)
            .any(|(r, &t)| inside(t) && r[c("bouncing_lagged")] > 0.5);
        truth_eps += truly as usize;
        said_eps += said as usize;
        hits += (truly && said) as usize;
    }
    let (bp, br, bf) = scored(hits, said_eps, truth_eps);
    LaggedScore {
        lag_s: mean(c("lag_s")),
        axial_lag_s: mean(c("axial_lag_s")),
        rms: LaggedRms {
            bit_speed_rad_s: bit,
            bit_speed_over_omega_d: bit / omega.max(1e-9),
            tob_n_m: rms(c("tob_at_lag_n_m"), c("tob_lagged_n_m")),
            wob_n: rms(c("wob_at_lag_n"), c("wob_lagged_n")),
        },
        slip_peaks: Peaks {
            count: peak_errors.len(),
            mean_relative_error: (!peak_errors.is_empty())
                .then(|| peak_errors.iter().sum::<f64>() / peak_errors.len() as f64),
            max_relative_error: peak_errors.iter().copied().reduce(f64::max),
        },
        stick_starts: edge_score(&times, &truth_stuck, &est_stuck, true),
        stick_ends: edge_score(&times, &truth_stuck, &est_stuck, false),
        stick: Detection {
            precision,
            recall,
            f1,
            mean_delay_s: None,
            true_count: actual,
            detected_count: predicted,
        },
        bounce: Detection {
            precision: bp,
            recall: br,
            f1: bf,
            mean_delay_s: None,
            true_count: truth_eps,
            detected_count: said_eps,
        },
    }
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

fn scored(tp: usize, predicted: usize, actual: usize) -> (Option<f64>, Option<f64>, Option<f64>) {
    let p = ratio(tp, predicted);
    let r = ratio(tp, actual);
    let f1 = match (p, r) {
        (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
        (Some(_), Some(_)) => Some(0.0),
        _ => None,
    };
    (p, r, f1)
}

/// Scores the rows from `window_start` on.
pub fn score(
    model: &Drillstring,
    rows: &[[f64; NCOL]],
    events: &[Event],
    window_start: f64,
) -> ObserverScore {
    let c = |name| column(name);
    let win: Vec<&[f64; NCOL]> = rows.iter().filter(|r| r[0] >= window_start).collect();
    let n = win.len().max(1) as f64;
    let rms = |truth: usize, est: usize| {
        (win.iter().map(|r| (r[est] - r[truth]).powi(2)).sum::<f64>() / n).sqrt()
    };
    let bit = rms(c("bit_speed_rad_s"), c("bit_speed_est_rad_s"));
    let omega = win
        .iter()
        .map(|r| r[c("rotary_speed_set_rad_s")])
        .sum::<f64>()
        / n;
    let truth_of = |r: &[f64; NCOL]| {
        let rock = &model.layers()[r[c("layer")] as usize].rock;
        (rock.friction_mu0, rock.friction_alpha)
    };
    let last = rows.last().copied().unwrap_or([0.0; NCOL]);
    let (mu_true, alpha_true) = truth_of(&last);
    let paper = matches!(
        model.layers()[last[c("layer")] as usize].bit_rock,
        crate::bitlaws::BitRock::YigitChristoforou(_)
    );
    let param = |est: f64, truth: f64| Parameter {
        estimate: est,
        truth,
        error: (est - truth) / truth,
    };
    let within = |r: &[f64; NCOL]| {
        let (m, a) = truth_of(r);
        ((r[c("friction_mu0_est")] - m) / m).abs() <= 0.1
            && ((r[c("friction_alpha_est")] - a) / a).abs() <= 0.1
    };
    let converged = match rows.iter().rposition(|r| !within(r)) {
        None => rows.first().map(|r| r[0]),
        Some(k) if k + 1 < rows.len() => Some(rows[k + 1][0]),
        Some(_) => None,
    };

    // Stuck, sample-wise.
    let (st, se) = (c("stuck"), c("stuck_est"));
    let actual = win.iter().filter(|r| r[st] > 0.5).count();
    let predicted = win.iter().filter(|r| r[se] > 0.5).count();
    let tp = win.iter().filter(|r| r[st] > 0.5 && r[se] > 0.5).count();
    let (precision, recall, f1) = scored(tp, predicted, actual);
    let mut delays = vec![];
    for k in 1..win.len() {
        if win[k][st] > 0.5 && win[k - 1][st] < 0.5 {
            let start = win[k][0];
            let found = win[k..]
                .iter()
                .take_while(|r| r[st] > 0.5)
                .find(|r| r[se] > 0.5);
            if let Some(r) = found {
                delays.push(r[0] - start);
            }
        }
    }
    let stick = Detection {
        precision,
        recall,
        f1,
        mean_delay_s: (!delays.is_empty())
            .then(|| delays.iter().sum::<f64>() / delays.len() as f64),
        true_count: actual,
        detected_count: predicted,
    };

    // Bounce, episode-wise over the slip phases of the window.
    let mut phases: Vec<(f64, f64)> = vec![];
    let mut open: Option<f64> = None;
    for r in &win {
        match (r[st] > 0.5, open) {
            (false, None) => open = Some(r[0]),
            (true, Some(t0)) => {
                phases.push((t0, r[0]));
                open = None;
            }
            _ => {}
        }
    }
    if let Some(t0) = open {
        phases.push((t0, win.last().map_or(t0, |r| r[0])));
    }
    let lift_offs: Vec<f64> = events
        .iter()
        .filter(|e| e.kind == "lift-off")
        .map(|e| e.time_s)
        .collect();
    let (be, wb) = (c("bouncing_est"), c("wob_n"));
    let mut truth_eps = 0;
    let mut predicted_eps = 0;
    let mut hits = 0;
    for &(a, b) in &phases {
        let inside = |t: f64| t >= a && t <= b;
        let truly = lift_offs.iter().any(|&t| inside(t))
            || win.iter().any(|r| inside(r[0]) && r[wb] <= 0.0);
        let said = win.iter().any(|r| inside(r[0]) && r[be] > 0.5);
        truth_eps += truly as usize;
        predicted_eps += said as usize;
        hits += (truly && said) as usize;
    }
    let (precision, recall, f1) = scored(hits, predicted_eps, truth_eps);
    ObserverScore {
        window_start_s: window_start,
        rms: Rms {
            bit_speed_rad_s: bit,
            bit_speed_over_omega_d: bit / omega.max(1e-9),
            twist_rad: rms(c("twist_rad"), c("twist_est_rad")),
            tob_n_m: rms(c("tob_n_m"), c("tob_est_n_m")),
            wob_n: rms(c("wob_n"), c("wob_est_n")),
            bit_axial_velocity_m_s: rms(
                c("bit_axial_velocity_m_s"),
                c("bit_axial_velocity_est_m_s"),
            ),
        },
        friction_mu0: paper.then(|| param(last[c("friction_mu0_est")], mu_true)),
        friction_alpha: paper.then(|| param(last[c("friction_alpha_est")], alpha_true)),
        parameters_within_10_percent_from_s: converged,
        stick,
        bounce: Detection {
            precision,
            recall,
            f1,
            mean_delay_s: None,
            true_count: truth_eps,
            detected_count: predicted_eps,
        },
        lagged: score_lagged(rows, events, window_start),
        fitted_parameters: vec![],
    }
}
