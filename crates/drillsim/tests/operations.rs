//! Drilling operations: schedules, the hook, layers, drive limits, the autodriller, and the
//! paper's open-loop mitigations as runs (docs/operations.md).

use drillsim::bitlaws::BitLaw;
use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario};
use drillsim::sim::{column, RunResult};

fn scenario(text: &str) -> Scenario {
    let s = Scenario::from_toml(text, "test").unwrap();
    validate(&s).unwrap();
    s
}

fn file(name: &str) -> Scenario {
    let path = format!(
        "{}/scenarios/{name}.toml",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../..")
    );
    let s = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    validate(&s).unwrap();
    s
}

use drillsim::error_chain;

/// The validated parameters of a test scenario.
fn params(s: &drillsim::scenario::Scenario) -> drillsim::model::Params {
    drillsim::model::Params::new(s.clone()).expect("a valid scenario")
}

fn run(s: &Scenario) -> RunResult {
    drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap()
}

fn invalid(text: &str) -> String {
    let s = Scenario::from_toml(text, "test").unwrap();
    validate(&s).unwrap_err().to_string()
}

/// The row at time t (rows are every output interval).
fn row_at(r: &RunResult, t: f64) -> &[f64] {
    r.rows
        .iter()
        .find(|row| (row[0] - t).abs() < 1e-9)
        .unwrap_or_else(|| panic!("no row at {t}"))
}

#[test]
fn a_ramp_reaches_its_value_at_its_end_time_exactly() {
    let s = scenario(
        "[simulation]\nduration_s = 4.0\nmetrics_window_s = 2.0\n\
         [[schedule]]\nat_s = 1.0\nramp_s = 2.0\nrotary_speed_rad_s = 20.0\nwob_n = 150e3\n",
    );
    let r = run(&s);
    // The end of the ramp is a located event, at 3 s to round-off.
    let end = r.events.iter().find(|e| e.kind == "ramp-end").unwrap();
    assert!((end.time_s - 3.0).abs() < 1e-12, "{end:?}");
    let start = r.events.iter().find(|e| e.kind == "schedule").unwrap();
    assert!((start.time_s - 1.0).abs() < 1e-12, "{start:?}");
    let set = column("rotary_speed_set_rad_s");
    assert_eq!(row_at(&r, 0.5)[set], 15.0);
    assert!((row_at(&r, 2.0)[set] - 17.5).abs() < 1e-12);
    assert_eq!(row_at(&r, 3.0)[set], 20.0);
    assert_eq!(row_at(&r, 3.5)[set], 20.0);
    // The hook, moved by the WOB set point, ends where the static WOB is 150 kN: 25 kN
    // less than before, over the static stiffness from hook to rock.
    let m = Drillstring::new(&s).unwrap();
    let target = -25e3 / m.hook_stiffness();
    let hook_rel = |row: &[f64]| row[column("hook_position_m")] - row[column("drilled_depth_m")];
    assert!(hook_rel(row_at(&r, 0.5)).abs() < 1e-12);
    for t in [3.0, 3.5, 4.0] {
        let h = hook_rel(row_at(&r, t));
        assert!((h - target).abs() < 1e-9 * target.abs(), "{h} vs {target}");
    }
    // The table follows its new set point (the conventional drive is a stiff speed source).
    let table = row_at(&r, 4.0)[column("table_speed_rad_s")];
    assert!((table - 20.0).abs() < 0.3, "{table}");
}

#[test]
fn the_static_wob_follows_the_hook() {
    // Static equilibrium: lowering the hook by Δh raises the WOB by k_s Δh, k_s the series
    // stiffness of derrick, string and contact. Checked on the simulator: from rest, a WOB
    // step to 100 kN settles (axial modes damped) to that WOB.
    let s = scenario(
        "[initial]\nstate = \"static\"\nramp_s = 0.0\n[operation]\nrotary_speed_rad_s = 0.001\n\
         [simulation]\nduration_s = 30.0\n\
         [[schedule]]\nat_s = 1.0\nramp_s = 5.0\nwob_n = 100e3\n",
    );
    let r = run(&s);
    let wob = column("wob_n");
    let tail: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x[0] > 25.0)
        .map(|x| x[wob])
        .collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!((mean - 100e3).abs() < 0.01 * 100e3, "mean WOB {mean}");
    // And the indicator (off-bottom hook load − hook load) reads the same WOB.
    let ind: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x[0] > 25.0)
        .map(|x| x[column("indicated_wob_n")])
        .collect();
    let ind = ind.iter().sum::<f64>() / ind.len() as f64;
    assert!(
        (ind - mean).abs() < 0.01 * mean,
        "indicated {ind} vs {mean}"
    );
}

