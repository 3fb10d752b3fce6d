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
    println!("| preset | states | nonlinear laws | nonzeros per RHS | ns per RHS | Fig. 10 wall (s) | Fig. 10 CPU (s) | method | steps | RHS evals | real-time factor | stick-slip | bit-bounce | SSI |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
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
            "| {preset} | {} | {} | {} | {ns:.0} | {:.3} | {cpu:.3} | {} | {} | {} | {:.0}× | {} | {} | {:.2} |",
            model.n_states(),
            model.plan().n_nonlinear(),
            model.plan().nnz_per_evaluation(),
            sv.wall_s,
            sv.method.split(' ').next().unwrap_or(""),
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
        ("modes", (1000, 1000)),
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
    let mut long = Scenario::default();
    long.string.pipe.segments = 1000;
    long.string.collar.segments = 1000;
    let t0 = Instant::now();
    let r = drillsim::analysis::stability::stability(&long)?;
    std::hint::black_box(&r);
    println!(
        "| stability (Fig. 10 point, sparse path) | 1/1000/1000 | {} | {:.1} |",
        Drillstring::new(&long)?.n_states(),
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
    well_costs(quick)?;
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
        if design == drillsim::scenario::ObserverDesign::Adaptive {
            // The lagged reconstruction (both lines and the smoothers) and the predictor,
            // alone: their part of the update above.
            let law = obs.estimator.fitted_law();
            let t0 = Instant::now();
            for k in 0..reps {
                let mut m = m0;
                m.t = (reps + k) as f64 * 0.01;
                m.table_speed = 15.0 + 0.1 * (0.3 * m.t).sin();
                obs.reconstruction.update(&m, 0.0, 0.01);
                let alpha = obs.reconstruction.incoming(m.t);
                obs.predictor.step(m.t, alpha, 175e3, &law);
                std::hint::black_box(&obs.reconstruction.out);
            }
            let us = t0.elapsed().as_secs_f64() * 1e6 / reps as f64;
            println!("| of which the lagged reconstruction and the predictor | — | {us:.2} |");
        }
    }
    Ok(())
}

