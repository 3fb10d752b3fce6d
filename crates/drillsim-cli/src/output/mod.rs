//! Results on disk: the time series (CSV), the summary (JSON), the overview plots (PNG,
//! SVG) and a sweep's maps ([`maps`]). Each command's files are written as one set
//! ([`atomic`]): a failed or interrupted run leaves the previous set or none, never a
//! half-written file.

pub mod atomic;
pub mod maps;
pub mod plot;

pub use atomic::write_atomic;

use drillsim::scenario::Scenario;
use drillsim::sim::{RunResult, COLUMNS};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Creates `dir` and writes each (name, bytes) into it as one set ([`atomic::write_set`]);
/// returns the paths.
pub fn write_files<N: AsRef<str>>(
    dir: &Path,
    files: impl IntoIterator<Item = (N, Vec<u8>)>,
) -> anyhow::Result<Vec<PathBuf>> {
    write_files_replacing(dir, files, &[])
}

/// [`write_files`], also removing the files named in `stale` (those of an older set that this
/// one does not have, so that the folder never holds a mix of two runs).
pub fn write_files_replacing<N: AsRef<str>>(
    dir: &Path,
    files: impl IntoIterator<Item = (N, Vec<u8>)>,
    stale: &[&str],
) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory '{}': {e}", dir.display()))?;
    let files: Vec<(PathBuf, Vec<u8>)> = files
        .into_iter()
        .map(|(n, b)| (dir.join(n.as_ref()), b))
        .collect();
    let set: Vec<(PathBuf, &[u8])> = files.iter().map(|(p, b)| (p.clone(), &b[..])).collect();
    let stale: Vec<PathBuf> = stale
        .iter()
        .map(|n| dir.join(n))
        .filter(|p| !files.iter().any(|(q, _)| q == p))
        .collect();
    atomic::write_set(&set, &stale)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// The time series as CSV text, one header row with units in the names.
pub fn timeseries_csv(result: &RunResult) -> Vec<u8> {
    // The observer's columns only when it ran.
    let ncol = if result.observer.is_some() {
        COLUMNS.len()
    } else {
        drillsim::sim::NCOL_WITHOUT_OBSERVER
    };
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(&COLUMNS[..ncol]).expect("in-memory write");
    let mut rec = Vec::with_capacity(ncol);
    for row in &result.rows {
        rec.clear();
        // Shortest text that reads back to the same number.
        rec.extend(row[..ncol].iter().map(|v| format!("{v}")));
        w.write_record(&rec).expect("in-memory write");
    }
    w.into_inner().expect("in-memory write")
}

/// The events as CSV: time, kind, detail.
pub fn events_csv(result: &RunResult) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(["time_s", "kind", "detail"])
        .expect("in-memory write");
    for e in &result.events {
        w.write_record([
            format!("{}", e.time_s),
            e.kind.to_string(),
            e.detail.clone(),
        ])
        .expect("in-memory write");
    }
    w.into_inner().expect("in-memory write")
}

#[derive(Serialize)]
struct Summary<'a> {
    drillsim_version: &'static str,
    scenario: &'a Scenario,
    derived: Derived,
    metrics: &'a drillsim::sim::metrics::Metrics,
    operation: OperationSummary<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    observer: Option<&'a drillsim::sim::observer_score::ObserverScore>,
    solver: &'a drillsim::sim::SolverReport,
}

/// What the operation did: counts of events by kind, the autodriller's law as run.
#[derive(Serialize)]
struct OperationSummary<'a> {
    events: std::collections::BTreeMap<&'static str, usize>,
    autodriller: &'a drillsim::operations::AutodrillerLaw,
}

#[derive(Serialize)]
struct Derived {
    pipe_length_m: f64,
    segments: usize,
    steady_drilling: drillsim::model::SteadyDrilling,
}