#[test]
fn a_layer_at_a_depth_switches_the_law_once_at_the_located_time() {
    let s = scenario(
        "[operation]\nrotary_speed_rad_s = 50.0\n[simulation]\nduration_s = 20.0\n\
         [[rock.layer]]\nname = \"hard\"\ntop_m = 4200.1\nfriction_mu0 = 0.09\n",
    );
    let r = run(&s);
    let layers: Vec<_> = r.events.iter().filter(|e| e.kind == "layer").collect();
    assert_eq!(layers.len(), 1, "{layers:?}");
    let t = layers[0].time_s;
    // The drilled depth at the event, from the rows either side, is the layer's 0.1 m.
    let d = column("drilled_depth_m");
    let k = r.rows.iter().position(|x| x[0] > t).unwrap();
    let (a, b) = (&r.rows[k - 1], &r.rows[k]);
    let depth = a[d] + (b[d] - a[d]) * (t - a[0]) / (b[0] - a[0]);
    assert!((depth - 0.1).abs() < 1e-6, "depth {depth} at {t}");
    let l = column("layer");
    assert!(a[l] == 0.0 && b[l] == 1.0);
    assert_eq!(
        r.rows.iter().filter(|x| x[l] == 1.0).count(),
        r.rows.len() - k
    );
    // After the switch the friction torque is the new layer's law at the row's WOB and speed.
    let m = Drillstring::new(&s).unwrap();
    let br = *m.layers()[1].bit_rock.yigit_christoforou().unwrap();
    for row in r.rows[k + 10..].iter().step_by(97).take(20) {
        let (wob, w) = (row[column("wob_n")], row[column("bit_speed_rad_s")]);
        let band = br.band(wob);
        if row[column("stuck")] > 0.0 || wob <= 0.0 || w.abs() < band {
            continue;
        }
        let want = wob * br.radius * br.mu(w);
        let got = row[column("tob_friction_n_m")];
        assert!((got - want).abs() <= 1e-9 * want.abs(), "{got} vs {want}");
        let old = *m.layers()[0].bit_rock.yigit_christoforou().unwrap();
        assert!((got / (wob * old.radius * old.mu(w)) - 1.5).abs() < 1e-9);
    }
}

#[test]
fn schedule_and_layer_mistakes_are_errors_naming_the_entry() {
    let e = invalid("[[schedule]]\nat_s = -1.0\nrotary_speed_rad_s = 20.0\n");
    assert!(
        e.contains("schedule[0].at_s") && e.contains("before the start"),
        "{e}"
    );
    let e = invalid(
        "[[schedule]]\nat_s = 20.0\nrotary_speed_rad_s = 20.0\n\
         [[schedule]]\nat_s = 10.0\nrotary_speed_rad_s = 25.0\n",
    );
    assert!(
        e.contains("schedule[1].at_s") && e.contains("order of time"),
        "{e}"
    );
    let e = invalid(
        "[[schedule]]\nat_s = 10.0\nramp_s = 10.0\nrotary_speed_rad_s = 20.0\n\
         [[schedule]]\nat_s = 15.0\nrotary_speed_rad_s = 25.0\n",
    );
    assert!(
        e.contains("schedule[1].at_s") && e.contains("schedule[0]"),
        "{e}"
    );
    let e = invalid("[[schedule]]\nat_s = 10.0\n");
    assert!(
        e.contains("schedule[0]") && e.contains("changes nothing"),
        "{e}"
    );
    let e = invalid("[[schedule]]\nat_s = 10.0\nrotary_speed_rad_s = -3.0\n");
    assert!(e.contains("schedule[0].rotary_speed_rad_s"), "{e}");
    let e = invalid("[[schedule]]\nat_s = 10.0\ndrive = { kind = \"strs\" }\n");
    assert!(e.contains("schedule[0].drive.kind"), "{e}");
    let e = invalid("[[rock.layer]]\ntop_m = 4100.0\nfriction_mu0 = 0.08\n");
    assert!(
        e.contains("rock.layer[0].top_m") && e.contains("start depth"),
        "{e}"
    );
    let e = invalid(
        "[[rock.layer]]\ntop_m = 4201.0\nfriction_mu0 = 0.08\n\
         [[rock.layer]]\ntop_m = 4200.5\nfriction_mu0 = 0.09\n",
    );
    assert!(
        e.contains("rock.layer[1].top_m") && e.contains("in order"),
        "{e}"
    );
    let e = invalid("[[rock.layer]]\ntop_m = 4201.0\nfriction_mu1 = 0.08\n");
    assert!(
        e.contains("rock.layer[0].friction_mu1") && e.contains("unknown"),
        "{e}"
    );
    let e = invalid("[[rock.layer]]\ntop_m = 4201.0\nfriction_mu0 = -0.08\n");
    assert!(e.contains("rock.layer[0].friction_mu0"), "{e}");
    let e = invalid("[drive]\nkind = \"strs\"\n[motor]\ncurrent_limit_a = 500.0\n");
    assert!(
        e.contains("motor.current_limit_a") && e.contains("strs-motor"),
        "{e}"
    );
}

