//! The command-line interface: argument parsing and the subcommands, a thin layer over
//! the library.

mod analysis;
pub mod bench;
mod calibrate;
mod observe;
mod replay;
mod run;
mod sweep;

use clap::{Args, Parser, Subcommand};
use drillsim::model::Drillstring;
use drillsim::scenario::{Scenario, PRESETS};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "drillsim",
    version,
    about = "Drillstring stick-slip and bit-bounce simulator (bond-graph model, top-drive controllers)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// How a scenario is chosen and changed; shared by every subcommand.
#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML). Without it, the built-in default: the paper's Fig. 10 case
    /// (4200 m, 15 rad/s, 175 kN, conventional drive, 100 s), the same as scenarios/fig10.toml.
    pub scenario: Option<PathBuf>,
    /// Apply a named preset after the file: paper-text (segments 1/10/10) or
    /// paper-frequencies (1/20/20).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Override one field after the file and preset, e.g. --set operation.wob_n=150e3
    /// or --set string.pipe.segments=20. Repeatable. Unknown fields are errors.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
}

pub use crate::scenarios::BUILT_IN;

impl ScenarioArgs {
    /// Defaults ← file (or built-in scenario) ← preset ← --set, then validation. A
    /// scenario changed by --set says so in its description (the titles and headers).
    pub fn resolve(&self) -> anyhow::Result<Scenario> {
        let mut s = match &self.scenario {
            Some(p) => match built_in(p) {
                Some((name, text)) => {
                    Scenario::from_toml(text, &format!("built-in scenario {name}"))?
                }
                None => Scenario::from_file(p)?,
            },
            None => Scenario::default(),
        };
        crate::scenarios::change(&mut s, self.preset.as_deref(), &self.sets)?;
        Ok(s)
    }

    /// Where a run writes by default: `out/<name>/`, the name cut to a safe folder name
    /// (no `..`, no `/`, never empty), and with `--set` a suffix from the changes, so a
    /// changed run never overwrites the unchanged one's results.
    pub fn default_out(&self, s: &Scenario) -> PathBuf {
        let mut name = safe_name(&s.name, "scenario");
        if !self.sets.is_empty() || self.preset.is_some() {
            let changes = format!("{:?}{}", self.preset, self.sets.join("\n"));
            let hash = drillsim::sweep::fnv1a(changes.as_bytes());
            name = format!("{name}-changed-{:08x}", hash as u32);
        }
        PathBuf::from("out").join(name)
    }
}

/// The record a command reads, where it was named (`what`, the argument, or
/// `record.file`) and its mapping: the command line's where given, else the scenario's
/// `[record]` (a `--map` replaces the whole `[record] map`).
pub(crate) fn record_of<'a>(
    given: Option<&std::path::Path>,
    maps: &[String],
    s: &drillsim::scenario::Scenario,
    what: &'a str,
) -> anyhow::Result<(PathBuf, &'a str, Vec<String>)> {
    let (file, named_by) = match given {
        Some(p) => (p.to_path_buf(), what),
        None if !s.record.file.is_empty() => (PathBuf::from(&s.record.file), "record.file"),
        None => anyhow::bail!(
            "no record: give {what}, or name one in the scenario's [record] table (file = \"log.csv\")"
        ),
    };
    let maps = if maps.is_empty() {
        s.record.map.clone()
    } else {
        maps.to_vec()
    };
    Ok((file, named_by, maps))
}

/// `text` as a safe folder name: ASCII letters, digits, `-` and `_` only (others become
/// `-`), no leading or trailing `-`, at most 80 characters, `fallback` if nothing is left.
pub fn safe_name(text: &str, fallback: &str) -> String {
    let mut name: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    name = name.trim_matches('-').to_string();
    if name.is_empty() {
        name = fallback.into();
    }
    name.truncate(80);
    name
}

/// The built-in scenario a bare name means, when no such file exists here.
fn built_in(p: &std::path::Path) -> Option<(&'static str, &'static str)> {
    if p.exists() {
        return None;
    }
    let name = p.to_str()?.strip_suffix(".toml").unwrap_or(p.to_str()?);
    let name = name.strip_prefix("scenarios/").unwrap_or(name);
    BUILT_IN.iter().copied().find(|(n, _)| *n == name)
}