pub fn summary_json(scenario: &Scenario, result: &RunResult) -> Vec<u8> {
    let s = Summary {
        drillsim_version: env!("CARGO_PKG_VERSION"),
        scenario,
        derived: Derived {
            pipe_length_m: scenario.string.pipe_length_m(),
            segments: scenario
                .string
                .sections(&scenario.material)
                .iter()
                .map(|g| g.segments as usize)
                .sum(),
            steady_drilling: result.steady,
        },
        metrics: &result.metrics,
        operation: OperationSummary {
            events: result.events.iter().fold(Default::default(), |mut m, e| {
                *m.entry(e.kind.name()).or_insert(0) += 1;
                m
            }),
            autodriller: &result.autodriller,
        },
        observer: result.observer.as_ref(),
        solver: &result.solver,
    };
    let mut v = serde_json::to_vec_pretty(&s).expect("summary serialises");
    v.push(b'\n');
    v
}

/// Writes timeseries.csv, events.csv, summary.json, overview.png and overview.svg into `dir`.
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    result: &RunResult,
) -> anyhow::Result<Vec<PathBuf>> {
    // Render everything first, then move the files into place.
    write_files_replacing(dir, run_files(scenario, result)?, &["record.csv"])
}

/// A run's files, rendered: timeseries.csv, events.csv, summary.json, overview.svg,
/// overview.png and, with an observer, record.csv.
pub fn run_files(
    scenario: &Scenario,
    result: &RunResult,
) -> anyhow::Result<Vec<(&'static str, Vec<u8>)>> {
    let csv = timeseries_csv(result);
    let json = summary_json(scenario, result);
    let title = format!("{} — {}", scenario.name, scenario.description);
    let marks: Vec<plot::Mark> = result
        .events
        .iter()
        .filter(|e| {
            use drillsim::sim::EventKind as K;
            matches!(e.kind, K::Schedule | K::Layer | K::Drive | K::Stall)
        })
        .map(|e| plot::Mark {
            time_s: e.time_s,
            label: match e.kind {
                drillsim::sim::EventKind::Schedule => e.detail.clone(),
                _ => format!("{}: {}", e.kind, e.detail),
            },
        })
        .collect();
    let rows = &result.rows;
    let span = (
        rows.first().map_or(0.0, |r| r[0]),
        rows.last().map_or(0.0, |r| r[0]),
    );
    // About 3 pixels of the picture's time axis.
    let gap = 3e-3 * (span.1 - span.0);
    let first = |col: &str| rows.first().map_or(0.0, |r| r[drillsim::sim::column(col)]);
    let stuck = plot::intervals(
        &result.events,
        drillsim::sim::EventKind::Stick,
        drillsim::sim::EventKind::Slip,
        first("stuck") > 0.5,
        span,
        gap,
    );
    let off_bottom = plot::intervals(
        &result.events,
        drillsim::sim::EventKind::LiftOff,
        drillsim::sim::EventKind::TouchDown,
        first("wob_n") <= 0.0,
        span,
        gap,
    );
    let (svg, png) = plot::overview_files(&plot::Overview {
        rows,
        title: &title,
        marks: &marks,
        observer: result.observer.is_some(),
        window: (result.metrics.window_start_s, result.metrics.window_end_s),
        stuck: &stuck,
        off_bottom: &off_bottom,
    })?;
    let mut files = vec![
        ("timeseries.csv", csv),
        ("events.csv", events_csv(result)),
        ("summary.json", json),
        ("overview.svg", svg.into_bytes()),
        ("overview.png", png),
    ];
    if !result.observer_inputs.is_empty() {
        files.push(("record.csv", record_csv(result)));
    }
    Ok(files)
}

/// What the observer read at each update, as a rig's record: the surface channels
/// sampled, noisy and delayed as the observer saw them, the block's speed, and the true bit
/// speed (a memory tool's). `drillsim replay record.csv --scenario S --own` replays it.
pub fn record_csv(result: &RunResult) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(vec![]);
    let mut header = vec!["time_s".to_string()];
    header.extend(
        drillsim::sim::RECORD_CHANNELS
            .iter()
            .map(|&c| drillsim::record::own_column(c)),
    );
    w.write_record(&header).expect("in-memory write");
    let mut rec = Vec::with_capacity(header.len());
    for i in &result.observer_inputs {
        rec.clear();
        rec.push(format!("{}", i.t));
        rec.extend(i.values.iter().map(|v| format!("{v}")));
        w.write_record(&rec).expect("in-memory write");
    }
    w.into_inner().expect("in-memory write")
}