#[test]
fn a_limit_below_the_steady_load_is_an_error_naming_the_set_point() {
    // 258 A carry steady drilling at 15 rad/s and 175 kN; 300 A do, but not at 250 kN.
    let s = scenario(
        "[motor]\ncurrent_limit_a = 300.0\n\
         [[schedule]]\nat_s = 10.0\nwob_n = 250e3\n",
    );
    let err = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap_err();
    let text = error_chain(&err);
    assert!(
        text.contains("motor.current_limit_a") && text.contains("schedule[0]"),
        "{text}"
    );
    let s = scenario("[motor]\ncurrent_limit_a = 200.0\n");
    let err = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap_err();
    let text = error_chain(&err);
    assert!(
        text.contains("operation") && text.contains("258."),
        "{text}"
    );
    let s = scenario("[motor]\nvoltage_limit_v = 600.0\n");
    assert!(drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).is_err());
}

#[test]
fn energy_balance_holds_across_set_point_changes() {
    use drillsim::solver::HybridSystem;
    // A stable operating point (50 rad/s: no sticking, bit on bottom) with a rotary speed
    // ramp and a WOB ramp (the hook moving) in the interval: the stored energy's change
    // equals the work of every source less the dissipation, both integrated by the same
    // classical Runge–Kutta steps (the work as one more state), with the ramps' ends on
    // step boundaries.
    let s = scenario(
        "[operation]\nrotary_speed_rad_s = 50.0\n\
         [[schedule]]\nat_s = 0.2\nramp_s = 0.3\nrotary_speed_rad_s = 52.0\nwob_n = 165e3\n",
    );
    let m = Drillstring::new(&s).unwrap();
    let init = m.initial_state().unwrap();
    let drive = drillsim::sim::drive_for(&m, &init).unwrap();
    let mut x = drillsim::sim::start_state(&m, &init, &drive);
    let mut sim = drillsim::sim::Simulation::new(&m, drive, init.stuck).unwrap();
    let n = x.len();
    let h = 2e-5;
    let steps = 40_000; // 0.8 s
    let e0 = m.plan().stored_energy(&x);
    let mut work = 0.0;
    let f = |sim: &mut drillsim::sim::Simulation, t: f64, x: &[f64], dx: &mut [f64]| {
        sim.rhs(t, x, dx);
        sim.power(t, x).net()
    };
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tmp = vec![0.0; n];
    let mut scale = 0.0;
    for i in 0..steps {
        let t = i as f64 * h;
        if (t - 0.2).abs() < 0.5 * h || (t - 0.5).abs() < 0.5 * h {
            sim.apply_schedule(t, &mut x);
        }
        let p1 = f(&mut sim, t, &x, &mut k1);
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * h * k1[j];
        }
        let p2 = f(&mut sim, t + 0.5 * h, &tmp, &mut k2);
        for j in 0..n {
            tmp[j] = x[j] + 0.5 * h * k2[j];
        }
        let p3 = f(&mut sim, t + 0.5 * h, &tmp, &mut k3);
        for j in 0..n {
            tmp[j] = x[j] + h * k3[j];
        }
        let p4 = f(&mut sim, t + h, &tmp, &mut k4);
        for j in 0..n {
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        work += h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4);
        let r = sim.power(t, &x);
        scale += h * r.sources.iter().map(|p| p.1.abs()).sum::<f64>();
        assert!(
            sim.stuck() == init.stuck,
            "the bit must not stick in this test"
        );
    }
    let de = m.plan().stored_energy(&x) - e0;
    assert!(scale > 1e5, "the sources did work: {scale} J");
    assert!(
        (de - work).abs() < 1e-6 * scale,
        "ΔE {de} J vs net work {work} J (gross {scale} J)"
    );
}

