//! Z-Torque (drives/z_torque.rs): the top absorbs a torsional wave that a stiff drive
//! reflects, and the drive holds the set point in steady drilling.

use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{column, drive_for, start_state, Simulation};
use drillsim::solver::{integrate, Method, Options};

/// The pipe's node speeds' deviation from an undisturbed run at a node in the pipe's
/// middle, after an upgoing Gaussian pulse is put into the lower pipe at t = 0: returns
/// (the incident pulse's energy, the reflected pulse's energy), ∫ δω² dt over the windows
/// when each passes the node.
fn incident_and_reflected(kind: &str) -> (f64, f64) {
    let mut s = Scenario::default();
    s.set_all(&[
        &format!("drive.kind=\"{kind}\""),
        "string.pipe.segments=200",
        "simulation.duration_s=3",
        "simulation.metrics_window_s=1",
    ])
    .unwrap();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let segs = m.segments();
    let h = m.handles();
    let plan = m.plan();
    let st = |e| plan.state_index(e).unwrap();
    let pipe: Vec<usize> = (0..segs.len())
        .filter(|&k| segs[k].section.name() == "pipe")
        .collect();
    let (top, bottom) = (
        segs[pipe[0]].top_m,
        segs[*pipe.last().unwrap()].top_m + segs[*pipe.last().unwrap()].length_m,
    );
    let length = bottom - top;
    let p = m.params();
    let c = (p.material().shear_modulus_pa / p.material().density_kg_m3).sqrt();
    let z = drillsim::controllers::setup::pipe_impedance(p);
    // The pulse: centred at three quarters down the pipe, σ = 150 m (7.5 segments), 0.2 rad/s.
    let (centre, sigma, amplitude) = (top + 0.75 * length, 150.0, 0.2);
    let g = |depth: f64| amplitude * (-0.5 * ((depth - centre) / sigma).powi(2)).exp();
    let watch = pipe[pipe.len() / 2];
    let watch_depth = segs[watch].top_m;
    let passes_up = (centre - watch_depth) / c;
    let returns = (centre - top + watch_depth - top) / c;

    let run = |pulse: bool| -> Vec<(f64, f64)> {
        let drive = drive_for(&m, &init).unwrap();
        let mut x = start_state(&m, &init, &drive);
        if pulse {
            // An upgoing wave: δω = g, δT = −Z g (d'Alembert, x down).
            for &k in &pipe {
                let node = st(h.torsional_inertia[k]);
                let inertia = x[node] / m.speed(&x, node);
                x[node] += inertia * g(segs[k].top_m);
                let mid = segs[k].top_m + 0.5 * segs[k].length_m;
                x[st(h.torsional_spring[k])] += -z * g(mid) / segs[k].torsional_stiffness_n_m_rad;
            }
        }
        let mut sim = Simulation::new(&m, drive, false).unwrap();
        sim.prime(0.0, &x);
        let scales = m.nominal_scales();
        let opts = Options {
            method: Method::Bs3,
            rtol: 1e-7,
            atol: 1e-9,
            abs_scale: scales,
            h0: 1e-5,
            h_max: 2e-4,
            max_steps: 10_000_000,
            output_interval: 1.0,
            switch_when_stiff: false,
        };
        let node = st(h.torsional_inertia[watch]);
        let (dt, mut t) = (2e-3, 0.0);
        let mut trace = vec![];
        while t < returns + 0.6 {
            integrate(&mut sim, t, &mut x, t + dt, &opts, |_| {}).unwrap();
            t += dt;
            trace.push((t, m.speed(&x, node)));
        }
        trace
    };
    let (base, hit) = (run(false), run(true));
    let energy = |from: f64, to: f64| -> f64 {
        base.iter()
            .zip(&hit)
            .filter(|((t, _), _)| *t >= from && *t <= to)
            .map(|((_, a), (_, b))| (b - a).powi(2) * 2e-3)
            .sum()
    };
    let w = 4.0 * sigma / c;
    (
        energy(passes_up - w, passes_up + w),
        energy(returns - w, returns + w),
    )
}

#[test]
fn z_torque_absorbs_the_wave_a_stiff_drive_reflects() {
    let (inc_stiff, ref_stiff) = incident_and_reflected("conventional");
    let (inc_z, ref_z) = incident_and_reflected("z-torque");
    let ratio = ref_z / ref_stiff;
    eprintln!(
        "reflected/incident energy: stiff {:.3}, z-torque {:.4}; z-torque/stiff {:.4}",
        ref_stiff / inc_stiff,
        ref_z / inc_z,
        ratio
    );
    // The same pulse arrives under both drives (it has not reached the top yet).
    assert!(
        (inc_z / inc_stiff - 1.0).abs() < 0.02,
        "incident {inc_z} vs {inc_stiff}"
    );
    // A stiff top sends the pulse back, less what the mud and the steel's damping take on
    // its path, 1.25 pipe lengths longer than the incident pulse's (0.39 of the energy
    // arrives, measured).
    assert!(
        ref_stiff > 0.3 * inc_stiff,
        "stiff: {ref_stiff} of {inc_stiff}"
    );
    assert!(
        ratio < 0.05,
        "reflected energy under Z-Torque {ref_z:.3e} is {:.1} % of the stiff drive's {ref_stiff:.3e}",
        100.0 * ratio
    );
}

#[test]
fn z_torque_holds_the_set_point_and_starts_steady() {
    let mut s = Scenario::default();
    s.set_all(&[
        "drive.kind=\"z-torque\"",
        "operation.rotary_speed_rad_s=25",
        "simulation.duration_s=30",
        "simulation.metrics_window_s=10",
    ])
    .unwrap();
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    let table = column("table_speed_rad_s");
    let first = &r.rows[1];
    assert!(
        (first[table] - 25.0).abs() < 1e-3,
        "starts off steady: {}",
        first[table]
    );
    assert!(
        (r.metrics.bit_speed_mean_rad_s - 25.0).abs() < 0.25,
        "mean bit speed {}",
        r.metrics.bit_speed_mean_rad_s
    );
}
