//! Drives on the full plant: STRS against its closed form and its energy accounting, the LQR
//! switch-on, and the paper's claims for Figs. 11–13 (metrics over the last 20 s).

mod common;

use drillsim::model::laws::external;
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::metrics::Metrics;
use drillsim::sim::{column, RunResult};
use std::path::Path;

/// The validated parameters of a test scenario.
fn params(s: &drillsim::scenario::Scenario) -> drillsim::model::Params {
    drillsim::model::Params::new(s.clone()).expect("a valid scenario")
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(
        &Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .join(format!("scenarios/{name}.toml")),
    )
    .unwrap()
}

fn run(s: &Scenario) -> RunResult {
    drillsim::scenario::validate(s).unwrap();
    drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap()
}

#[test]
fn strs_table_sees_exactly_the_virtual_spring_damper_torque() {
    let s = scenario("fig12");
    let m = Drillstring::new(&s).unwrap();
    let ks_state = m.idx().strs_spring.unwrap();
    let init = m.initial_state().unwrap();
    let mut rng = common::Rng(5);
    let mut ws = m.plan().workspace();
    for _ in 0..20 {
        let mut x = init.x.clone();
        x[ks_state] += 0.5 * rng.next();
        x[m.idx().table_momentum] *= 1.0 + 0.3 * rng.next();
        let mut u = init.u.clone();
        u[external::DRIVE] = 15.0 + rng.next();
        m.plan().evaluate(0.0, &x, &u, &mut ws);
        let table_speed = x[m.idx().table_momentum] / m.top_inertia();
        let closed_form = 1300.0 * x[ks_state] + 700.0 * (u[external::DRIVE] - table_speed);
        let got = m.plan().read(m.probes().drive_torque, &ws);
        assert!(
            (got - closed_form).abs() <= 1e-9 * closed_form.abs().max(1.0),
            "{got} vs {closed_form}"
        );
    }
    // Steady state: the wind-up carries the surface torque plus the table damping.
    m.plan().evaluate(0.0, &init.x, &init.u, &mut ws);
    let surface = m.plan().read(m.probes().surface_torque, &ws);
    let theta0 = init.steady.strs_wind_up_rad;
    assert!((1300.0 * theta0 - (surface + 425.0 * 15.0)).abs() < 1e-6 * surface);
    // Energy: the virtual spring stores, the damper dissipates, the speed source delivers,
    // and the graph balances (power report against the storage rate).
    let scales = m.nominal_scales();
    common::check_power_balance(m.plan(), &init.u, &scales, 17);
    let report = m.plan().power_report(&ws);
    assert!(report
        .sources
        .iter()
        .any(|(n, _)| n == "STRS speed set point"));
    assert!(report
        .dissipated
        .iter()
        .any(|(n, p)| n == "STRS virtual damper" && *p >= 0.0));
}

fn claims(m: &Metrics, stick_slip: bool, bounce: bool, what: &str) {
    assert_eq!(m.stick_slip, stick_slip, "{what}: stick-slip {m:?}");
    assert_eq!(m.bit_bounce, bounce, "{what}: bit-bounce {m:?}");
}

#[test]
fn fig11_lqr_ends_stick_slip_and_bit_bounce() {
    let s = scenario("fig11");
    let r = run(&s);
    claims(&r.metrics, false, false, "Fig. 11");
    // The bit turns forward near ω_d throughout the window, ROP is up on Fig. 10's.
    assert!(
        r.metrics.bit_speed_min_rad_s > 0.5 * 15.0 && r.metrics.bit_speed_max_rad_s < 1.5 * 15.0,
        "{:?}",
        r.metrics
    );
    // Conventional (constant V_ref) until the switch-on at 40 s, the LQR law after it.
    let (tc, vc) = (column("time_s"), column("motor_voltage_v"));
    let before: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x[tc] < 39.99)
        .map(|x| x[vc])
        .collect();
    assert!(before.iter().all(|v| (v - before[0]).abs() < 1e-9));
    let after = r.rows.iter().find(|x| x[tc] > 40.005).unwrap()[vc];
    assert!(
        (after - before[0]).abs() > 1.0,
        "the LQR changes the voltage at switch-on"
    );
    // The slow residual oscillation (the full plant's second torsional mode, docs) decays.
    let mut long = s.clone();
    long.simulation.duration_s = 200.0;
    let r = run(&long);
    claims(&r.metrics, false, false, "Fig. 11, 200 s");
    assert!(
        r.metrics.ssi < 0.1 && (r.metrics.bit_speed_mean_rad_s - 15.0).abs() < 0.3,
        "{:?}",
        r.metrics
    );
}