/// The well path's costs: Fig. 10 in a deviated well (a J to a 60° tangent, the same
/// segments) against the vertical one, and a 10 000-station survey read from CSV and
/// interpolated at 10 000 depths.
fn well_costs(quick: bool) -> anyhow::Result<()> {
    use drillsim::well::{read_csv, Station, WellPath};
    println!();
    println!("| well path | vertical | deviated | ratio |");
    println!("|---|---|---|---|");
    let vertical = Scenario::default();
    let mut deviated = Scenario::default();
    let st = |md: f64, inc: f64| Station::new(md, inc, 0.0);
    deviated.well.survey = vec![
        st(0.0, 0.0),
        st(1000.0, 0.0),
        st(1600.0, 60.0),
        st(4200.0, 60.0),
    ];
    let reps = if quick { 1 } else { 3 };
    let (mut best, mut per_rhs) = ([f64::MAX; 2], [f64::MAX; 2]);
    for _ in 0..reps {
        for (k, s) in [&vertical, &deviated].into_iter().enumerate() {
            let t = timed_run(s)?;
            best[k] = best[k].min(t.cpu_s);
            per_rhs[k] = per_rhs[k].min(t.cpu_s / t.result.solver.rhs_evals as f64);
        }
    }
    println!(
        "| Fig. 10 run, 1/10/10, CPU s (best of {reps}) | {:.3} | {:.3} | {:.2} |",
        best[0],
        best[1],
        best[1] / best[0]
    );
    println!(
        "| the same, CPU per right-hand side, µs (the run's whole cost over its evaluations) | {:.2} | {:.2} | {:.2} |",
        per_rhs[0] * 1e6,
        per_rhs[1] * 1e6,
        per_rhs[1] / per_rhs[0]
    );
    let dir = std::env::temp_dir().join(format!("drillsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let file = dir.join("survey.csv");
    let mut text = String::from("md_m,inclination_deg,azimuth_deg\n");
    for k in 0..10_000 {
        // A slow build and turn: 0.5 m apart, well inside the dog-leg limit.
        let md = 0.5 * k as f64;
        text.push_str(&format!(
            "{md},{},{}\n",
            90.0 * k as f64 / 10_000.0,
            45.0 * k as f64 / 10_000.0
        ));
    }
    std::fs::write(&file, text)?;
    let t0 = Instant::now();
    let stations = read_csv(&file)?;
    let path = WellPath::new(&stations)?;
    let mut sum = 0.0;
    for k in 0..10_000 {
        sum += path.at(0.4999 * k as f64).position[2];
    }
    std::hint::black_box(sum);
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "| survey of 10 000 stations: read, check, 10 000 interpolations, ms | — | {ms:.1} | — |"
    );
    Ok(())
}

/// One Fig. 10 run of the solver benchmark: the result and its CPU time.
struct Timed {
    result: drillsim::sim::RunResult,
    cpu_s: f64,
}

fn timed_run(s: &Scenario) -> anyhow::Result<Timed> {
    let model = Drillstring::new(s)?;
    let cpu0 = cpu_seconds();
    let result = drillsim::sim::run(&model, |_| {})?;
    Ok(Timed {
        result,
        cpu_s: cpu_seconds() - cpu0,
    })
}

/// Work in right-hand-side equivalents: the evaluations (the Jacobians' included) plus the
/// banded LU's flops over one right-hand side's (two per nonzero the plan reads).
fn work_units(r: &drillsim::sim::RunResult, nnz_per_rhs: usize) -> f64 {
    let sv = &r.solver;
    let (kl, ku) = sv.bandwidth;
    let n = sv.states as f64;
    let factor = 2.0 * n * kl as f64 * (kl + ku) as f64;
    let solve = 2.0 * n * (2 * kl + ku) as f64;
    let rhs = 2.0 * nnz_per_rhs as f64;
    sv.rhs_evals as f64
        + (sv.factorizations as f64 * factor + sv.linear_solves as f64 * solve) / rhs
}

fn with_method(mut s: Scenario, method: &str) -> anyhow::Result<Scenario> {
    s.set(&format!("simulation.method={method}"))?;
    Ok(s)
}

/// `drillsim bench --solvers`: BS3 and ROS34PW2 side by side on Fig. 10 (work, time,
/// metrics against a tight-tolerance reference, the bit-speed trace before the first stick),
/// their cost against the segment count (table, CSV, log–log plot), and Fig. 10 at
/// 1/200/200 with ROS34PW2.
pub fn solvers(quick: bool, out: &std::path::Path) -> anyhow::Result<()> {
    use drillsim::sim::column;
    let base = Scenario::default();
    let nnz = Drillstring::new(&base)?.plan().nnz_per_evaluation();
    let mut reference = with_method(base.clone(), "dopri5")?;
    reference.set("simulation.rtol=1e-9")?;
    reference.set("simulation.atol=1e-9")?;
    eprintln!("reference: dopri5 at rtol = atol = 1e-9 …");
    let reference = timed_run(&reference)?;
    let mut runs = vec![];
    for method in ["bs3", "ros34pw2"] {
        eprintln!("{method} …");
        runs.push((method, timed_run(&with_method(base.clone(), method)?)?));
    }
    let speed = column("bit_speed_rad_s");
    let trace_rms = |r: &drillsim::sim::RunResult| {
        let (mut num, mut den) = (0.0, 0.0);
        for (a, b) in r.rows.iter().zip(&reference.result.rows) {
            if a[0] <= 30.0 {
                num += (a[speed] - b[speed]).powi(2);
                den += b[speed].powi(2);
            }
        }
        (num / den.max(1e-300)).sqrt()
    };
    type Metric = fn(&drillsim::sim::metrics::Metrics) -> f64;
    let metrics: [(&str, Metric); 7] = [
        ("SSI", |m| m.ssi),
        ("stuck fraction", |m| m.stuck_fraction),
        ("bit speed min", |m| m.bit_speed_min_rad_s),
        ("bit speed max", |m| m.bit_speed_max_rad_s),
        ("bit speed mean", |m| m.bit_speed_mean_rad_s),
        ("mean ROP", |m| m.mean_rop_m_h),
        ("off-bottom fraction", |m| m.off_bottom_fraction),
    ];
    println!("Fig. 10 at 1/10/10, default tolerance (rtol = atol = 1e-5), each method's default largest step:");
    println!();
    println!("| method | steps | rejected | RHS evals | Jacobians | LU | solves | band | work (RHS equiv.) | CPU (s) | wall (s) | bit speed 0–30 s, RMS vs reference |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (method, t) in &runs {
        let sv = &t.result.solver;
        println!(
            "| {method} | {} | {} | {} | {} | {} | {} | {}/{} | {:.0} | {:.3} | {:.3} | {:.2e} |",
            sv.steps,
            sv.rejected_steps,
            sv.rhs_evals,
            sv.jacobians,
            sv.factorizations,
            sv.linear_solves,
            sv.bandwidth.0,
            sv.bandwidth.1,
            work_units(&t.result, nnz),
            t.cpu_s,
            sv.wall_s,
            trace_rms(&t.result)
        );
    }
    let (w_bs3, w_ros) = (
        work_units(&runs[0].1.result, nnz),
        work_units(&runs[1].1.result, nnz),
    );
    println!();
    println!(
        "BS3 / ROS34PW2: work {:.2}×, CPU {:.2}×",
        w_bs3 / w_ros,
        runs[0].1.cpu_s / runs[1].1.cpu_s
    );
    println!();
    println!("| metric (80–100 s) | reference | bs3 | ros34pw2 | ros34pw2 vs reference | ros34pw2 vs bs3 |");
    println!("|---|---|---|---|---|---|");
    let rel = |a: f64, b: f64| 100.0 * (a - b) / b.abs().max(1e-300);
    for (name, get) in metrics {
        let (r, b, w) = (
            get(&reference.result.metrics),
            get(&runs[0].1.result.metrics),
            get(&runs[1].1.result.metrics),
        );
        println!(
            "| {name} | {r:.4} | {b:.4} | {w:.4} | {:+.2} % | {:+.2} % |",
            rel(w, r),
            rel(w, b)
        );
    }
    let flags = |m: &drillsim::sim::metrics::Metrics| {
        format!(
            "stick-slip {}, bit-bounce {}, lift-offs {}",
            super::yes(m.stick_slip),
            super::yes(m.bit_bounce),
            m.lift_offs
        )
    };
    println!();
    println!(
        "flags: reference {}; bs3 {}; ros34pw2 {}",
        flags(&reference.result.metrics),
        flags(&runs[0].1.result.metrics),
        flags(&runs[1].1.result.metrics)
    );

    // Cost against the segment count: 0–40 s of Fig. 10 (steady drilling into the first
    // stick-slip cycles), CPU time per simulated second.
    let counts: &[u32] = if quick {
        &[10, 20, 50]
    } else {
        &[10, 20, 50, 100, 200]
    };
    println!();
    println!("Cost against the segment count (Fig. 10, 0–40 s; CPU seconds per simulated second):");
    println!();
    println!("| segments | states | bs3 steps | bs3 CPU/s | ros34pw2 steps | ros34pw2 CPU/s | bs3 / ros34pw2 |");
    println!("|---|---|---|---|---|---|---|");
    let mut csv = String::from(
        "pipe_segments,collar_segments,states,method,steps,rhs_evals,cpu_s_per_simulated_s\n",
    );
    let mut series: Vec<(String, Vec<(f64, f64)>)> =
        vec![("bs3".into(), vec![]), ("ros34pw2".into(), vec![])];
    for &n in counts {
        let mut s = base.clone();
        s.string.pipe.segments = n;
        s.string.collar.segments = n;
        s.simulation.duration_s = 40.0;
        s.simulation.metrics_window_s = 5.0;
        let mut cells = vec![];
        let mut states = 0;
        for (k, method) in ["bs3", "ros34pw2"].into_iter().enumerate() {
            eprintln!("1/{n}/{n} {method} …");
            let t = timed_run(&with_method(s.clone(), method)?)?;
            let per_s = t.cpu_s / t.result.solver.simulated_s;
            states = t.result.solver.states;
            csv.push_str(&format!(
                "{n},{n},{states},{method},{},{},{per_s:.6e}\n",
                t.result.solver.steps, t.result.solver.rhs_evals
            ));
            series[k].1.push(((n as f64).log10(), per_s.log10()));
            cells.push((t.result.solver.steps, per_s));
        }
        println!(
            "| 1/{n}/{n} | {states} | {} | {:.4} | {} | {:.4} | {:.1}× |",
            cells[0].0,
            cells[0].1,
            cells[1].0,
            cells[1].1,
            cells[0].1 / cells[1].1
        );
    }
    let slope = |p: &[(f64, f64)]| {
        let m = p.len() as f64;
        let (sx, sy) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q.0, a.1 + q.1));
        let (mx, my) = (sx / m, sy / m);
        let num: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
        let den: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
        num / den
    };
    println!();
    for (name, p) in &series {
        println!(
            "{name}: log–log slope of cost against segments {:.2} (least squares over {} counts)",
            slope(p),
            p.len()
        );
    }
    let (svg, png) = crate::output::plot::lines_files(
        "Solver cost against segment count (Fig. 10, 0–40 s)",
        "log10(segments per section)",
        "log10(CPU s per simulated s)",
        &series,
    )?;
    let written = crate::output::write_files(
        out,
        [
            ("solver-scaling.csv", csv.into_bytes()),
            ("solver-scaling.svg", svg.into_bytes()),
            ("solver-scaling.png", png),
        ],
    )?;
    // Fig. 10 whole at 1/200/200 with the implicit method.
    if !quick {
        let mut s = with_method(base.clone(), "ros34pw2")?;
        s.string.pipe.segments = 200;
        s.string.collar.segments = 200;
        eprintln!("Fig. 10 at 1/200/200, ros34pw2 …");
        let t = timed_run(&s)?;
        let m = &t.result.metrics;
        println!();
        println!(
            "Fig. 10 at 1/200/200 ({} states), ros34pw2: {} steps, CPU {:.2} s, wall {:.2} s: {:.1}× real time (CPU); {}, SSI {:.3}",
            t.result.solver.states,
            t.result.solver.steps,
            t.cpu_s,
            t.result.solver.wall_s,
            t.result.solver.simulated_s / t.cpu_s,
            flags(m),
            m.ssi
        );
    }
    for p in written {
        eprintln!("  wrote {}", p.display());
    }
    Ok(())
}

