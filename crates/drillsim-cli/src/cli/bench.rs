//! `drillsim bench`: speed figures of the right-hand side and of whole Fig. 10 runs at
//! the two paper segmentings. Performance targets live here, not in timed tests.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{drive_for, Simulation};
use drillsim::solver::HybridSystem;
use std::time::Instant;

/// CPU time this process has used (s), user + system: beside the wall time, because the
/// machines are shared and the wall time shows their load.
fn cpu_seconds() -> f64 {
    #[cfg(unix)]
    {
        // SAFETY: getrusage writes one rusage struct into the zeroed one it is given.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } == 0 {
            let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            return tv(u.ru_utime) + tv(u.ru_stime);
        }
    }
    f64::NAN
}

pub fn run(quick: bool) -> anyhow::Result<()> {
    println!("| preset | states | nonlinear laws | nonzeros per RHS | ns per RHS | Fig. 10 wall (s) | Fig. 10 CPU (s) | steps | RHS evals | real-time factor | stick-slip | bit-bounce | SSI |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for preset in ["paper-text", "paper-frequencies"] {
        let mut s = Scenario::default();
        s.apply_preset(preset)?;
        let model = Drillstring::new(&s)?;
        let init = model.initial_state()?;
        let drive = drive_for(&model, &init)?;
        let x0 = drillsim::sim::start_state(&model, &init, &drive);
        let mut sim = Simulation::new(&model, drive, init.stuck)?;
        let mut dx = vec![0.0; model.n_states()];
        let reps = if quick { 20_000 } else { 200_000 };
        let mut x = x0.clone();
        let t0 = Instant::now();
        for k in 0..reps {
            x[0] = x0[0] * (1.0 + 1e-12 * k as f64);
            sim.rhs(1.0, &x, &mut dx);
            std::hint::black_box(&dx);
        }
        let ns = t0.elapsed().as_secs_f64() * 1e9 / reps as f64;
        let runs = if quick { 1 } else { 3 };
        let mut best: Option<(drillsim::sim::RunResult, f64)> = None;
        for _ in 0..runs {
            let cpu0 = cpu_seconds();
            let r = drillsim::sim::run(&model, |_| {})?;
            let cpu = cpu_seconds() - cpu0;
            if best
                .as_ref()
                .is_none_or(|b| r.solver.wall_s < b.0.solver.wall_s)
            {
                best = Some((r, cpu));
            }
        }
        let (r, cpu) = best.expect("at least one run");
        let (sv, m) = (&r.solver, &r.metrics);
        println!(
            "| {preset} | {} | {} | {} | {ns:.0} | {:.3} | {cpu:.3} | {} | {} | {:.0}× | {} | {} | {:.2} |",
            model.n_states(),
            model.plan().n_nonlinear(),
            model.plan().nnz_per_evaluation(),
            sv.wall_s,
            sv.steps,
            sv.rhs_evals,
            sv.real_time_factor,
            m.stick_slip,
            m.bit_bounce,
            m.ssi
        );
    }
    println!();
    println!("| analysis | segments | states | wall (ms) |");
    println!("|---|---|---|---|");
    for (label, segs) in [
        ("modes", (10, 10)),
        ("modes", (20, 20)),
        ("modes", (200, 200)),
    ] {
        let mut s = Scenario::default();
        s.string.depth_m = 2200.0;
        s.string.pipe.segments = segs.0;
        s.string.collar.segments = segs.1;
        let states = Drillstring::new(&s)?.n_states();
        let t0 = Instant::now();
        let r = drillsim::analysis::modes::modes(&s)?;
        std::hint::black_box(&r);
        println!(
            "| {label} | 1/{}/{} | {states} | {:.1} |",
            segs.0,
            segs.1,
            t0.elapsed().as_secs_f64() * 1e3
        );
    }
    let s = Scenario::default();
    let t0 = Instant::now();
    let r = drillsim::analysis::stability::stability(&s)?;
    std::hint::black_box(&r);
    println!(
        "| stability (Fig. 10 point) | 1/10/10 | {} | {:.1} |",
        Drillstring::new(&s)?.n_states(),
        t0.elapsed().as_secs_f64() * 1e3
    );
    let t0 = Instant::now();
    for k in 0..17 {
        let mut s = Scenario::default();
        s.string.depth_m = 1000.0 + 250.0 * k as f64;
        let p = drillsim::model::Params::new(s)?;
        std::hint::black_box(drillsim::controllers::lqr::design(&p, &Default::default())?);
    }
    println!(
        "| lqr, 17 depths (1000:5000:250) | — | 5 | {:.1} |",
        t0.elapsed().as_secs_f64() * 1e3
    );
    // The observers: the design once, then one update per sample (adaptive: both linear
    // observers, the mode test and the estimator; kalman: the filter and the axial observer).
    println!();
    println!("| observer (1/5/5 model) | design (ms) | one update (µs) |");
    println!("|---|---|---|");
    for (design, label) in [
        (
            drillsim::scenario::ObserverDesign::Adaptive,
            "adaptive: torsional + axial + estimator",
        ),
        (
            drillsim::scenario::ObserverDesign::Kalman,
            "kalman: EKF (26 states) + axial",
        ),
    ] {
        let mut s = Scenario::default();
        s.observer.enabled = true;
        s.observer.design = design;
        let t0 = Instant::now();
        let mut obs = drillsim::observer::Observer::new(&drillsim::model::Params::new(s.clone())?)?;
        let design_ms = t0.elapsed().as_secs_f64() * 1e3;
        let m0 = drillsim::controllers::Measurements {
            current: 258.0,
            voltage: 650.0,
            table_speed: 15.0,
            hook_load: 960e3,
            ..Default::default()
        };
        obs.start(&m0, 43.2, s.rig.derrick_stiffness_n_m);
        let reps = if quick { 20_000 } else { 200_000 };
        let t0 = Instant::now();
        for k in 0..reps {
            let mut m = m0;
            m.t = k as f64 * 0.01;
            m.table_speed = 15.0 + 0.1 * (0.3 * m.t).sin();
            obs.update(&m, 0.0);
            std::hint::black_box(&obs.estimates);
        }
        let update_us = t0.elapsed().as_secs_f64() * 1e6 / reps as f64;
        println!("| {label} | {design_ms:.1} | {update_us:.2} |");
    }
    Ok(())
}
