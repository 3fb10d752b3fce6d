//! `drillsim replay`: the observer on a recorded log, into a folder or, following a live
//! stream, as JSON lines on standard output.

use super::ScenarioArgs;
use crate::output::atomic::StreamedFile;
use crate::output::plot::{self, TimePanel};
use drillsim::model::Drillstring;
use drillsim::record::reader::{self, Follow, RecordReader};
use drillsim::record::{Mapping, Records, Sample};
use drillsim::replay::{Replay, Row, Summary, Window, COLUMNS};
use drillsim::sim::Event;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

pub struct ReplayOptions {
    pub record: Option<PathBuf>,
    pub scenario: ScenarioArgs,
    pub maps: Vec<String>,
    pub window: Option<String>,
    pub out: Option<PathBuf>,
    pub follow: bool,
    pub poll_ms: u64,
    pub idle_exit_s: Option<f64>,
    pub quiet: bool,
}

/// `A:B` (either side may be empty: from the start, to the end): `Window::parse`, its
/// message prefixed with the option.
pub(super) fn parse_window(text: &str) -> anyhow::Result<Window> {
    Window::parse(text).map_err(|e| anyhow::anyhow!("--window {text}: {e}"))
}

pub fn replay(o: &ReplayOptions) -> anyhow::Result<()> {
    let s = o.scenario.resolve()?;
    let model = Drillstring::new(&s)?;
    let (record, named_by, maps) = super::record_of(o.record.as_deref(), &o.maps, &s, "RECORD")?;
    let mapping = Mapping::parse(&maps)?;
    let window = o
        .window
        .as_deref()
        .map(parse_window)
        .transpose()?
        .unwrap_or_default();
    if let Some(v) = o.idle_exit_s {
        if !(0.0..1e9).contains(&v) {
            anyhow::bail!("--idle-exit {v}: a number of seconds, 0 or more");
        }
    }
    let stdin = record.as_os_str() == "-";
    let follow = o.follow.then(|| Follow {
        poll: Duration::from_millis(o.poll_ms.max(1)),
        idle_exit: o.idle_exit_s.map(Duration::from_secs_f64),
    });
    if stdin && !o.follow {
        anyhow::bail!(
            "reading standard input (`-`) needs --follow: a live stream is replayed as JSON lines"
        );
    }
    if o.follow && o.out.is_some() {
        anyhow::bail!("--follow writes JSON lines to standard output; --out is for a whole record");
    }
    if stdin {
        let source = std::io::BufReader::with_capacity(1 << 16, std::io::stdin().lock());
        let reader = RecordReader::new("<stdin>".into(), source, &mapping, follow)?;
        return follow_stream(reader, &model, window);
    }
    if !record.is_file() {
        anyhow::bail!(
            "record '{}' ({named_by}): no such file (give a CSV file, or - for standard input with --follow)",
            record.display()
        );
    }
    let reader = if drillsim::record::is_parquet(&record) {
        if o.follow {
            anyhow::bail!("--follow reads a CSV stream; a Parquet file is replayed whole");
        }
        drillsim::record::open_any(&record, &mapping)?
    } else {
        let reader = reader::open(&record, &mapping, follow)?;
        if o.follow {
            return follow_stream(reader, &model, window);
        }
        Records::Csv(reader)
    };
    let dir = o.out.clone().unwrap_or_else(|| {
        let stem = record
            .file_stem()
            .and_then(|n| n.to_str())
            .unwrap_or("record");
        let stem = super::safe_name(stem, "record");
        PathBuf::from("out").join(format!("replay-{stem}"))
    });
    let made = !dir.exists();
    std::fs::create_dir_all(&dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory '{}': {e}", dir.display()))?;
    let guard = made.then(|| crate::output::atomic::FolderGuard::new(&dir));
    let result = replay_into(reader, &model, window, &dir, &record, &s, o.quiet);
    drop(guard);
    if result.is_err() && made {
        let _ = std::fs::remove_dir(&dir);
    }
    result
}

/// Rows kept for the picture: every k-th, k doubling whenever the buffer fills, so a day's
/// record is drawn from at most `PLOT_ROWS` rows.
const PLOT_ROWS: usize = 40_000;

struct Thinned {
    rows: Vec<[f64; 9]>,
    stride: u64,
    seen: u64,
}

impl Thinned {
    fn push(&mut self, r: &Row) {
        let v = &r.values;
        if self.seen.is_multiple_of(self.stride) {
            self.rows
                .push([v[0], v[1], v[8], v[17], v[20], v[23], v[4], v[5], v[21]]);
            if self.rows.len() >= PLOT_ROWS {
                let kept: Vec<[f64; 9]> = self.rows.iter().step_by(2).copied().collect();
                self.rows = kept;
                self.stride *= 2;
            }
        }
        self.seen += 1;
    }
}

fn replay_into(
    mut reader: Records,
    model: &Drillstring,
    window: Window,
    dir: &Path,
    record: &Path,
    s: &drillsim::scenario::Scenario,
    quiet: bool,
) -> anyhow::Result<()> {
    let mapping = reader.mapping().clone();
    let mut replay = Replay::new(model.params(), &mapping, window)?;
    let has_truth = mapping.has(drillsim::record::RecordChannel::BitSpeed);
    let ncol = if has_truth {
        COLUMNS.len()
    } else {
        COLUMNS.len() - 1
    };
    let mut series = StreamedFile::create(&dir.join("timeseries.csv"))?;
    let mut line = String::with_capacity(512);
    line.push_str(&COLUMNS[..ncol].join(","));
    line.push('\n');
    // Events are streamed too: a chattering detector on a day's record makes millions.
    let mut events_file = StreamedFile::create(&dir.join("events.csv"))?;
    let mut event_lines = String::from("time_s,kind,detail\n");
    let mut thinned = Thinned {
        rows: Vec::with_capacity(PLOT_ROWS),
        stride: 1,
        seen: 0,
    };
    let mut write_error: Option<std::io::Error> = None;
    let show = !quiet && std::io::stderr().is_terminal();
    let bar = show.then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_message("replaying");
        b
    });
    let mut sample = Sample::empty(0.0);
    while reader.next_sample(&mut sample)? {
        replay.push(&sample, &mut |row, evs| {
            use std::fmt::Write as _;
            for v in &row.values[..ncol] {
                if v.is_nan() {
                    line.push(',');
                } else {
                    let _ = write!(line, "{v},");
                }
            }
            line.pop();
            line.push('\n');
            if line.len() > 1 << 15 {
                if let Err(e) = series.writer().write_all(line.as_bytes()) {
                    write_error.get_or_insert(e);
                }
                line.clear();
            }
            for e in evs {
                use std::fmt::Write as _;
                let detail = e.detail.replace('"', "\"\"");
                let _ = writeln!(event_lines, "{},{},\"{detail}\"", e.time_s, e.kind);
            }
            if event_lines.len() > 1 << 14 {
                if let Err(e) = events_file.writer().write_all(event_lines.as_bytes()) {
                    write_error.get_or_insert(e);
                }
                event_lines.clear();
            }
            thinned.push(row);
        })?;
        if let Some(b) = &bar {
            if replay.samples.is_multiple_of(65_536) {
                b.set_message(format!(
                    "replaying: {} samples, t = {:.1} s",
                    replay.samples, sample.t
                ));
                b.tick();
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Err(e) = series.writer().write_all(line.as_bytes()) {
        write_error.get_or_insert(e);
    }
    if let Err(e) = events_file.writer().write_all(event_lines.as_bytes()) {
        write_error.get_or_insert(e);
    }
    if let Some(e) = write_error {
        anyhow::bail!(
            "cannot write '{}': {e}",
            dir.join("timeseries.csv").display()
        );
    }
    let summary = replay.finish()?;
    let json = summary_json(record, &mapping, s, &summary);
    let title = format!("replay of {} — {}", record.display(), s.name);
    let (svg, png) = overview(&title, &thinned.rows, has_truth)?;
    let files: Vec<(PathBuf, Vec<u8>)> = vec![
        (dir.join("summary.json"), json),
        (dir.join("overview.svg"), svg.into_bytes()),
        (dir.join("overview.png"), png),
    ];
    let set: Vec<(PathBuf, &[u8])> = files.iter().map(|(p, b)| (p.clone(), &b[..])).collect();
    crate::output::atomic::write_set_with(vec![series, events_file], &set, &[])?;
    if !quiet {
        print_summary(record, &mapping, &summary);
        println!("  wrote {}", dir.join("timeseries.csv").display());
        println!("  wrote {}", dir.join("events.csv").display());
        for (p, _) in &files {
            println!("  wrote {}", p.display());
        }
    }
    Ok(())
}

fn print_summary(record: &Path, mapping: &Mapping, s: &Summary) {
    let e = &s.estimates;
    println!(
        "record {}: {} samples, {:.3}–{:.3} s; observer at {} Hz",
        record.display(),
        s.samples,
        s.start_s,
        s.end_s,
        s.observer_rate_hz
    );
    println!("  mapping: {mapping}");
    println!(
        "  window {:.1}–{:.1} s: stick-slip {} ({} lagged stick phases, stuck {:.1} % of the time), SSI {:.2} (lagged {:.2}), bit speed {:.2}…{:.2} rad/s (mean {:.2}), {} bounce episodes",
        s.window.start_s,
        s.window.end_s,
        super::yes(e.stick_slip),
        e.stick_phases_lagged,
        100.0 * e.stuck_fraction,
        e.ssi,
        e.ssi_lagged,
        e.bit_speed_min_rad_s,
        e.bit_speed_max_rad_s,
        e.bit_speed_mean_rad_s,
        e.bounce_episodes_lagged
    );
    if let Some(sc) = &s.score {
        println!(
            "  against the recorded bit speed: RMS {:.3} rad/s now ({:.1} % of the table speed), {:.3} rad/s at lag ({:.1} %); stick F1 {}",
            sc.bit_speed_rms_rad_s,
            100.0 * sc.bit_speed_rms_over_table_speed,
            sc.bit_speed_lagged_rms_rad_s,
            100.0 * sc.bit_speed_lagged_rms_over_table_speed,
            sc.stick_f1.map_or("–".into(), |f| format!("{f:.3}"))
        );
    }
    if s.restarts > 0 {
        println!(
            "  note: the observer restarted {} times after gaps longer than {} s",
            s.restarts,
            drillsim::replay::MAX_GAP_S
        );
    }
    if e.max_input_age_s > 1.0 {
        println!(
            "  note: an input was {:.2} s old at some update (a gap in the record; see input_age_s)",
            e.max_input_age_s
        );
    }
}

fn summary_json(
    record: &Path,
    mapping: &Mapping,
    s: &drillsim::scenario::Scenario,
    summary: &Summary,
) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct Out<'a> {
        drillsim_version: &'static str,
        record: String,
        mapping: String,
        scenario: &'a drillsim::scenario::Scenario,
        #[serde(flatten)]
        summary: &'a Summary,
    }
    let out = Out {
        drillsim_version: env!("CARGO_PKG_VERSION"),
        record: record.display().to_string(),
        mapping: mapping.to_string(),
        scenario: s,
        summary,
    };
    let mut v = serde_json::to_vec_pretty(&out).expect("serialisable");
    v.push(b'\n');
    v
}