#[derive(Subcommand)]
pub enum Command {
    /// Simulate a scenario; writes timeseries.csv, summary.json, overview.png and overview.svg.
    Run {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output directory [default: out/<scenario name>/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress bar and no summary on the terminal.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Print the model's bond graph as Graphviz DOT (draw it with `dot -Tsvg`).
    Graph {
        #[command(flatten)]
        scenario: ScenarioArgs,
    },
    /// Undamped natural frequencies and mode shapes: axial off and on bottom, torsional.
    Modes {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Print {"axial_off_bottom": [...], "torsional": [...], "axial_on_bottom": [...]}
        /// (rad/s, ascending, every mode) instead of the table.
        #[arg(long)]
        json: bool,
        /// Also write mode_shapes.csv, modes.json and mode-shape plots (PNG, SVG) here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Modes shown in the table.
        #[arg(long, default_value_t = 8, value_name = "N")]
        count: usize,
    },
    /// LQR gains of the reduced model (Eqs. 11–20) for one or more depths.
    Lqr {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Depths (m): a range start:stop:step (1000:5000:250) or a list (2200,4200)
        /// [default: the scenario's depth].
        #[arg(long, value_name = "RANGE|LIST")]
        depths: Option<String>,
        /// Print a JSON list, one object per depth:
        /// {"depth_m", "gains": [K1..K5], "closed_loop_poles": [[re, im], ...]}.
        #[arg(long)]
        json: bool,
        /// Also write lqr_gains.csv, lqr_gains.json and the gains-against-depth plot here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Linear stability of steady drilling at (ω_d, WOB): eigenvalues of the full model with
    /// its drive, linearised about steady rotation with the bit sliding on bottom.
    Stability {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Rotary speed ω_d (rad/s) [default: the scenario's operation.rotary_speed_rad_s].
        #[arg(long, value_name = "RAD_S")]
        omega: Option<f64>,
        /// Applied WOB (N) [default: the scenario's operation.wob_n].
        #[arg(long, value_name = "N")]
        wob: Option<f64>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Also write stability.json, eigenvalues.csv and the unstable modes' shapes here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Run several scenarios and write one table of their metrics and one picture of their
    /// bit speeds (e.g. `drillsim compare fig10 fig11 fig12 fig13`).
    Compare {
        /// Scenario files, or names of files in scenarios/ (fig10 = scenarios/fig10.toml).
        #[arg(required = true)]
        scenarios: Vec<String>,
        /// Apply to every scenario, like `run --set`. Repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/compare")]
        out: PathBuf,
    },
    /// Linear stability (and, with --simulate, simulated metrics) while one field sweeps a
    /// range, e.g. `scan drive.stiffness_n_m_rad 200:3000:100 --set drive.kind=strs`: a
    /// one-axis sweep, with the sweep's files in --out.
    Scan {
        /// The field to sweep (a --set path).
        field: String,
        /// Values: start:stop:step or a comma-separated list.
        values: String,
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Also simulate each point and report stick-slip, SSI and bit-bounce.
        #[arg(long)]
        simulate: bool,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Output folder of the one-axis sweep it is (results.csv, .parquet, .jsonl)
        /// [default: out/scan/<field>/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Points computed at once [default: the machine's cores].
        #[arg(long, short, value_name = "N")]
        jobs: Option<usize>,
    },
    /// Threshold rotary speed against WOB (SPEC §8, Figs. 14–16): the lowest ω_d without
    /// stick-slip, per drive. Writes threshold.csv, threshold.json and threshold.png/svg.
    Threshold {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Applied WOB values (N): start:stop:step or a list.
        #[arg(long, value_name = "RANGE|LIST", default_value = "50e3:250e3:25e3")]
        wob: String,
        /// Drives to compare (their default settings), e.g. conventional,strs,lqr; `lqr-observer`
        /// is the LQR fed by the observer (with the scenario's [observer] settings),
        /// `lqr-two-mode` and `lqr-two-mode-observer` the LQR on the two-mode model
        /// [default: the scenario's drive as it is].
        #[arg(long, value_name = "LIST")]
        drives: Option<String>,
        /// The field searched: by default the rotary speed; any scenario field, e.g.
        /// `schedule[0].rotary_speed_rad_s` (the speed a ramp must reach to leave stick-slip)
        /// or `schedule[0].wob_n` (needs --criterion simulated).
        #[arg(
            long,
            value_name = "FIELD",
            default_value = "operation.rotary_speed_rad_s"
        )]
        vary: String,
        /// Range searched, start:stop, in the varied field's unit (rad/s for the speed).
        #[arg(long, alias = "omega", value_name = "LO:HI", default_value = "1:80")]
        range: String,
        /// `linear` (steady drilling linearly stable) or `simulated` (no stick-slip in a run
        /// from the scenario's initial state; slower).
        #[arg(long, default_value = "linear")]
        criterion: String,
        /// Bisection tolerance (rad/s).
        #[arg(long, default_value_t = 0.1)]
        tolerance: f64,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/threshold")]
        out: PathBuf,
    },
    /// Static torque and drag (soft string, Johancsik et al. 1984): hook load and surface
    /// torque against bit depth, rotating on and off bottom, tripping in and out, one curve
    /// per friction factor (the "broomstick" chart), and the tension, torque and contact
    /// force along the string at the scenario's depth. Writes torque_drag.csv,
    /// torque_drag_profile.csv, torque_drag.json and torque_drag.png/svg (docs/analysis.md).
    TorqueDrag {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Friction factors of the chart, comma-separated, each 0–1. Each replaces the
        /// dynamic friction factor of every [[well.hole]] section and of the open hole
        /// (with --cased-friction: of the open hole only). The profiles at the scenario's
        /// depth use the scenario's own factors.
        #[arg(long, value_name = "LIST", default_value = "0.1,0.2,0.3,0.4")]
        friction: String,
        /// The friction factor the cased sections ([[well.hole]]) keep, 0–1, while
        /// --friction varies the open hole [default: --friction's factor everywhere].
        #[arg(long, value_name = "MU")]
        cased_friction: Option<f64>,
        /// Step between bit depths (m), > 0: from the bottom-hole assembly's length (the
        /// first collar section down) to the scenario's depth, which is always included.
        #[arg(long, value_name = "M", default_value_t = 30.0)]
        step_m: f64,
        /// Print the report as JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Output directory [default: out/<scenario name>-torque-drag/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Run a sweep file's cases (grids over any field, zipped axes, Monte Carlo) in
    /// parallel. Writes results.jsonl as cases finish, then results.csv and
    /// results.parquet; rerunning the same command resumes (docs/sweeps.md).
    Sweep {
        /// The sweep file (e.g. sweeps/smoke.toml).
        file: PathBuf,
        /// Cases run at once [default: the machine's cores].
        #[arg(long, short, value_name = "N")]
        jobs: Option<usize>,
        /// Output folder [default: out/sweeps/<sweep name>/, with shard-K-of-N/ for a shard].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run only the K-th of N balanced parts (for a cluster's job array); combine the
        /// parts' folders with `drillsim merge`.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Also write each case's time series (timeseries/case-NNNNNN.csv).
        #[arg(long)]
        timeseries: bool,
        /// Draw the maps the axes allow (a metric over two axes, or against one).
        #[arg(long)]
        plot: bool,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Combine the output folders of a sharded sweep into one result set, identical to the
    /// unsharded sweep's.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder of the merged results.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// With --plot, the maps of the merged results.
        #[arg(long)]
        plot: bool,
        /// The sweep file, for --plot (its axes name the maps).
        #[arg(long, value_name = "FILE")]
        sweep: Option<PathBuf>,
        /// No summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// A driller's console in the browser: serves one page and a JSON API (docs/serve.md)
    /// to set up a scenario, run it live, steer it and download its files. Runs until
    /// interrupted (Ctrl-C).
    Serve {
        /// TCP port (0: any free port; the address is printed).
        #[arg(long, default_value_t = 8080, value_name = "PORT")]
        port: u16,
        /// Address to listen on. Anything but loopback (127.0.0.1, ::1) is reachable from
        /// other machines: the server then warns and every request needs the token it
        /// prints at start-up.
        #[arg(long, default_value = "127.0.0.1", value_name = "ADDR")]
        listen: std::net::IpAddr,
        /// Most simulations running at once; more are answered 503 "busy".
        #[arg(long, default_value_t = 24, value_name = "N")]
        max_runs: usize,
        /// A folder of precomputed sweeps (`drillsim sweep --plot` output folders, or one):
        /// the page shows their maps. Only folders with a results.csv and their PNG files
        /// are served.
        #[arg(long, value_name = "DIR")]
        sweeps: Option<PathBuf>,
    },
    /// The observer on a recorded log: a rig's surface channels (CSV or Parquet) in, the bit's
    /// estimated speed, torque and WOB, stick-slip and bounce out, now and at the wave's lag
    /// (docs/recorded-data.md). Writes timeseries.csv, events.csv, summary.json and
    /// overview.png/svg; with --follow, one JSON line per update on standard output.
    Replay {
        /// The record: a CSV file with a header row, a Parquet file (.parquet), or - for
        /// standard input (--follow, CSV).
        /// A run with an observer writes one (record.csv), read without --map.
        /// [default: the scenario's `[record] file`]
        record: Option<PathBuf>,
        /// The scenario whose string, drive and [observer] the record is replayed through
        /// (a file or a built-in name, e.g. fig10-observer); it must have an observer.
        #[arg(long, value_name = "SCENARIO")]
        scenario: PathBuf,
        /// A preset applied to the scenario.
        #[arg(long, value_name = "NAME")]
        preset: Option<String>,
        /// Override a scenario field, like `run --set`. Repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// Which column is which channel: CHANNEL=COLUMN:UNIT[:FILL], repeatable, e.g.
        /// --map table_speed=TopRPM:rpm --map surface_torque=STOR:kN.m --map hook_load=HKLD:klbf;
        /// time=COLUMN:UNIT names the time column (default: time, TIME, time_s or Time, in
        /// seconds; timestamps are read as such). Channels: table_speed, current, voltage,
        /// surface_torque, hook_load, wob, block_speed, block_position, rop, bit_speed,
        /// bit_angle. FILL is hold (default) or linear. Replaces the scenario's `[record]
        /// map`; without either: drillsim's own record columns (time_s, table_speed_rad_s, …).
        #[arg(long = "map", value_name = "CHANNEL=COLUMN:UNIT")]
        maps: Vec<String>,
        /// Metrics and scores over START:END (s, record time; either may be empty)
        /// [default: the whole record].
        #[arg(long, value_name = "START:END")]
        window: Option<String>,
        /// Output directory [default: out/replay-<record name>/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The live twin: follow a growing file (or standard input) line by line and write
        /// one JSON line per observer update to standard output as it is made.
        #[arg(long)]
        follow: bool,
        /// With --follow: how often a file with no new line is looked at (ms).
        #[arg(long, value_name = "MS", default_value_t = 50)]
        poll_ms: u64,
        /// With --follow: stop after this many seconds without a new line [default: never;
        /// standard input stops when it closes].
        #[arg(long, value_name = "S")]
        idle_exit: Option<f64>,
        /// No progress and no summary on the terminal.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Fit scenario fields to a record: the model, driven by the record's table speed (or
    /// motor voltage), made to reproduce the matched channels over the window
    /// (docs/recorded-data.md). A global search (differential evolution) on the first
    /// window, then Levenberg–Marquardt over windows doubling to the whole one, runs in
    /// parallel; rerunning the same command resumes from checkpoint.json. Writes
    /// calibrated.toml (the scenario with the fitted values), calibrated-recorded.toml,
    /// report.json, report.md, fit.csv and overlay.png/svg.
    Calibrate(calibrate::CalibrateOptions),
    /// Print the resolved scenario (after presets and --set) as TOML.
    Show {
        #[command(flatten)]
        scenario: ScenarioArgs,
    },
    /// List the presets.
    Presets,
    /// The observer's suite: 216 runs per design (depths 2200/3200/4200 m × WOB 100/175/250
    /// kN × 10/15/24/40 rad/s × drives conventional/strs-motor/lqr × noise off/on), in
    /// parallel, scored against the truth. Writes observe.csv, .json, .md (a Markdown table)
    /// and observe.png/svg.
    Observe {
        /// The 48 corner cases per design only (2 depths × 2 WOB × 2 speeds).
        #[arg(long)]
        quick: bool,
        /// Observer designs, side by side: adaptive, kalman, or both (adaptive,kalman).
        #[arg(long, value_name = "LIST", default_value = "adaptive,kalman")]
        design: String,
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "out/observe")]
        out: PathBuf,
    },
    /// Measure the right-hand side and whole runs (Fig. 10 at 1/10/10 and 1/20/20).
    Bench {
        /// Fewer repetitions (with --solvers: segment counts up to 1/50/50, no 1/200/200 run).
        #[arg(long)]
        quick: bool,
        /// Compare the solvers instead: BS3 and ROS34PW2 on Fig. 10 (work, CPU time,
        /// metrics against a tight reference) and their cost against the segment count
        /// (table, solver-scaling.csv and a log–log plot in --out). Takes a few minutes.
        #[arg(long)]
        solvers: bool,
        /// Output directory of --solvers.
        #[arg(long, default_value = "out/bench-solvers")]
        out: std::path::PathBuf,
        /// Measure the live twin instead: `drillsim replay - --follow` fed a Fig. 10
        /// observer record on standard input at 100 Hz and 1 kHz (samples per second, peak
        /// memory at a short and a long stream).
        #[arg(long)]
        follow: bool,
        /// With --follow: samples per stream [default: 10⁶; with --quick 2·10⁵].
        #[arg(long, value_name = "N")]
        samples: Option<u64>,
    },
}

pub fn main() -> anyhow::Result<()> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version go to stdout as clap prints them.
        Err(e) if !e.use_stderr() => e.exit(),
        // A usage error echoes the argument: cut, so a 100 000-character one is not echoed whole.
        Err(e) => {
            let text = e.render().to_string();
            eprint!("{}", shorten(&text));
            std::process::exit(e.exit_code());
        }
    };
    match cli.command {
        Command::Run {
            scenario,
            out,
            quiet,
        } => run::run(&scenario, out, quiet),
        Command::Graph { scenario } => {
            let s = scenario.resolve()?;
            let m = Drillstring::new(&s)?;
            print!(
                "{}",
                drillsim::bondgraph::dot::to_dot(
                    m.graph(),
                    m.plan(),
                    &format!("drillsim bond graph: {}", s.name)
                )
            );
            Ok(())
        }
        Command::Modes {
            scenario,
            json,
            out,
            count,
        } => analysis::modes(&scenario, json, out, count),
        Command::Lqr {
            scenario,
            depths,
            json,
            out,
        } => analysis::lqr(&scenario, depths.as_deref(), json, out),
        Command::Stability {
            scenario,
            omega,
            wob,
            json,
            out,
        } => analysis::stability(&scenario, omega, wob, json, out),
        Command::Compare {
            scenarios,
            sets,
            out,
        } => run::compare(&scenarios, &sets, &out),
        Command::Scan {
            field,
            values,
            scenario,
            simulate,
            json,
            out,
            jobs,
        } => analysis::scan(&field, &values, &scenario, simulate, json, out, jobs),
        Command::Threshold {
            scenario,
            wob,
            drives,
            vary,
            range,
            criterion,
            tolerance,
            json,
            out,
        } => analysis::threshold(
            &scenario,
            &wob,
            drives.as_deref(),
            &vary,
            &range,
            &criterion,
            tolerance,
            json,
            &out,
        ),
        Command::TorqueDrag {
            scenario,
            friction,
            cased_friction,
            step_m,
            json,
            out,
        } => analysis::torque_drag(&scenario, &friction, cased_friction, step_m, json, out),
        Command::Sweep {
            file,
            jobs,
            out,
            shard,
            timeseries,
            plot,
            quiet,
        } => sweep::sweep(&sweep::SweepOptions {
            file,
            jobs,
            out,
            shard,
            timeseries,
            plot,
            quiet,
        }),
        Command::Serve {
            port,
            listen,
            max_runs,
            sweeps,
        } => crate::serve::serve(&crate::serve::Options {
            port,
            listen,
            max_runs,
            sweeps,
        }),
        Command::Replay {
            record,
            scenario,
            preset,
            sets,
            maps,
            window,
            out,
            follow,
            poll_ms,
            idle_exit,
            quiet,
        } => replay::replay(&replay::ReplayOptions {
            record,
            scenario: ScenarioArgs {
                scenario: Some(scenario),
                preset,
                sets,
            },
            maps,
            window,
            out,
            follow,
            poll_ms,
            idle_exit_s: idle_exit,
            quiet,
        }),
        Command::Calibrate(o) => calibrate::calibrate(&o),
        Command::Merge {
            dirs,
            out,
            plot,
            sweep: file,
            quiet,
        } => {
            sweep::merge(&dirs, &out, quiet)?;
            if plot {
                let Some(file) = file else {
                    anyhow::bail!("merge --plot needs --sweep FILE (its axes name the maps)");
                };
                let l = drillsim::sweep::Prepared::load(&file)?;
                let rows = sweep::read_rows(&out)?;
                for p in crate::output::maps::draw(&l, &rows, &out)? {
                    if !quiet {
                        eprintln!("wrote {}", p.display());
                    }
                }
            }
            Ok(())
        }
        Command::Show { scenario } => {
            print!("{}", scenario.resolve()?.to_toml());
            Ok(())
        }
        Command::Presets => {
            for (name, what, _) in PRESETS {
                println!("{name:20} {what}");
            }
            Ok(())
        }
        Command::Bench {
            quick,
            follow: true,
            samples,
            ..
        } => bench::follow(samples.unwrap_or(if quick { 200_000 } else { 1_000_000 })),
        Command::Bench {
            quick,
            solvers: true,
            out,
            ..
        } => bench::solvers(quick, &out),
        Command::Bench { quick, .. } => bench::run(quick),
        Command::Observe { quick, design, out } => observe::observe(quick, &design, &out),
    }
}

/// A message with every overlong word (a path or an argument of more than
/// [`LONGEST_WORD`] characters) cut to its start and its length.
pub fn shorten(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(8192));
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        let n = word.chars().count();
        if n > LONGEST_WORD {
            out.extend(word.chars().take(100));
            out.push_str(&format!("… ({n} characters)"));
        } else {
            out.push_str(word);
        }
        word.clear();
    };
    for c in message.chars() {
        if c.is_whitespace() {
            flush(&mut word, &mut out);
            out.push(c);
        } else {
            word.push(c);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// Longest word of a message printed whole (see [`shorten`]).
pub const LONGEST_WORD: usize = 200;

pub(crate) fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// A progress bar over `len` items on a terminal; hidden when stderr is not one.
/// Runs `f` on every item, spread over the cores, with a progress bar; results in order.
pub(crate) fn parallel<T: Sync, R: Send>(
    items: &[T],
    what: &str,
    f: impl Fn(&T) -> anyhow::Result<R> + Sync,
) -> Vec<anyhow::Result<R>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len())
        .max(1);
    let bar = progress(items.len(), what);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<anyhow::Result<R>>>> = (0..items.len())
        .map(|_| std::sync::Mutex::new(None))
        .collect();
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                *results[i].lock().expect("no poisoned lock") = Some(r);
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .expect("no poisoned lock")
                .expect("every item ran")
        })
        .collect()
}

/// Runs `f` on every item on `jobs` threads, each taking the next item when it is free (so
/// a slow case does not hold up the others).
pub(crate) fn for_each_parallel<T: Sync>(items: &[T], jobs: usize, f: impl Fn(&T) + Sync) {
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|sc| {
        for _ in 0..jobs.min(items.len()).max(1) {
            sc.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                f(item);
            });
        }
    });
}

pub(crate) fn progress(len: usize, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} {pos}/{len} [{bar:40}] eta {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b
}
