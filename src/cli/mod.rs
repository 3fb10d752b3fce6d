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
    /// range, e.g. `scan drive.stiffness_n_m_rad 200:3000:100 --set drive.kind=strs`.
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
        Command::Modes {
            scenario,
            json,
            out,
            count,
        } => modes(&scenario, json, out, count),
        Command::Lqr {
            scenario,
            depths,
            json,
            out,
        } => lqr(&scenario, depths.as_deref(), json, out),
        Command::Stability {
            scenario,
            omega,
            wob,
            json,
            out,
        } => stability(&scenario, omega, wob, json, out),
        Command::Compare {
            scenarios,
            sets,
            out,
        } => compare(&scenarios, &sets, &out),
        Command::Scan {
            field,
            values,
            scenario,
            simulate,
            json,
        } => scan(&field, &values, &scenario, simulate, json),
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

fn modes(
    args: &ScenarioArgs,
    json: bool,
    out: Option<PathBuf>,
    count: usize,
) -> anyhow::Result<()> {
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
        println!(
            "{:>4}  {:>18}  {:>18}  {:>18}",
            "mode", "axial off bottom", "torsional", "axial on bottom"
        );
        let cell = |v: &Vec<f64>, k: usize| {
            v.get(k).map_or(String::new(), |w| {
                format!("{w:.3} ({:.4})", w / std::f64::consts::TAU)
            })
        };
        for k in 0..count {
            println!(
                "{:>4}  {:>18}  {:>18}  {:>18}",
                k + 1,
                cell(&r.axial_off_bottom.omega_rad_s, k),
                cell(&r.torsional.omega_rad_s, k),
                cell(&r.axial_on_bottom.omega_rad_s, k)
            );
        }
        println!(
            "torsional rigid-body mode: {:.2e} rad/s (0 in exact arithmetic); {} nodes; {:.3} s",
            r.torsional_rigid_body_rad_s,
            r.node_depth_m.len(),
            wall
        );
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

/// Parses `start:stop:step` or `a,b,c` into depths.
pub fn parse_depths(text: &str) -> anyhow::Result<Vec<f64>> {
    let num = |v: &str| -> anyhow::Result<f64> {
        let x: f64 = v
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--depths: '{v}' is not a number"))?;
        anyhow::ensure!(
            x.is_finite() && x > 0.0,
            "--depths: {x} must be a finite depth > 0 m"
        );
        Ok(x)
    };
    let parts: Vec<&str> = text.split(':').collect();
    let depths = match parts.len() {
        1 => text
            .split(',')
            .map(num)
            .collect::<anyhow::Result<Vec<_>>>()?,
        3 => {
            let (a, b, st) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            anyhow::ensure!(
                b >= a,
                "--depths {text}: stop ({b}) must not be below start ({a})"
            );
            let n = ((b - a) / st + 1e-9).floor() as usize + 1;
            anyhow::ensure!(n <= 10_000, "--depths {text}: {n} depths; at most 10000");
            (0..n).map(|i| a + i as f64 * st).collect()
        }
        _ => anyhow::bail!("--depths '{text}': expected start:stop:step or a comma-separated list"),
    };
    anyhow::ensure!(!depths.is_empty(), "--depths: no depth given");
    Ok(depths)
}

fn lqr(
    args: &ScenarioArgs,
    depths: Option<&str>,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    let base = args.resolve()?;
    let depths = match depths {
        Some(t) => parse_depths(t)?,
        None => vec![base.string.depth_m],
    };
    let weights = drillsim::controllers::lqr::Weights::default();
    let mut designs = vec![];
    for d in depths {
        let mut s = base.clone();
        s.string.depth_m = d;
        validate(&s).map_err(|e| anyhow::anyhow!("depth {d} m: {e}"))?;
        designs.push(
            drillsim::controllers::lqr::design(&s, &weights)
                .map_err(|e| anyhow::anyhow!("depth {d} m: {e}"))?,
        );
    }
    if json {
        let list: Vec<_> = designs
            .iter()
            .map(|d| serde_json::json!({"depth_m": d.depth_m, "gains": d.gains, "closed_loop_poles": d.closed_loop_poles}))
            .collect();
        println!("{}", serde_json::to_string(&list)?);
    } else {
        println!(
            "LQR gains (Q = diag(1, 20000, 1, 80000, 950000), r = 950), V_c = V_ref − K (x − x_d)"
        );
        println!(
            "{:>8} {:>10} {:>9} {:>9} {:>9} {:>9} {:>14}",
            "depth m", "K1", "K2", "K3", "K4", "K5", "slowest pole"
        );
        for d in &designs {
            let slow = d
                .closed_loop_poles
                .iter()
                .map(|p| p[0])
                .fold(f64::NEG_INFINITY, f64::max);
            println!(
                "{:>8.0} {:>10.5} {:>9.4} {:>9.4} {:>9.3} {:>9.3} {:>12.4}/s",
                d.depth_m, d.gains[0], d.gains[1], d.gains[2], d.gains[3], d.gains[4], slow
            );
        }
    }
    if let Some(dir) = out {
        for f in drillsim::output::write_lqr(&dir, &base, &designs)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

fn stability(
    args: &ScenarioArgs,
    omega: Option<f64>,
    wob: Option<f64>,
    json: bool,
    out: Option<PathBuf>,
) -> anyhow::Result<()> {
    let mut s = args.resolve()?;
    if let Some(w) = omega {
        s.operation.rotary_speed_rad_s = w;
    }
    if let Some(f) = wob {
        s.operation.wob_n = f;
    }
    validate(&s)?;
    let r = drillsim::analysis::stability::stability(&s)?;
    if json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "steady drilling at ω_d = {} rad/s, WOB = {} N ({} m, {} drive): linearly {}; largest growth rate {:.5} 1/s",
            s.operation.rotary_speed_rad_s,
            s.operation.wob_n,
            s.string.depth_m,
            s.drive.name(),
            if r.stable { "STABLE" } else { "UNSTABLE" },
            r.max_growth_rate
        );
        if s.rock.surface_amplitude_m > 0.0 {
            println!("  (about the profile-averaged state: the rock profile's periodic forcing is not in the linearisation; docs/analysis.md)");
        }
        for u in &r.unstable {
            let e = &u.eigenvalue;
            println!(
                "  unstable mode: λ = {:.5} ± {:.5}i 1/s (ζ = {:.4}, period {:.2} s)",
                e.re,
                e.im,
                e.damping_ratio,
                if e.im > 0.0 {
                    std::f64::consts::TAU / e.im
                } else {
                    f64::INFINITY
                }
            );
            let pick: Vec<String> = r
                .node_depth_m
                .iter()
                .zip(&u.torsional_speed_shape)
                .step_by((r.node_depth_m.len() / 8).max(1))
                .map(|(d, v)| format!("{d:.0} m: {v:.2}"))
                .collect();
            println!(
                "    torsional speed amplitude along the string: {}",
                pick.join(", ")
            );
        }
        println!("  lowest eigenvalues (re, im) 1/s, damping ratio:");
        for e in r.eigenvalues.iter().filter(|e| e.im >= 0.0).take(10) {
            println!(
                "    {:>12.5} {:>12.5}  ζ = {:.4}",
                e.re, e.im, e.damping_ratio
            );
        }
        println!("  {} neutral eigenvalues (|λ| ≤ 1e-9 ‖J‖: the bit angle, table angle and drilled depth integrators, and round-off splits of their zeros)", r.neutral);
    }
    if let Some(dir) = out {
        for f in drillsim::output::write_stability(&dir, &s, &r)? {
            if !json {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

/// A scenario argument: a path, or the name of a file in scenarios/.
fn scenario_path(arg: &str) -> PathBuf {
    let p = PathBuf::from(arg);
    if p.exists() || arg.ends_with(".toml") {
        p
    } else {
        PathBuf::from("scenarios").join(format!("{arg}.toml"))
    }
}

fn compare(names: &[String], sets: &[String], out: &std::path::Path) -> anyhow::Result<()> {
    let mut runs = vec![];
    for name in names {
        let args = ScenarioArgs {
            scenario: Some(scenario_path(name)),
            preset: None,
            sets: sets.to_vec(),
        };
        let s = args.resolve()?;
        let m = Drillstring::new(&s)?;
        let r = drillsim::sim::run(&m, |_| {})?;
        runs.push((s, r));
    }
    println!("| scenario | drive | ω_d (rad/s) | stick-slip | SSI | stuck fraction | bit-bounce | lift-offs | bit speed min / max / mean (rad/s) | mean ROP (m/h) | real-time factor |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (s, r) in &runs {
        let m = &r.metrics;
        println!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {:.2} / {:.2} / {:.2} | {:.1} | {:.0}× |",
            s.name, s.drive.name(), s.operation.rotary_speed_rad_s, yes(m.stick_slip), m.ssi, m.stuck_fraction, yes(m.bit_bounce), m.lift_offs,
            m.bit_speed_min_rad_s, m.bit_speed_max_rad_s, m.bit_speed_mean_rad_s, m.mean_rop_m_h, r.solver.real_time_factor
        );
    }
    for f in drillsim::output::write_compare(out, &runs)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn scan(
    field: &str,
    values: &str,
    args: &ScenarioArgs,
    simulate: bool,
    json: bool,
) -> anyhow::Result<()> {
    let base = args.resolve()?;
    let values = parse_values(values)?;
    let mut rows = vec![];
    for v in values {
        let mut s = base.clone();
        s.set(&format!("{field}={v}"))?;
        validate(&s)?;
        let st = drillsim::analysis::stability::stability(&s)?;
        let sim = if simulate {
            Some(drillsim::sim::run(&Drillstring::new(&s)?, |_| {})?.metrics)
        } else {
            None
        };
        rows.push(serde_json::json!({ "value": v, "linearly_stable": st.stable, "max_growth_rate": st.max_growth_rate, "simulated": sim }));
    }
    if json {
        println!("{}", serde_json::to_string(&rows)?);
        return Ok(());
    }
    println!(
        "{field:>28}  linear stability (growth rate 1/s){}",
        if simulate {
            "   simulated: stick-slip, SSI, bit-bounce"
        } else {
            ""
        }
    );
    for r in &rows {
        let stable = if r["linearly_stable"] == true {
            "stable  "
        } else {
            "UNSTABLE"
        };
        let mut line = format!(
            "{:>28}  {stable} {:+.5}",
            r["value"],
            r["max_growth_rate"].as_f64().unwrap_or(f64::NAN)
        );
        if let Some(m) = r["simulated"].as_object() {
            line += &format!(
                "             {:5} {:.3} {}",
                m["stick_slip"],
                m["ssi"].as_f64().unwrap_or(f64::NAN),
                m["bit_bounce"]
            );
        }
        println!("{line}");
    }
    Ok(())
}

/// start:stop:step or a comma-separated list of numbers.
fn parse_values(text: &str) -> anyhow::Result<Vec<f64>> {
    let num = |v: &str| -> anyhow::Result<f64> {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow::anyhow!("values: '{v}' is not a finite number"))
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.len() {
        1 => text.split(',').map(num).collect(),
        3 => {
            let (a, b, st) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            anyhow::ensure!(
                st > 0.0 && b >= a,
                "values {text}: need start <= stop and step > 0"
            );
            let n = ((b - a) / st + 1e-9).floor() as usize + 1;
            anyhow::ensure!(n <= 10_000, "values {text}: {n} points; at most 10000");
            Ok((0..n).map(|i| a + i as f64 * st).collect())
        }
        _ => anyhow::bail!("values '{text}': expected start:stop:step or a comma-separated list"),
    }
}