/// The picture: speeds (table, bit now, bit at lag drawn at the time it is of, the record's
/// bit speed), surface torque, hook load; the lagged stick phases shaded.
fn overview(title: &str, rows: &[[f64; 9]], has_truth: bool) -> anyhow::Result<(String, Vec<u8>)> {
    let col = |k: usize, scale: f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r[0], r[k] * scale)).collect()
    };
    let mut speeds = vec![
        ("table speed".to_string(), col(1, 1.0)),
        ("bit speed, real-time estimate".to_string(), col(2, 1.0)),
        (
            "bit speed, lagged estimate (at its time)".to_string(),
            rows.iter().map(|r| (r[0] - r[4], r[3])).collect(),
        ),
    ];
    if has_truth {
        speeds.push(("bit speed, recorded".to_string(), col(5, 1.0)));
    }
    let panels = [
        TimePanel {
            ylabel: "speed (rad/s)".into(),
            curves: speeds,
        },
        TimePanel {
            ylabel: "surface torque (kN m)".into(),
            curves: vec![("surface torque".to_string(), col(6, 1e-3))],
        },
        TimePanel {
            ylabel: "hook load (kN)".into(),
            curves: vec![("hook load".to_string(), col(7, 1e-3))],
        },
    ];
    // Lagged stick phases, at the time of the bit they are about.
    let mut stuck: Vec<(f64, f64)> = vec![];
    let mut since: Option<f64> = None;
    for r in rows {
        let at = r[0] - r[4];
        match (r[8] > 0.5, since) {
            (true, None) => since = Some(at),
            (false, Some(a)) => {
                stuck.push((a, at));
                since = None;
            }
            _ => {}
        }
    }
    if let (Some(a), Some(r)) = (since, rows.last()) {
        stuck.push((a, r[0] - r[4]));
    }
    plot::time_panels_files(title, &panels, &stuck)
}