/// `drillsim bench --follow`: the live twin's throughput and memory. A 60 s record of the
/// Fig. 10 observer case (the run's own record.csv) is repeated, its times shifted, into
/// the standard input of a `drillsim replay - --follow` child, at the observer's rate
/// (100 Hz: an update per sample) and at 1 kHz (each row held for ten samples); the
/// child's JSON lines are read and counted. Its peak memory comes from the kernel
/// (`wait4`), at a short and at a long stream: flat means the same.
pub fn follow(samples: u64) -> anyhow::Result<()> {
    use std::io::{BufRead, Write};
    let mut s = Scenario::from_toml(
        super::BUILT_IN
            .iter()
            .find(|b| b.0 == "fig10-observer")
            .expect("built in")
            .1,
        "built-in scenario fig10-observer",
    )?;
    s.set("simulation.duration_s=60")?;
    let model = Drillstring::new(&s)?;
    let run = drillsim::sim::run(&model, |_| {})?;
    let text = String::from_utf8(crate::output::record_csv(&run))?;
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let body: Vec<(f64, String)> = lines
        .map(|l| {
            let (t, rest) = l.split_once(',').expect("a row");
            (t.parse().expect("a time"), rest.to_string())
        })
        .collect();
    let span = body.len() as f64 * 0.01;
    let exe = std::env::current_exe()?;
    println!("| record rate | samples | wall (s) | samples per second | updates per second | peak memory (MB) |");
    println!("|---|---|---|---|---|---|");
    let short = (samples / 20).max(10_000);
    for (rate_hz, n) in [(100u32, short), (100, samples), (1000, samples)] {
        let per_row = (rate_hz / 100) as u64;
        let mut child = std::process::Command::new(&exe)
            .args(["replay", "-", "--scenario", "fig10-observer", "--follow"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::inherit())
            .spawn()?;
        let mut stdin = child.stdin.take().expect("piped");
        let stdout = child.stdout.take().expect("piped");
        let header = header.clone();
        let body = body.clone();
        let started = Instant::now();
        let writer = std::thread::spawn(move || -> std::io::Result<()> {
            let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut stdin);
            writeln!(w, "{header}")?;
            let mut k = 0u64;
            let mut rep = 0u64;
            while k < n {
                for (t, rest) in &body {
                    for j in 0..per_row {
                        let at = t + rep as f64 * span + j as f64 * 0.01 / per_row as f64;
                        writeln!(w, "{at},{rest}")?;
                        k += 1;
                        if k >= n {
                            break;
                        }
                    }
                    if k >= n {
                        break;
                    }
                }
                rep += 1;
            }
            w.flush()
        });
        let updates = std::io::BufReader::with_capacity(1 << 16, stdout)
            .lines()
            .count() as u64;
        let written = writer
            .join()
            .map_err(|_| anyhow::anyhow!("the writer thread panicked"))?;
        // The child first: its failure explains a broken pipe on the writer's side.
        let (status, peak_kb) = wait_with_peak(&mut child)?;
        let wall = started.elapsed().as_secs_f64();
        if !status {
            anyhow::bail!("the replay child failed (its message is above)");
        }
        written?;
        println!(
            "| {rate_hz} Hz | {n} | {wall:.2} | {:.0} | {:.0} | {:.1} |",
            n as f64 / wall,
            updates as f64 / wall,
            peak_kb as f64 / 1024.0
        );
    }
    Ok(())
}

/// Waits for the child: whether it succeeded and its peak resident memory (kB).
fn wait_with_peak(child: &mut std::process::Child) -> anyhow::Result<(bool, i64)> {
    #[cfg(unix)]
    {
        let mut status = 0;
        // SAFETY: wait4 writes the status and one rusage struct for the child it waits for.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        let pid = child.id() as libc::pid_t;
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut u) };
        if r == pid {
            return Ok((
                libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
                u.ru_maxrss,
            ));
        }
    }
    Ok((child.wait()?.success(), -1))
}