#[test]
fn a_torque_limit_stall_stops_and_restarts_the_table_without_wind_up() {
    // Soft-speed (a PI: its reference angle integrates) at 15 rad/s with a 400 A limit
    // (17.3 kN m at the table; steady drilling needs 258 A). From 10 s the rock cuts twice as
    // hard (ξ = 2): the stuck bit needs about 24 kN m to break free, more than the limit, and
    // the table stalls. At 40 s the driller picks up to 60 kN: the bit breaks free and the
    // table restarts.
    let s = file("stall");
    let r = run(&s);
    let kinds: Vec<&str> = r
        .events
        .iter()
        .map(|e| e.kind.name())
        .filter(|k| matches!(*k, "stall" | "restart"))
        .collect();
    assert_eq!(kinds, ["stall", "restart"], "{:?}", r.events);
    let stall = r.events.iter().find(|e| e.kind == "stall").unwrap().time_s;
    let restart = r
        .events
        .iter()
        .find(|e| e.kind == "restart")
        .unwrap()
        .time_s;
    assert!(
        stall > 10.0 && stall < 40.0 && restart > 40.0,
        "{stall} {restart}"
    );
    // The integrator holds what the limit can carry: T_lim / K_i, not ω_d × the stall time.
    let (p, i) = drillsim::sim::soft_speed_gains(&params(&s));
    let t_lim = 400.0 * s.motor.gear_ratio * s.motor.torque_constant_n_m_a;
    let held = (t_lim + p * 15.0) / i;
    let w = column("drive_wind_up_rad");
    let max = r
        .rows
        .iter()
        .map(|x| x[w])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(max < held, "wind-up {max} rad vs the limit's {held} rad");
    let at = |t: f64| row_at(&r, (t * 100.0).round() / 100.0)[w];
    assert!(
        (at(restart - 1.0) - at(stall + 1.0)).abs() < 0.01,
        "the wind-up grew while stalled"
    );
    // The current stays within the limit and the table turns at its set point again.
    let c = column("motor_current_a");
    assert!(r.rows.iter().all(|x| x[c].abs() <= 400.0 * (1.0 + 1e-6)));
    let table = r
        .rows
        .iter()
        .filter(|x| x[0] > 55.0)
        .map(|x| x[column("table_speed_rad_s")]);
    let mean = table.clone().sum::<f64>() / table.count() as f64;
    assert!((mean - 15.0).abs() < 1.5, "table speed {mean}");
}

#[test]
fn the_stand_runs_from_rest_and_the_autodriller_holds_the_wob() {
    let s = file("stand");
    assert!(s.schedule.is_empty(), "no manual step");
    let r = run(&s);
    let kinds = |k: &str| r.events.iter().filter(|e| e.kind == k).count();
    assert!(kinds("touch-down") >= 1, "the bit tags bottom");
    assert_eq!(kinds("layer"), 1);
    assert_eq!(kinds("stall"), 0);
    // Steady part (100–150 s): the WOB, as 1 s means, within ±5 % of the set point; and the
    // indicator the autodriller reads within ±1 %.
    let (wob, ind) = (column("wob_n"), column("indicated_wob_n"));
    for k in 100..150 {
        let sec: Vec<&[f64; drillsim::sim::NCOL]> = r
            .rows
            .iter()
            .filter(|x| x[0] >= k as f64 && x[0] < k as f64 + 1.0)
            .collect();
        let mean = |c: usize| sec.iter().map(|x| x[c]).sum::<f64>() / sec.len() as f64;
        assert!(
            (mean(wob) / 175e3 - 1.0).abs() < 0.05,
            "WOB {} at {k} s",
            mean(wob)
        );
        assert!(
            (mean(ind) / 175e3 - 1.0).abs() < 0.01,
            "indicated {} at {k} s",
            mean(ind)
        );
    }
    assert!(
        !r.metrics.stick_slip && !r.metrics.bit_bounce,
        "{:?}",
        r.metrics
    );
    assert!(r.metrics.mean_rop_m_h > 10.0);
}

