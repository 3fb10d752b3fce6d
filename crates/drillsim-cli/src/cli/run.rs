//! The simulation commands: run and compare.

use super::{yes, ScenarioArgs};
use drillsim::model::Drillstring;
use std::io::IsTerminal;
use std::path::PathBuf;

pub fn run(args: &ScenarioArgs, out: Option<PathBuf>, quiet: bool) -> anyhow::Result<()> {
    let s = args.resolve()?;
    let dir = out.unwrap_or_else(|| args.default_out(&s));
    let model = Drillstring::new(&s)?;
    // The output folder is checked before the run, not after it; one made here and left
    // empty by a failed run is removed again.
    let made = !dir.exists();
    std::fs::create_dir_all(&dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory '{}': {e}", dir.display()))?;
    // A signal during the run removes the folder this run made (output::atomic).
    let guard = made.then(|| crate::output::atomic::FolderGuard::new(&dir));
    let result = run_into(&s, &model, &dir, quiet);
    drop(guard);
    if result.is_err() && made {
        let _ = std::fs::remove_dir(&dir);
    }
    result
}

fn run_into(
    s: &drillsim::scenario::Scenario,
    model: &Drillstring,
    dir: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<()> {
    let show = !quiet && std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let duration = s.simulation.duration_s;
    let result = drillsim::sim::run(model, |t| {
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
    let files = crate::output::write_run(dir, s, &result)?;
    if !quiet {
        let m = &result.metrics;
        let sv = &result.solver;
        println!("scenario {}: {}", s.name, s.description);
        let rpm = |w: f64| w / drillsim::scenario::RPM;
        // A laboratory rig's WOB is hundreds of newtons.
        let w = s.operation.wob_n;
        let wob = if w < 1e4 {
            format!("{w:.0} N")
        } else {
            format!("{:.0} kN", w * 1e-3)
        };
        println!(
            "  ω_d {:.2} rad/s ({:.0} rpm), WOB {wob}{}",
            s.operation.rotary_speed_rad_s,
            rpm(s.operation.rotary_speed_rad_s),
            if s.operation.wob_record.is_some() {
                " at the start, then the record's (operation.wob_record)"
            } else {
                ""
            }
        );
        // The stuck fraction is the converged measure of stick-slip; the count of stick
        // entries is not (docs/solver.md).
        println!(
            "  window {:.0}–{:.0} s: stick-slip {} (stuck {:.1} % of the time, SSI {:.2}), bit-bounce {} (off bottom {:.2} %), bit speed {:.2}…{:.2} rad/s (mean {:.2} rad/s, {:.0} rpm), mean ROP {:.1} m/h",
            m.window_start_s, m.window_end_s, yes(m.stick_slip), 100.0 * m.stuck_fraction, m.ssi, yes(m.bit_bounce),
            100.0 * m.off_bottom_fraction,
            m.bit_speed_min_rad_s, m.bit_speed_max_rad_s, m.bit_speed_mean_rad_s, rpm(m.bit_speed_mean_rad_s), m.mean_rop_m_h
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

/// A scenario argument: a path, the name of a file in scenarios/, or a built-in name.
fn scenario_path(arg: &str) -> PathBuf {
    let p = PathBuf::from(arg);
    let in_dir = PathBuf::from("scenarios").join(format!("{arg}.toml"));
    if p.exists() || arg.ends_with(".toml") || !in_dir.exists() {
        p
    } else {
        in_dir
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
