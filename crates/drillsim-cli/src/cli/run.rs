//! The simulation commands: run and compare.

use super::{yes, ScenarioArgs};
use drillsim::model::Drillstring;
use std::io::IsTerminal;
use std::path::PathBuf;

pub fn run(args: &ScenarioArgs, out: Option<PathBuf>, quiet: bool) -> anyhow::Result<()> {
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
    let files = crate::output::write_run(&dir, &s, &result)?;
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

/// A scenario argument: a path, or the name of a file in scenarios/.
fn scenario_path(arg: &str) -> PathBuf {
    let p = PathBuf::from(arg);
    if p.exists() || arg.ends_with(".toml") {
        p
    } else {
        PathBuf::from("scenarios").join(format!("{arg}.toml"))
    }
}

pub fn compare(names: &[String], sets: &[String], out: &std::path::Path) -> anyhow::Result<()> {
    let mut runs = vec![];
    let bar = super::progress(names.len(), "scenarios");
    for name in names {
        bar.inc(1);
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
    bar.finish_and_clear();
    println!("| scenario | drive | ω_d (rad/s) | stick-slip | SSI | stuck fraction | bit-bounce | lift-offs | bit speed min / max / mean (rad/s) | mean ROP (m/h) | real-time factor |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (s, r) in &runs {
        let m = &r.metrics;
        println!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {:.2} / {:.2} / {:.2} | {:.1} | {:.0}× |",
            s.name, s.drive.label(), s.operation.rotary_speed_rad_s, yes(m.stick_slip), m.ssi, m.stuck_fraction, yes(m.bit_bounce), m.lift_offs,
            m.bit_speed_min_rad_s, m.bit_speed_max_rad_s, m.bit_speed_mean_rad_s, m.mean_rop_m_h, r.solver.real_time_factor
        );
    }
    for f in crate::output::write_compare(out, &runs)? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