#[test]
fn fig12_strs_at_15_rad_s_keeps_stick_slip() {
    claims(&run(&scenario("fig12")).metrics, true, true, "Fig. 12");
}

#[test]
fn fig13_strs_at_24_rad_s_has_no_stick_slip() {
    let m = run(&scenario("fig13")).metrics;
    claims(&m, false, false, "Fig. 13");
    assert!(m.ssi < 0.05, "{m:?}");
}

#[test]
fn strs_k_s_window_at_24_rad_s() {
    // SPEC §5: at 4200 m, 24 rad/s, C_s = 700, steady drilling is linearly stable only for
    // K_s ≈ 1100–1400 N m/rad; 1300 is the most stable.
    let growth = |ks: f64| {
        let mut s = scenario("fig13");
        s.set(&format!("drive.stiffness_n_m_rad={ks}")).unwrap();
        drillsim::analysis::stability::stability(&s)
            .unwrap()
            .max_growth_rate
    };
    assert!(growth(800.0) > 0.0 && growth(2000.0) > 0.0);
    for ks in [1100.0, 1200.0, 1300.0, 1400.0] {
        assert!(growth(ks) < 0.0, "K_s = {ks}");
    }
    assert!(growth(1300.0) < growth(1100.0) && growth(1300.0) < growth(1500.0));
}

#[test]
fn soft_speed_gains_follow_the_tuning_rule() {
    let s = Scenario::default();
    let (p, i) = drillsim::sim::soft_speed_gains(&params(&s));
    // P: torsional impedance of the 0.101/0.0848 m pipe, J_p √(G ρ).
    let jp = std::f64::consts::PI / 32.0 * (0.101f64.powi(4) - 0.0848f64.powi(4));
    assert!((p - jp * (80e9f64 * 7800.0).sqrt()).abs() < 1e-9 * p);
    // I: ω_s² J_top with ω_s the reduced model's √(K_t / J): 0.748 rad/s at 4200 m, the
    // frequency of the unstable mode at the Fig. 10 point.
    let r = drillsim::controllers::lqr::reduced_params(&params(&s));
    let ws = (r.stiffness / r.bottom_inertia).sqrt();
    assert!((ws - 0.748).abs() < 0.002, "{ws}");
    assert!((i - ws * ws * r.top_inertia).abs() < 1e-9 * i);
}

#[test]
fn strs_through_the_motor_matches_the_ideal_strs_and_shows_bistability() {
    let mut ideal = scenario("fig12");
    let mut motor = ideal.clone();
    motor.set("drive.kind=\"strs-motor\"").unwrap();
    let (a, b) = (run(&ideal).metrics, run(&motor).metrics);
    claims(&b, true, true, "STRS through the motor at 15 rad/s");
    assert!(
        (a.ssi - b.ssi).abs() < 0.05 * a.ssi,
        "ideal SSI {} vs motor {}",
        a.ssi,
        b.ssi
    );
    ideal.set("operation.rotary_speed_rad_s=24").unwrap();
    motor.set("operation.rotary_speed_rad_s=24").unwrap();
    claims(
        &run(&motor).metrics,
        false,
        false,
        "STRS through the motor at 24 rad/s",
    );
    // SPEC §7: from rest the same drive falls into the stick-slip cycle that coexists with
    // the (linearly stable) steady drilling.
    motor.set("initial.state=\"static\"").unwrap();
    claims(
        &run(&motor).metrics,
        true,
        true,
        "STRS through the motor at 24 rad/s from rest",
    );
}