/// Stick entries before `t`.
fn sticks_before(r: &RunResult, t: f64) -> usize {
    r.events
        .iter()
        .filter(|e| e.kind == "stick" && e.time_s < t)
        .count()
}

#[test]
fn raising_the_rotary_speed_ends_stick_slip() {
    let s = file("mitigate-rpm");
    let r = run(&s);
    assert!(sticks_before(&r, 50.0) > 0);
    assert!(!r.metrics.stick_slip, "{:?}", r.metrics);
    // Below the threshold that `drillsim threshold --vary schedule[0].rotary_speed_rad_s`
    // finds for leaving the cycle (71.3 rad/s, docs/operations.md), stick-slip stays.
    let mut low = s.clone();
    low.set("schedule[0].rotary_speed_rad_s=60").unwrap();
    assert!(run(&low).metrics.stick_slip);
}

#[test]
fn lowering_the_wob_through_the_hook_ends_stick_slip() {
    let s = file("mitigate-wob");
    let r = run(&s);
    assert!(sticks_before(&r, 50.0) > 0);
    assert!(!r.metrics.stick_slip, "{:?}", r.metrics);
    // The hook rose by the WOB change over k_s.
    let m = Drillstring::new(&s).unwrap();
    let end = r.rows.last().unwrap();
    let rel = end[column("hook_position_m")] - end[column("drilled_depth_m")];
    let want = -(175e3 - 35e3) / m.hook_stiffness();
    assert!((rel - want).abs() < 1e-9 * want.abs(), "{rel} vs {want}");
    // Above the escape threshold (44 kN, docs/operations.md) stick-slip stays.
    let mut high = s.clone();
    high.set("schedule[0].wob_n=60e3").unwrap();
    assert!(run(&high).metrics.stick_slip);
}

#[test]
fn a_scheduled_drive_switch_is_the_lqr_switch_on() {
    // Fig. 11 through the schedule: conventional, then the LQR from 40 s.
    let by_schedule = scenario("[[schedule]]\nat_s = 40.0\ndrive = { kind = \"lqr\" }\n");
    let r = run(&by_schedule);
    let fig11 = run(&file("fig11"));
    assert!(r
        .events
        .iter()
        .any(|e| e.kind == "drive" && e.detail == "lqr on"));
    assert!(
        !r.metrics.stick_slip && !r.metrics.bit_bounce,
        "{:?}",
        r.metrics
    );
    assert!(
        (r.metrics.ssi - fig11.metrics.ssi).abs() < 0.05,
        "{} vs {}",
        r.metrics.ssi,
        fig11.metrics.ssi
    );
    // The switch acts as the LQR's own switch-on: the same voltage right after it.
    let v = column("motor_voltage_v");
    let (a, b) = (row_at(&r, 40.01)[v], row_at(&fig11, 40.01)[v]);
    assert!((a - b).abs() < 0.01 * b.abs(), "{a} vs {b}");
    // Bumpless into a motor-torque law: switching to soft-speed near steady drilling (10 s)
    // leaves the voltage where it was.
    let r = run(&scenario(
        "[simulation]\nduration_s = 12.0\nmetrics_window_s = 2.0\n[[schedule]]\nat_s = 10.0\ndrive = { kind = \"soft-speed\" }\n",
    ));
    let (a, b) = (row_at(&r, 9.99)[v], row_at(&r, 10.01)[v]);
    assert!((a - b).abs() < 0.01 * a.abs(), "{a} → {b}");
}