/// Writes the mode report: modes.json, mode_shapes.csv and one PNG/SVG figure per chain.
pub fn write_modes(
    dir: &Path,
    scenario: &Scenario,
    r: &drillsim::analysis::modes::ModeReport,
) -> anyhow::Result<Vec<PathBuf>> {
    let chains = [
        (
            "axial_off_bottom",
            "axial, bit off bottom",
            "axial displacement (normalised)",
            &r.axial_off_bottom,
        ),
        (
            "torsional",
            "torsional, top inertia free",
            "rotation (normalised)",
            &r.torsional,
        ),
        (
            "axial_on_bottom",
            "axial, bit on the rock",
            "axial displacement (normalised)",
            &r.axial_on_bottom,
        ),
    ];
    let mut w = csv::Writer::from_writer(vec![]);
    let mut header = vec!["node_depth_m".to_string()];
    for (key, _, _, c) in &chains {
        for k in 0..c.omega_rad_s.len() {
            header.push(format!("{key}_{}", k + 1));
        }
    }
    w.write_record(&header)?;
    for (i, d) in r.node_depth_m.iter().enumerate() {
        let mut rec = vec![format!("{d}")];
        for (_, _, _, c) in &chains {
            rec.extend(c.shapes.iter().map(|s| format!("{}", s[i])));
        }
        w.write_record(&rec)?;
    }
    let mut files: Vec<(String, Vec<u8>)> = vec![
        (
            "mode_shapes.csv".into(),
            w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
        ),
        ("modes.json".into(), {
            let mut v = serde_json::to_vec_pretty(
                &serde_json::json!({ "scenario": scenario, "modes": r }),
            )?;
            v.push(b'\n');
            v
        }),
    ];
    for (key, what, xlabel, c) in &chains {
        let title = format!("{} — {what}", scenario.name);
        let (svg, png) =
            plot::mode_shapes_files(&title, &r.node_depth_m, &c.omega_rad_s, &c.shapes, xlabel)?;
        files.push((format!("{key}.svg"), svg.into_bytes()));
        files.push((format!("{key}.png"), png));
    }
    write_files(dir, files)
}

/// Writes lqr_gains.csv, lqr_gains.json and the gains-against-depth plot (PNG, SVG).
pub fn write_lqr(
    dir: &Path,
    scenario: &Scenario,
    designs: &[drillsim::controllers::lqr::Design],
) -> anyhow::Result<Vec<PathBuf>> {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record([
        "depth_m",
        "k1_v_per_a",
        "k2_v_per_rad",
        "k3_v_s_per_rad",
        "k4_v_per_rad",
        "k5_v_s_per_rad",
        "slowest_pole_re_1_s",
    ])?;
    for d in designs {
        let slow = d
            .closed_loop_poles
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max);
        let mut rec = vec![format!("{}", d.depth_m)];
        rec.extend(d.gains.iter().map(|g| format!("{g}")));
        rec.push(format!("{slow}"));
        w.write_record(&rec)?;
    }
    let depth: Vec<f64> = designs.iter().map(|d| d.depth_m).collect();
    let gains: Vec<[f64; 5]> = designs.iter().map(|d| d.gains).collect();
    let (svg, png) = plot::gains_files(
        &format!("{} — LQR gains against depth (Fig. 7)", scenario.name),
        &depth,
        &gains,
    )?;
    let mut json = serde_json::to_vec_pretty(designs)?;
    json.push(b'\n');
    let files = [
        (
            "lqr_gains.csv",
            w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
        ),
        ("lqr_gains.json", json),
        ("lqr_gains.svg", svg.into_bytes()),
        ("lqr_gains.png", png),
    ];
    write_files(dir, files)
}