#[test]
fn sampled_drive_holds_its_command_and_noise_is_seeded() {
    let mut s = scenario("fig11");
    s.simulation.duration_s = 45.0;
    s.simulation.metrics_window_s = 5.0;
    s.set("measurement.drive_rate_hz=10").unwrap();
    let r = run(&s);
    let (tc, vc) = (column("time_s"), column("motor_voltage_v"));
    // Zero-order hold: constant within each 0.1 s sample interval after switch-on (a row at
    // a sample instant still shows the value held before it).
    for w in r.rows.windows(2) {
        let (a, b) = (w[0][tc], w[1][tc]);
        if a > 40.05 && (a * 10.0 - 1e-6).floor() == (b * 10.0 - 1e-6).floor() {
            assert_eq!(
                w[0][vc], w[1][vc],
                "voltage changed inside a sample interval at {a}–{b} s"
            );
        }
    }
    s.set("measurement.bit_speed.noise=0.5").unwrap();
    let m1 = run(&s).metrics;
    let m2 = run(&s).metrics;
    assert_eq!(m1, m2, "the same seed gives the same run");
    let r1 = run(&s);
    s.set("measurement.seed=99").unwrap();
    let r2 = run(&s);
    // Another seed: other noise in the command, by about what the noise is worth (0.5 rad/s
    // on the bit speed through K₅), while the run stays as controlled.
    let dv = r1
        .rows
        .iter()
        .zip(&r2.rows)
        .map(|(a, b)| (a[vc] - b[vc]).abs())
        .fold(0.0, f64::max);
    assert!(
        dv > 0.1,
        "the seed must change the noise in the command: {dv} V"
    );
    assert!(
        (r1.metrics.bit_speed_mean_rad_s - r2.metrics.bit_speed_mean_rad_s).abs()
            < 0.02 * r1.metrics.bit_speed_mean_rad_s,
        "{:?} {:?}",
        r1.metrics,
        r2.metrics
    );
}

#[test]
fn a_slow_downhole_channel_is_held_between_its_samples() {
    // The LQR reading its bit speed through a 2 Hz telemetry channel, from the start.
    let mut s = scenario("fig11");
    s.set("drive.switch_on_s=0").unwrap();
    s.simulation.duration_s = 30.0;
    s.simulation.metrics_window_s = 10.0;
    let live = run(&s).metrics;
    s.set("measurement.bit_speed.sample_rate_hz=2").unwrap();
    s.set("measurement.bit_angle.sample_rate_hz=2").unwrap();
    let held = run(&s);
    assert!(held.rows.iter().all(|r| r.iter().all(|v| v.is_finite())));
    // Held for 0.5 s, the bit speed the LQR sees lags the true one: the run differs from
    // the live one, by a visible amount, and stays controlled.
    assert!(
        (held.metrics.ssi - live.ssi).abs() > 1e-3,
        "the held channel must change the control: SSI {} against {}",
        held.metrics.ssi,
        live.ssi
    );
    assert!(
        (held.metrics.bit_speed_mean_rad_s - live.bit_speed_mean_rad_s).abs()
            < 0.05 * live.bit_speed_mean_rad_s
    );
    assert!(
        held.solver.events >= 2 * 30,
        "one event per channel sample: {}",
        held.solver.events
    );
    // Noise on a continuous channel of a continuous drive has no sample to be drawn at.
    let mut bad = scenario("fig11");
    bad.set("measurement.current.noise=1").unwrap();
    let err = drillsim::scenario::validate(&bad).unwrap_err().to_string();
    assert!(err.contains("measurement.current.sample_rate_hz"), "{err}");
}

#[test]
fn surface_measurements_match_the_graph() {
    use drillsim::solver::HybridSystem;
    // The drive's surface-torque measurement (from the states) equals the kelly bond's effort.
    let s = Scenario::default();
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let out = drillsim::sim::run(&m, |_| {}).unwrap();
    let c = column("surface_torque_n_m");
    assert!(out.rows.iter().all(|r| r[c].is_finite()));
    let mut sim =
        drillsim::sim::Simulation::new(&m, drillsim::sim::drive_for(&m, &init).unwrap(), false)
            .unwrap();
    let mut dx = vec![0.0; m.n_states()];
    let mut x = init.x.clone();
    x[m.idx().table_momentum] *= 1.01;
    sim.rhs(0.0, &x, &mut dx);
    let mut ws = m.plan().workspace();
    m.plan().evaluate(0.0, &x, &init.u, &mut ws);
    let graph = m.plan().read(m.probes().surface_torque, &ws);
    let measured = sim.measurements(0.0, &x).surface_torque;
    assert!(
        (graph - measured).abs() < 1e-9 * graph.abs(),
        "{graph} vs {measured}"
    );
}