/// The live twin: one JSON line per update on standard output, flushed as it is made.
fn follow_stream<T: std::io::Read>(
    mut reader: RecordReader<std::io::BufReader<T>>,
    model: &Drillstring,
    window: Window,
) -> anyhow::Result<()> {
    let mapping = reader.mapping().clone();
    let mut replay = Replay::new(model.params(), &mapping, window)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 16, stdout.lock());
    let mut line = String::with_capacity(512);
    let mut sample = Sample::empty(0.0);
    let mut failed: Option<std::io::Error> = None;
    loop {
        let more = reader.next_sample(&mut sample)?;
        if !more {
            break;
        }
        replay.push(&sample, &mut |row, events| {
            json_line(&mut line, row, events);
            if let Err(e) = out.write_all(line.as_bytes()) {
                failed.get_or_insert(e);
            }
        })?;
        if let Some(e) = failed.take() {
            // A closed pipe downstream (`| head`) ends the twin quietly.
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                return Ok(());
            }
            return Err(e.into());
        }
        // Flushed at each sample when nothing more is waiting: at most one sample of
        // latency, without a system call per line on a fast stream.
        if reader.is_idle() {
            if let Err(e) = out.flush() {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    return Ok(());
                }
                return Err(e.into());
            }
        }
    }
    out.flush().or_else(|e| {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Ok(())
        } else {
            Err(e)
        }
    })?;
    // A stream that never gave the observer what it needs is an error, not silence.
    replay.finish()?;
    Ok(())
}

