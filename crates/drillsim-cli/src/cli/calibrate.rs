//! `drillsim calibrate`: fit scenario fields to a record, then write the calibrated
//! scenario, a report and the overlay of record and model.

use super::ScenarioArgs;
use crate::output::plot::{self, TimePanel};
use drillsim::calibrate::{
    self, features, record_channel, Calibration, FitField, Match, Options, Problem, Setup,
};
use drillsim::drives::recorded::Imposes;
use drillsim::record::RecordChannel;
use drillsim::scenario::Scenario;
use drillsim::scenario::WobChannel;
use drillsim::sim::Column;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// `drillsim calibrate`'s arguments.
#[derive(clap::Args)]
pub struct CalibrateOptions {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The record: a CSV file with a header row (a run with an observer writes one,
    /// record.csv, read without --map) [default: the scenario's `[record] file`].
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Which column is which channel, as `replay --map`: CHANNEL=COLUMN:UNIT[:FILL],
    /// repeatable; replaces the scenario's `[record] map`. Without either: drillsim's own
    /// record columns.
    #[arg(long = "map", value_name = "CHANNEL=COLUMN:UNIT")]
    pub maps: Vec<String>,
    /// A field to fit and its bounds, FIELD:LO:HI, repeatable, e.g.
    /// --fit rock.friction_mu0:0.02:0.2 --fit material.shear_modulus_pa:4e10:1.6e11.
    /// The scenario's value (after --set) is the start.
    #[arg(long = "fit", value_name = "FIELD:LO:HI", required = true)]
    pub fits: Vec<String>,
    /// A channel the model must reproduce, CHANNEL[:WEIGHT], repeatable: surface_torque,
    /// hook_load, wob, rop, bit_speed, bit_angle, and with --drive-from voltage also
    /// table_speed and current. Each is compared in units of its own standard deviation.
    #[arg(long = "match", value_name = "CHANNEL[:WEIGHT]", required = true)]
    pub matches: Vec<String>,
    /// The record times START:END (s) fitted [default: the whole record]. The model
    /// starts at START from the scenario's initial state (steady drilling at the
    /// recorded speed, or at rest where the table is at rest): choose a START where the
    /// string is in that state.
    #[arg(long, value_name = "START:END")]
    pub window: Option<String>,
    /// The recorded channel that drives the model: table_speed (an ideal speed source),
    /// voltage (on the DC motor) or surface_torque (the drive's torque on the table).
    #[arg(long, value_name = "CHANNEL", default_value = "table_speed")]
    pub drive_from: String,
    /// The recorded channel that sets the WOB over the window, as [operation.wob_record]:
    /// wob, or hook_load (read as the weight indicator) [default: the scenario's
    /// operation].
    #[arg(long, value_name = "CHANNEL")]
    pub wob_from: Option<String>,
    /// The centred moving average (s) taken of the driving channel: a noisy record's
    /// start level is its mean, not one noise draw.
    #[arg(long, value_name = "S", default_value_t = drillsim::calibrate::DEFAULT_SMOOTHING_S)]
    pub smoothing: f64,
    /// Compare each matched channel sample by sample everywhere. By default, once the
    /// record's stick-slip begins (where the channel first rises halfway to its peak),
    /// the cycles are compared by their mean, breakaway peak, trough and period
    /// instead: a model driven by a noisy record slips tenths of a second off the
    /// record's timing, cycle after cycle, even at the true values.
    #[arg(long)]
    pub no_features: bool,
    /// Model runs of the global search (0: start the refinement from the scenario's values).
    #[arg(long, value_name = "N", default_value_t = 48)]
    pub global: usize,
    /// Windows of the refinement (the last is the whole window, each before it half the next).
    #[arg(long, value_name = "K", default_value_t = 4)]
    pub stages: usize,
    /// Levenberg–Marquardt iterations per window at most.
    #[arg(long, value_name = "N", default_value_t = 16)]
    pub iterations: usize,
    /// Refinements from different starts (the global search's best members that lie
    /// apart); fields on which those that fit equally well disagree are reported as not
    /// determined.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub starts: usize,
    /// Walks along a flat valley at most (up to 20): where a probe of ±10 % along the
    /// local fit's directions, or a Gauss–Newton step on ±5 % differences, fits better
    /// than the refinements' best end (by over 0.1 %), the refinement goes on from there
    /// (0: the probe only reports the valley).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub walks: usize,
    /// The global search's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Start afresh: remove the output folder's checkpoint.json first (by default the
    /// same command resumes from it, and another calibration's is refused).
    #[arg(long)]
    pub fresh: bool,
    /// Parallel model runs [default: the number of cores].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Output directory [default: out/calibrate-<scenario name>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress and no report on the terminal.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The window: `A:B`, either side empty for the record's start or end.
fn window(text: Option<&str>, setup: &Setup) -> anyhow::Result<(f64, f64)> {
    let (first, last) = calibrate::record_span(&setup.record, &setup.map)?;
    let Some(text) = text else {
        return Ok((first, last));
    };
    let parsed = super::replay::parse_window(text)?;
    let w = (
        if parsed.start_s.is_finite() {
            parsed.start_s
        } else {
            first
        },
        if parsed.end_s.is_finite() {
            parsed.end_s
        } else {
            last
        },
    );
    if w.1 <= w.0 {
        anyhow::bail!("--window {text}: the end must be after the start");
    }
    if w.0 < first || w.1 > last {
        anyhow::bail!(
            "--window {text}: the record '{}' spans {first} s to {last} s; choose a window inside it",
            setup.record.display()
        );
    }
    Ok(w)
}

#[derive(Serialize)]
struct ChannelReport {
    channel: &'static str,
    weight: f64,
    /// The record's standard deviation over the window (the normalisation, SI).
    record_std: f64,
    rms_start: f64,
    rms_calibrated: f64,
}

#[derive(Serialize)]
struct FeatureReport {
    record: features::StickSlip,
    start: features::StickSlip,
    calibrated: features::StickSlip,
    /// (calibrated − record) / record of the period, and of the mean slip peak.
    period_error: Option<f64>,
    slip_peak_error: Option<f64>,
}

#[derive(Serialize)]
struct Report<'a> {
    scenario: &'a str,
    record: String,
    window_s: (f64, f64),
    drive_from: &'static str,
    smoothing_s: f64,
    jobs: usize,
    wall_time_s: f64,
    calibration: &'a Calibration,
    channels: Vec<ChannelReport>,
    /// The bit's stick-slip where the record has its speed.
    bit_speed: Option<FeatureReport>,
}

pub fn calibrate(o: &CalibrateOptions) -> anyhow::Result<()> {
    let began = Instant::now();
    let scenario = o.scenario.resolve()?;
    let Some(drive_from) = Imposes::from_name(&o.drive_from) else {
        anyhow::bail!(
            "--drive-from {}: the channel that drives the model is table_speed, voltage or surface_torque",
            o.drive_from
        );
    };
    let wob_from = match o.wob_from.as_deref() {
        None => None,
        Some(name) => Some(WobChannel::from_name(name).ok_or_else(|| {
            anyhow::anyhow!("--wob-from {name}: the channel that sets the WOB is wob or hook_load")
        })?),
    };
    let (given, named_by, maps) =
        super::record_of(o.record.as_deref(), &o.maps, &scenario, "--record")?;
    if !given.is_file() {
        anyhow::bail!("{named_by} {}: no such file", given.display());
    }
    let record = std::path::absolute(&given).unwrap_or(given.clone());
    let fit = o
        .fits
        .iter()
        .map(|f| FitField::parse(f))
        .collect::<Result<Vec<_>, _>>()?;
    let matches = o
        .matches
        .iter()
        .map(|m| Match::parse(m))
        .collect::<Result<Vec<_>, _>>()?;
    let mut setup = Setup {
        scenario: scenario.clone(),
        record,
        map: maps,
        fit,
        matches,
        window: (0.0, 0.0),
        drive_from,
        wob_from,
        smoothing_s: o.smoothing,
        features: !o.no_features,
    };
    let dir = o.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(format!(
            "calibrate-{}",
            super::safe_name(&scenario.name, "scenario")
        ))
    });
    let jobs = o
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let checkpoint = dir.join("checkpoint.json");
    let options = Options {
        jobs,
        global_evaluations: o.global,
        stages: o.stages,
        max_iterations: o.iterations,
        starts: o.starts,
        walks: o.walks,
        seed: o.seed,
        checkpoint: Some(checkpoint.clone()),
    };
    options.check()?;
    setup.window = window(o.window.as_deref(), &setup)?;
    let problem = Problem::new(&setup)?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory '{}': {e}", dir.display()))?;
    if o.fresh && checkpoint.exists() {
        std::fs::remove_file(&checkpoint).map_err(|e| {
            anyhow::anyhow!("--fresh: cannot remove '{}': {e}", checkpoint.display())
        })?;
    }

    let bar = if o.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        b
    };
    let mut tell = |p: &calibrate::Progress| {
        bar.set_message(format!(
            "{} {}/{} (window {:.1} s): {} runs, misfit {:.4}",
            p.phase,
            p.stage + 1,
            p.stages,
            p.window_s,
            p.evaluations,
            p.misfit
        ));
        bar.tick();
        true
    };
    let c = calibrate::calibrate(&problem, &options, &mut tell)?;
    bar.finish_and_clear();
    // The record against the model at the start and at the answer, over the whole window.
    // Both without a run budget: the search evaluated them so, as points it stood on.
    let run_start = problem
        .run_unbounded(&problem.start, problem.duration())
        .map_err(|e| anyhow::anyhow!("the model at the start values: {e}"))?;
    let run_end = problem
        .run_unbounded(&c.values, problem.duration())
        .map_err(|e| anyhow::anyhow!("the model at the fitted values: {e}"))?;
    let fits_start = problem.channel_fits(&run_start);
    let fits_end = problem.channel_fits(&run_end);
    let channels: Vec<ChannelReport> = problem
        .series
        .iter()
        .zip(fits_start.iter().zip(&fits_end))
        .map(|(s, (a, b))| ChannelReport {
            channel: s.channel.name(),
            weight: s.weight,
            record_std: s.scale,
            rms_start: a.0,
            rms_calibrated: b.0,
        })
        .collect();
    let mut traces: Vec<Trace> = problem
        .series
        .iter()
        .zip(fits_start.iter().zip(&fits_end))
        .map(|(s, (a, b))| Trace {
            name: drillsim::record::own_column(s.channel),
            channel: s.channel.name(),
            t: s.t.clone(),
            record: s.v.clone(),
            start: a.1.clone(),
            calibrated: b.1.clone(),
        })
        .collect();
    // The record's bit speed (a memory tool's), matched or not: the stick-slip it shows.
    let bit = record_channel(&setup, RecordChannel::BitSpeed)?.map(|(t, v)| {
        let model = |r| calibrate::sample_rows(r, Column::BitSpeedRadS, &t);
        Trace {
            name: "bit_speed_rad_s (not matched)".into(),
            channel: RecordChannel::BitSpeed.name(),
            start: model(&run_start),
            calibrated: model(&run_end),
            t,
            record: v,
        }
    });
    let bit_speed = bit.as_ref().map(|b| {
        let record = features::stick_slip(&b.t, &b.record, problem.time_scale.min_slip_s);
        let start = features::stick_slip(&b.t, &b.start, problem.time_scale.min_slip_s);
        let calibrated = features::stick_slip(&b.t, &b.calibrated, problem.time_scale.min_slip_s);
        let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b != 0.0 => Some((a - b) / b),
            _ => None,
        };
        FeatureReport {
            period_error: rel(calibrated.period_s, record.period_s),
            slip_peak_error: rel(calibrated.mean_slip_peak_rad_s, record.mean_slip_peak_rad_s),
            record,
            start,
            calibrated,
        }
    });
    // The user's scenario with the fitted values: every command takes it.
    let mut calibrated: Scenario = c.apply(&scenario)?;
    calibrated.description = format!(
        "{} [calibrated to {}]",
        scenario.description,
        given.display()
    );
    let driven = problem
        .scenario_at(&c.values)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let report = Report {
        scenario: &scenario.name,
        record: given.display().to_string(),
        window_s: setup.window,
        drive_from: drive_from.name(),
        smoothing_s: o.smoothing,
        jobs,
        wall_time_s: began.elapsed().as_secs_f64(),
        calibration: &c,
        channels,
        bit_speed,
    };
    let header = scenario_header(&c, &given, setup.window);
    traces.extend(bit.filter(|_| {
        !problem
            .series
            .iter()
            .any(|s| s.channel == RecordChannel::BitSpeed)
    }));
    let csv = fit_csv(&traces, problem.window.0);
    let (svg, png) = overlay(&traces, problem.window.0)?;
    let files = vec![
        ("calibrated.toml", format!("{header}{}", calibrated.to_toml()).into_bytes()),
        (
            "calibrated-recorded.toml",
            format!(
                "{header}# The calibrated model driven by the record over the window, as fitted.\n{}",
                driven.to_toml()
            )
            .into_bytes(),
        ),
        ("report.json", serde_json::to_vec_pretty(&report)?),
        ("report.md", report_md(&report).into_bytes()),
        ("fit.csv", csv),
        ("overlay.svg", svg.into_bytes()),
        ("overlay.png", png),
    ];
    let written = crate::output::write_files(&dir, files)?;
    if !o.quiet {
        print!("{}", report_md(&report));
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

fn scenario_header(c: &Calibration, record: &std::path::Path, window: (f64, f64)) -> String {
    let mut h = format!(
        "# Calibrated by drillsim calibrate to {} over {}:{} s (misfit {:.4} -> {:.4}).\n",
        record.display(),
        window.0,
        window.1,
        c.misfit_start,
        c.misfit_final
    );
    for f in &c.fields {
        if f.value.is_none() {
            let _ = writeln!(
                h,
                "# {} = {} is the search's end, NOT determined by the record: {}",
                f.field, f.best_fit, f.note
            );
        }
    }
    h
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

fn report_md(r: &Report) -> String {
    let c = r.calibration;
    let mut s = format!(
        "# Calibration of {} to {}\n\nWindow {}:{} s, driven by the record's {}; {} model runs ({} failed) in {:.1} s on {} jobs. Misfit (normalised RMS, 1 = the record's own standard deviation) {:.4} at the start, {:.4} calibrated.\n\n",
        r.scenario,
        r.record,
        r.window_s.0,
        r.window_s.1,
        r.drive_from,
        c.evaluations,
        c.failed_evaluations,
        r.wall_time_s,
        r.jobs,
        c.misfit_start,
        c.misfit_final
    );
    if c.failed_evaluations > 0 {
        let _ = writeln!(
            s,
            "A failed run is one the model could not finish at those values, or one stopped by its budget of {} times the model evaluations the start values make over the same time, where the model crawls (docs/recorded-data.md); the search takes it for a point that fits worse than any it has.\n",
            drillsim::calibrate::RUN_BUDGET
        );
    }
    if c.kept_start {
        let _ = writeln!(
            s,
            "No refinement fitted the whole window better than the start values, so the answer starts from them{}: the refinements began from the global search's best points on the first window, which lie in another basin of the whole. Try more `--starts`, more `--stages` or a narrower `--window`.\n",
            if c.walks > 0 { " and walks on" } else { " (they are kept)" }
        );
    }
    for a in &c.abandoned {
        let at = |values: &[f64]| {
            c.fields
                .iter()
                .zip(values)
                .map(|(f, v)| format!("{} = {v:.4e}", f.field))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            s,
            "A refinement from {} was left at the window to {:.2} s, at {}: it fitted that window at a misfit of {:.4} against the best refinement's {:.4}, more than {} times worse (the doubled window had put it in another basin).\n",
            at(&a.start),
            a.window_s,
            at(&a.values),
            a.misfit,
            a.best_misfit,
            drillsim::calibrate::ABANDON_FACTOR
        );
    }
    if c.walks > 0 {
        let _ = writeln!(
            s,
            "The refinement went on {} time{} from a point that fitted better, found by the valley probe or a Gauss–Newton step on its wide differences (`--walks`).\n",
            c.walks,
            if c.walks == 1 { "" } else { "s" }
        );
    }
    s.push_str("| field | start | fitted | ± 1σ | bounds |\n|---|---|---|---|---|\n");
    for f in &c.fields {
        let value = match f.value {
            Some(v) => format!("{v:.6e}{}", if f.at_bound { " (at a bound)" } else { "" }),
            None => "not determined".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {:.6e} | {} | {} | {:e}:{:e} |",
            f.field,
            f.start,
            value,
            f.std.map_or("—".into(), |v| format!(
                "{v:.2e} ({:.2} %)",
                100.0 * f.relative_std.unwrap_or(f64::NAN)
            )),
            f.lo,
            f.hi
        );
    }
    if !c.unidentified.is_empty() {
        s.push_str("\nNot determined by the matched channels:\n\n");
        for u in &c.unidentified {
            let _ = writeln!(s, "- {u}");
        }
    }
    s.push_str(
        "\n| channel | weight | record σ | RMS start | RMS calibrated |\n|---|---|---|---|---|\n",
    );
    for ch in &r.channels {
        let _ = writeln!(
            s,
            "| {} | {} | {:.4e} | {:.4e} | {:.4e} |",
            ch.channel, ch.weight, ch.record_std, ch.rms_start, ch.rms_calibrated
        );
    }
    if let Some(b) = r.bit_speed.as_ref().filter(|b| b.record.period_s.is_some()) {
        let _ = writeln!(
            s,
            "\nBit speed (the record's downhole channel): stick-slip period {} s recorded, {} s calibrated ({} %); mean slip peak {} rad/s recorded, {} rad/s calibrated ({} %).",
            fmt_opt(b.record.period_s, 2),
            fmt_opt(b.calibrated.period_s, 2),
            fmt_opt(b.period_error.map(|e| 100.0 * e), 1),
            fmt_opt(b.record.mean_slip_peak_rad_s, 1),
            fmt_opt(b.calibrated.mean_slip_peak_rad_s, 1),
            fmt_opt(b.slip_peak_error.map(|e| 100.0 * e), 1),
        );
    }
    s
}

/// A channel at its own times (simulation time): the record, the start model and the
/// calibrated one; what `fit.csv` and the overlay show.
struct Trace {
    name: String,
    channel: &'static str,
    t: Vec<f64>,
    record: Vec<f64>,
    start: Vec<f64>,
    calibrated: Vec<f64>,
}

/// Long form, the channels stacked (they may have different rates): time, channel, record,
/// start, calibrated.
fn fit_csv(traces: &[Trace], t0: f64) -> Vec<u8> {
    let mut s = String::from("time_s,channel,record,start,calibrated\n");
    for tr in traces {
        for i in 0..tr.t.len() {
            let _ = writeln!(
                s,
                "{},{},{},{},{}",
                tr.t[i] + t0,
                tr.channel,
                tr.record[i],
                tr.start[i],
                tr.calibrated[i]
            );
        }
    }
    s.into_bytes()
}

fn overlay(traces: &[Trace], t0: f64) -> anyhow::Result<(String, Vec<u8>)> {
    let curve = |t: &[f64], v: &[f64]| -> Vec<(f64, f64)> {
        t.iter().zip(v).map(|(t, v)| (t + t0, *v)).collect()
    };
    let panels: Vec<TimePanel> = traces
        .iter()
        .map(|tr| TimePanel {
            ylabel: tr.name.clone(),
            curves: vec![
                ("record".into(), curve(&tr.t, &tr.record)),
                ("start".into(), curve(&tr.t, &tr.start)),
                ("calibrated".into(), curve(&tr.t, &tr.calibrated)),
            ],
        })
        .collect();
    plot::time_panels_files("record, start and calibrated model", &panels, &[])
}