/// Writes stability.json, eigenvalues.csv and, if any, the unstable modes' shapes (PNG, SVG).
pub fn write_stability(
    dir: &Path,
    scenario: &Scenario,
    r: &drillsim::analysis::stability::StabilityReport,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(["re_1_s", "im_rad_s", "damping_ratio"])?;
    for e in &r.eigenvalues {
        w.write_record([
            format!("{}", e.re),
            format!("{}", e.im),
            format!("{}", e.damping_ratio),
        ])?;
    }
    let mut json =
        serde_json::to_vec_pretty(&serde_json::json!({ "scenario": scenario, "stability": r }))?;
    json.push(b'\n');
    let mut files: Vec<(String, Vec<u8>)> = vec![
        (
            "eigenvalues.csv".into(),
            w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
        ),
        ("stability.json".into(), json),
    ];
    if !r.unstable.is_empty() {
        let omega: Vec<f64> = r.unstable.iter().map(|u| u.eigenvalue.im).collect();
        let shapes: Vec<Vec<f64>> = r
            .unstable
            .iter()
            .map(|u| u.torsional_speed_shape.clone())
            .collect();
        let title = format!(
            "{} — unstable modes at {} rad/s, {} N (torsional speed amplitude)",
            scenario.name, r.rotary_speed_rad_s, r.wob_n
        );
        let (svg, png) = plot::mode_shapes_files(
            &title,
            &r.node_depth_m,
            &omega,
            &shapes,
            "speed amplitude (normalised)",
        )?;
        files.push(("unstable_modes.svg".into(), svg.into_bytes()));
        files.push(("unstable_modes.png".into(), png));
    }
    // A stable point has no mode picture: an older run's must not stay beside its report.
    write_files_replacing(dir, files, &["unstable_modes.svg", "unstable_modes.png"])
}

/// Writes compare.csv and compare.json (one row of metrics per run) and compare.png/svg
/// (their bit speeds).
pub fn write_compare(dir: &Path, runs: &[(Scenario, RunResult)]) -> anyhow::Result<Vec<PathBuf>> {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record([
        "scenario",
        "drive",
        "rotary_speed_rad_s",
        "stick_slip",
        "ssi",
        "stuck_fraction",
        "bit_bounce",
        "lift_offs",
        "bit_speed_min_rad_s",
        "bit_speed_max_rad_s",
        "bit_speed_mean_rad_s",
        "mean_rop_m_h",
        "real_time_factor",
    ])?;
    let mut json = vec![];
    for (s, r) in runs {
        let m = &r.metrics;
        w.write_record([
            s.name.clone(),
            s.drive.label().into(),
            format!("{}", s.operation.rotary_speed_rad_s),
            format!("{}", m.stick_slip),
            format!("{}", m.ssi),
            format!("{}", m.stuck_fraction),
            format!("{}", m.bit_bounce),
            format!("{}", m.lift_offs),
            format!("{}", m.bit_speed_min_rad_s),
            format!("{}", m.bit_speed_max_rad_s),
            format!("{}", m.bit_speed_mean_rad_s),
            format!("{}", m.mean_rop_m_h),
            format!("{}", r.solver.real_time_factor),
        ])?;
        json.push(serde_json::json!({ "scenario": s.name, "drive": s.drive.label(), "metrics": m, "solver": r.solver }));
    }
    let plots: Vec<(String, Vec<[f64; drillsim::sim::NCOL]>)> = runs
        .iter()
        .map(|(s, r)| (format!("{} — {}", s.name, s.description), r.rows.clone()))
        .collect();
    let (svg, png) = plot::compare_files(&plots)?;
    let mut j = serde_json::to_vec_pretty(&json)?;
    j.push(b'\n');
    write_files(
        dir,
        [
            (
                "compare.csv",
                w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
            ),
            ("compare.json", j),
            ("compare.svg", svg.into_bytes()),
            ("compare.png", png),
        ],
    )
}