/// One update as a JSON object on one line (NaN as null).
fn json_line(line: &mut String, row: &Row, events: &[Event]) {
    use std::fmt::Write as _;
    line.clear();
    line.push('{');
    let fields = [
        (0, "time_s"),
        (8, "bit_speed_est_rad_s"),
        (10, "tob_est_n_m"),
        (11, "wob_est_n"),
        (17, "bit_speed_lagged_rad_s"),
        (18, "tob_lagged_n_m"),
        (19, "wob_lagged_n"),
        (20, "lag_s"),
        (13, "friction_mu0_est"),
        (14, "friction_alpha_est"),
        (1, "table_speed_rad_s"),
        (4, "surface_torque_n_m"),
        (5, "hook_load_n"),
        (7, "input_age_s"),
    ];
    for (k, name) in fields {
        let v = row.values[k];
        if v.is_finite() {
            let _ = write!(line, "\"{name}\":{v},");
        } else {
            let _ = write!(line, "\"{name}\":null,");
        }
    }
    let e = &row.estimates;
    let _ = write!(
        line,
        "\"stuck_est\":{},\"bouncing_est\":{},\"stuck_lagged\":{},\"bouncing_lagged\":{},\"alarms\":[",
        e.stuck,
        e.bouncing,
        e.lagged.valid && e.lagged.stuck,
        e.lagged.valid && e.lagged.bouncing
    );
    for (i, ev) in events.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        let _ = write!(line, "\"{}\"", ev.kind);
    }
    line.push_str("]}\n");
}