#[test]
fn every_integrating_drive_stops_its_reference_while_limited() {
    use drillsim::controllers::{DriveInput, Limits, Measurements};
    // At the steady point, a measured current at the limit: the drives that integrate slow
    // their reference angle by back-calculation; without a limit it moves at ω_set.
    for kind in ["strs-motor", "soft-speed", "lqr"] {
        let s = scenario(&format!(
            "[drive]\nkind = \"{kind}\"\n[motor]\ncurrent_limit_a = 300.0\n"
        ));
        let m = Drillstring::new(&s).unwrap();
        let init = m.initial_state().unwrap();
        let drive = drillsim::sim::drive_for(&m, &init).unwrap();
        let meas = Measurements {
            current: 300.0,
            table_speed: 14.0,
            table_angle: 0.0,
            ..Default::default()
        };
        // A reference well ahead of the table asks for far more torque than the limit.
        let inp = DriveInput {
            omega_set: 15.0,
            reference_angle: 20.0,
            ..Default::default()
        };
        let limited = drive.command(&meas, &inp, &Limits::of(m.params()));
        let free = drive.command(&meas, &inp, &Limits::none());
        assert!(limited.limited && !free.limited, "{kind}");
        assert_eq!(free.reference_rate, 15.0, "{kind}");
        assert!(limited.reference_rate < 15.0 - 1.0, "{kind}: {limited:?}");
        assert!(limited.command < free.command, "{kind}");
    }
}

#[test]
fn a_free_hook_drills_off_the_weight() {
    // Brake set (block speed 0) at 1 s: the hole deepens under a fixed hook, so the static
    // WOB falls by k_s × the depth drilled since. Then the pumps stop.
    let s = scenario(
        "[operation]\nrotary_speed_rad_s = 50.0\n[simulation]\nduration_s = 21.0\n\
         [[schedule]]\nat_s = 1.0\nhook_speed_m_s = 0.0\n\
         [[schedule]]\nat_s = 15.0\nramp_s = 2.0\nmud_flow_m3_s = 0.0\n",
    );
    let r = run(&s);
    let m = Drillstring::new(&s).unwrap();
    let (d, ind) = (column("drilled_depth_m"), column("indicated_wob_n"));
    let (a, b) = (row_at(&r, 1.0), row_at(&r, 14.0));
    let want = m.hook_stiffness() * (b[d] - a[d]);
    // The indicator reads the hook load, so average it over a second against the vibration.
    let mean = |t0: f64| {
        let v: Vec<f64> = r
            .rows
            .iter()
            .filter(|x| x[0] >= t0 && x[0] < t0 + 1.0)
            .map(|x| x[ind])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let drop = mean(0.5) - mean(13.5);
    assert!(
        want > 5e3 && (drop / want - 1.0).abs() < 0.05,
        "drop {drop} N vs k_s Δd {want} N"
    );
    let hook = column("hook_position_m");
    assert!((b[hook] - a[hook]).abs() < 1e-9, "the hook stays put");
    assert_eq!(row_at(&r, 18.0)[column("mud_flow_m3_s")], 0.0);
}

#[test]
fn the_autodriller_in_rop_mode_feeds_at_its_rate() {
    // Fig. 13 (STRS, 24 rad/s, drilling at 41 m/h at 175 kN) with the autodriller feeding at
    // 30 m/h: the bit drills the weight off until it drills at the feed rate. Slowly: the WOB
    // moves with time constant 1/(k_s ∂ROP/∂WOB) ≈ 130 s on this soft string.
    let s = scenario(
        "[drive]\nkind = \"strs\"\n[operation]\nrotary_speed_rad_s = 24.0\n\
         [autodriller]\nenabled = true\nrop_m_h = 30.0\n\
         [simulation]\nduration_s = 900.0\nmetrics_window_s = 100.0\noutput_interval_s = 0.1\n",
    );
    let r = run(&s);
    let rop = r.metrics.mean_rop_m_h;
    assert!((rop / 30.0 - 1.0).abs() < 0.02, "ROP {rop} m/h");
    // It drills at a lower WOB than its 175 kN limit.
    let wob: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x[0] > 800.0)
        .map(|x| x[column("indicated_wob_n")])
        .collect();
    let mean = wob.iter().sum::<f64>() / wob.len() as f64;
    assert!(mean < 160e3, "WOB {mean}");
}
