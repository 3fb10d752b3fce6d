//! The command-line interface: argument parsing and the subcommands, a thin layer over
//! the library.

pub mod bench;

use clap::{Args, Parser, Subcommand};
use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario, PRESETS};
use std::io::IsTerminal;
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

impl ScenarioArgs {
    /// Defaults ← file ← preset ← --set, then validation.
    pub fn resolve(&self) -> anyhow::Result<Scenario> {
        let mut s = match &self.scenario {
            Some(p) => Scenario::from_file(p)?,
            None => Scenario::default(),
        };
        if let Some(p) = &self.preset {
            s.apply_preset(p)?;
        }
        for a in &self.sets {
            s.set(a)?;
        }
        validate(&s)?;
        Ok(s)
    }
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
    /// Print the resolved scenario (after presets and --set) as TOML.
    Show {
        #[command(flatten)]
        scenario: ScenarioArgs,
    },
    /// List the presets.
    Presets,
    /// Measure the right-hand side and whole runs (Fig. 10 at 1/10/10 and 1/20/20).
    Bench {
        /// Fewer repetitions.
        #[arg(long)]
        quick: bool,
    },
}

pub fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scenario,
            out,
            quiet,
        } => run(&scenario, out, quiet),
        Command::Graph { scenario } => {
            let s = scenario.resolve()?;
            let m = Drillstring::new(&s)?;
            print!(
                "{}",
                drillsim::bondgraph::dot::to_dot(
                    &m.graph,
                    &m.plan,
                    &format!("drillsim bond graph: {}", s.name)
                )
            );
            Ok(())
        }
        Command::Modes { scenario, json, out, count } => modes(&scenario, json, out, count),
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
        Command::Bench { quick } => bench::run(quick),
    }
}

fn run(args: &ScenarioArgs, out: Option<PathBuf>, quiet: bool) -> anyhow::Result<()> {
    let s = args.resolve()?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&s.name));
    let model = Drillstring::new(&s)?;
    let show = !quiet && std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let duration = s.simulation.duration_s;
    let result = drillsim::sim::run(&model, |t| {
        if !show {
            return;
        }
        if bar.is_none() && started.elapsed().as_secs_f64() > 1.0 {
            let b = indicatif::ProgressBar::new((duration * 1000.0) as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} simulated {msg} [{bar:40}] {percent}% eta {eta}",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position((t * 1000.0) as u64);
            b.set_message(format!("{t:.1}/{duration:.0} s"));
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let files = drillsim::output::write_run(&dir, &s, &result)?;
    if !quiet {
        let m = &result.metrics;
        let sv = &result.solver;
        println!("scenario {}: {}", s.name, s.description);
        println!(
            "  window {:.0}–{:.0} s: stick-slip {} ({} stick entries, SSI {:.2}), bit-bounce {} ({} lift-offs), bit speed {:.2}…{:.2} rad/s (mean {:.2}), mean ROP {:.1} m/h",
            m.window_start_s, m.window_end_s, yes(m.stick_slip), m.stick_entries, m.ssi, yes(m.bit_bounce), m.lift_offs,
            m.bit_speed_min_rad_s, m.bit_speed_max_rad_s, m.bit_speed_mean_rad_s, m.mean_rop_m_h
        );
        println!(
            "  solver: {} steps, {} RHS evaluations, {} events, {:.3} s wall, {:.0}× real time",
            sv.steps, sv.rhs_evals, sv.events, sv.wall_s, sv.real_time_factor
        );
        for f in files {
            println!("  wrote {}", f.display());
        }
    }
    Ok(())
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

fn modes(args: &ScenarioArgs, json: bool, out: Option<PathBuf>, count: usize) -> anyhow::Result<()> {
    let s = args.resolve()?;
    let started = std::time::Instant::now();
    let r = drillsim::analysis::modes::modes(&s)?;
    let wall = started.elapsed().as_secs_f64();
    if json {
        let v = serde_json::json!({
            "axial_off_bottom": r.axial_off_bottom.omega_rad_s,
            "torsional": r.torsional.omega_rad_s,
            "axial_on_bottom": r.axial_on_bottom.omega_rad_s,
        });
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!("scenario {}: natural frequencies, rad/s (Hz)", s.name);
        println!("{:>4}  {:>18}  {:>18}  {:>18}", "mode", "axial off bottom", "torsional", "axial on bottom");
        let cell = |v: &Vec<f64>, k: usize| v.get(k).map_or(String::new(), |w| format!("{w:.3} ({:.4})", w / std::f64::consts::TAU));
        for k in 0..count {
            println!(
                "{:>4}  {:>18}  {:>18}  {:>18}",
                k + 1,
                cell(&r.axial_off_bottom.omega_rad_s, k),
                cell(&r.torsional.omega_rad_s, k),
                cell(&r.axial_on_bottom.omega_rad_s, k)
            );
        }
        println!("torsional rigid-body mode: {:.2e} rad/s (0 in exact arithmetic); {} nodes; {:.3} s", r.torsional_rigid_body_rad_s, r.node_depth_m.len(), wall);
    }
    if let Some(dir) = out {
        for f in drillsim::output::write_modes(&dir, &s, &r)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}
