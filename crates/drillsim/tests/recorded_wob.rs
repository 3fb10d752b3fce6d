//! The WOB from a record (`[operation.wob_record]`, scenario/wob_record.rs): a recorded
//! WOB ramp moves the held hook as the same ramp in the schedule does, read from the WOB
//! or from the hook load as the weight indicator; faults name the field.

use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario};
use drillsim::sim::{column, RunResult};
use std::path::{Path, PathBuf};

fn fig10() -> Scenario {
    let mut s = Scenario::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig10.toml"),
    )
    .unwrap();
    s.set_all(&[
        "simulation.duration_s=40",
        "simulation.metrics_window_s=10",
        "simulation.output_interval_s=0.01",
    ])
    .unwrap();
    s
}

fn run(s: &Scenario) -> RunResult {
    validate(s).unwrap();
    drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap()
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-recorded-wob-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The schedule's WOB: 175 kN, ramped to 150 kN over 10 s from 15 s.
fn wob_at(t: f64) -> f64 {
    175e3 - 25e3 * ((t - 15.0) / 10.0).clamp(0.0, 1.0)
}

/// RMS of a − b over all rows (the same times), in the named column.
fn rms(a: &RunResult, b: &RunResult, name: &str) -> f64 {
    let k = column(name);
    assert_eq!(a.rows.len(), b.rows.len());
    let sum: f64 = a
        .rows
        .iter()
        .zip(&b.rows)
        .map(|(x, y)| (x[k] - y[k]).powi(2))
        .sum();
    (sum / a.rows.len() as f64).sqrt()
}

#[test]
fn a_recorded_wob_ramp_moves_the_hook_as_the_scheduled_one() {
    let base = fig10();
    let text = format!(
        "{}\n[[schedule]]\nat_s = 15.0\nramp_s = 10.0\nwob_n = 150000.0\n",
        base.to_toml()
    );
    let scheduled = run(&Scenario::from_toml(&text, "scheduled").unwrap());
    // The same WOB at 10 ms, and as a hook load off a 2.2 MN off-bottom hook load, in
    // klbf.
    let dir = scratch();
    let (wob_path, hook_path) = (dir.join("wob.csv"), dir.join("hook.csv"));
    let mut wob_text = String::from("TIME,WOB\n");
    let mut hook_text = String::from("TIME,HKLD\n");
    let klbf = 4448.2216152605;
    for k in 0..=4000 {
        let t = 0.01 * k as f64;
        wob_text.push_str(&format!("{t},{}\n", wob_at(t) / 1e3));
        hook_text.push_str(&format!("{t},{}\n", (2.2e6 - wob_at(t)) / klbf));
    }
    std::fs::write(&wob_path, wob_text).unwrap();
    std::fs::write(&hook_path, hook_text).unwrap();
    let from_wob = {
        let mut s = fig10();
        s.set_all(&[
            &format!(
                "operation.wob_record.record={:?}",
                wob_path.display().to_string()
            ),
            "operation.wob_record.map=[\"time=TIME:s\", \"wob=WOB:kN\"]",
        ])
        .unwrap();
        run(&s)
    };
    let from_hook = {
        let mut s = fig10();
        s.set_all(&[
            &format!(
                "operation.wob_record.record={:?}",
                hook_path.display().to_string()
            ),
            "operation.wob_record.map=[\"time=TIME:s\", \"hook_load=HKLD:klbf\"]",
            "operation.wob_record.channel=\"hook_load\"",
        ])
        .unwrap();
        run(&s)
    };
    let k = column("indicated_wob_n");
    let at = |r: &RunResult, t: f64| {
        let tk = column("time_s");
        r.rows
            .iter()
            .find(|row| row[tk] >= t - 1e-9)
            .map(|row| row[k])
            .unwrap()
    };
    for (name, r) in [("wob", &from_wob), ("hook load", &from_hook)] {
        let hook = rms(&scheduled, r, "hook_load_n");
        let bit = rms(&scheduled, r, "bit_speed_rad_s");
        let wob = rms(&scheduled, r, "wob_n");
        eprintln!(
            "from the recorded {name}: RMS difference from the scheduled ramp: hook load {hook:.3e} N, WOB {wob:.3e} N, bit speed {bit:.3e} rad/s; indicated WOB at 10, 20, 30 s: {:.0}, {:.0}, {:.0} N (scheduled {:.0}, {:.0}, {:.0})",
            at(r, 10.0),
            at(r, 20.0),
            at(r, 30.0),
            at(&scheduled, 10.0),
            at(&scheduled, 20.0),
            at(&scheduled, 30.0)
        );
        // Measured: hook load 1.4 and 0.9 N RMS on the ramp's 25 kN, WOB 3.8 and 3.7 N,
        // bit speed 1.7e-4 and 1.2e-4 rad/s (the schedule's ramp ends are located
        // events, the record's kinks are not).
        assert!(hook < 10.0, "{name}: hook load {hook}");
        assert!(wob < 40.0, "{name}: WOB {wob}");
        assert!(bit < 2e-3, "{name}: bit speed {bit}");
        assert!((at(r, 30.0) - at(&scheduled, 30.0)).abs() < 50.0);
    }
}

#[test]
fn wob_record_faults_name_the_field() {
    let dir = scratch();
    let path = dir.join("short.csv");
    std::fs::write(&path, "TIME,WOB\n0,175\n10,175\n").unwrap();
    let error = |sets: &[&str]| {
        let mut s = fig10();
        s.set_all(&[
            &format!(
                "operation.wob_record.record={:?}",
                path.display().to_string()
            ),
            "operation.wob_record.map=[\"time=TIME:s\", \"wob=WOB:kN\"]",
        ])
        .unwrap();
        if let Err(e) = s.set_all(sets) {
            return drillsim::error_chain(&e);
        }
        drillsim::error_chain(&validate(&s).unwrap_err())
    };
    let e = error(&[]);
    assert!(
        e.contains("simulation.duration_s") && e.contains("operation.wob_record.record allows"),
        "{e}"
    );
    let e = error(&["simulation.duration_s=5", "operation.wob_n=100000"]);
    assert!(e.contains("operation.wob_n") && e.contains("175000"), "{e}");
    let e = error(&["simulation.duration_s=5", "autodriller.enabled=true"]);
    assert!(e.contains("autodriller.enabled"), "{e}");
    let e = error(&[
        "simulation.duration_s=5",
        "operation.wob_record.channel=\"torque\"",
    ]);
    assert!(e.contains("torque") && e.contains("hook_load"), "{e}");
    let e = error(&[
        "simulation.duration_s=5",
        "operation.wob_record.record=\"/nonexistent.csv\"",
    ]);
    assert!(e.contains("operation.wob_record.record"), "{e}");
}

/// A laboratory rig (scenarios/lab-rig.toml: a 4 m solid 10 mm shaft, a 50 kg disk, 1 kHz
/// rows) recorded at 1 kHz and driven by its own record: the motor voltage on the motor and
/// the load cell's WOB through `[operation.wob_record]` (its schedule's load ramp left out)
/// give back the run's stick-slip.
#[test]
fn a_laboratory_rig_driven_by_its_own_record_gives_back_the_run() {
    let lab = Scenario::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/lab-rig.toml"),
    )
    .unwrap();
    assert_eq!(lab.simulation.output_interval_s, 0.001);
    let original = run(&lab);
    let path = scratch().join("lab.csv");
    {
        use std::fmt::Write;
        let (t, v, w) = (column("time_s"), column("motor_voltage_v"), column("wob_n"));
        let mut text = String::from("t,V,W\n");
        for row in &original.rows {
            writeln!(text, "{},{},{}", row[t], row[v], row[w]).unwrap();
        }
        std::fs::write(&path, text).unwrap();
    }
    let mut driven = lab.clone();
    driven.schedule.clear();
    driven
        .set_all(&[
            "drive.kind=\"recorded\"",
            "drive.imposes=\"voltage\"",
            &format!("drive.record={:?}", path.display().to_string()),
            "drive.map=[\"time=t:s\", \"voltage=V:V\"]",
            &format!(
                "operation.wob_record.record={:?}",
                path.display().to_string()
            ),
            "operation.wob_record.map=[\"time=t:s\", \"wob=W:N\"]",
        ])
        .unwrap();
    let replayed = run(&driven);
    let bit = rms(&original, &replayed, "bit_speed_rad_s");
    let torque = rms(&original, &replayed, "surface_torque_n_m");
    let range = |r: &RunResult, name: &str| {
        let (t, k) = (column("time_s"), column(name));
        r.rows
            .iter()
            .filter(|row| row[t] >= 20.0)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), row| {
                (a.min(row[k]), b.max(row[k]))
            })
    };
    let (a, b) = (
        range(&original, "surface_torque_n_m"),
        range(&replayed, "surface_torque_n_m"),
    );
    eprintln!(
        "laboratory rig from its 1 kHz record: RMS difference over 0–30 s: bit speed {bit:.3e} rad/s, surface torque {torque:.3e} N m; surface torque over 20–30 s {:.3}..{:.3} N m against {:.3}..{:.3}; SSI {:.4} / {:.4}",
        b.0, b.1, a.0, a.1, replayed.metrics.ssi, original.metrics.ssi
    );
    // Measured: bit speed 9.1e-3 rad/s and surface torque 1.9e-2 N m RMS over 30 s (on a
    // 6 rad/s and 20 N m swing), the cycle's torque range the same to 1 mN m, SSI 1.5819
    // against 1.5816.
    assert!(original.metrics.stick_slip && replayed.metrics.stick_slip);
    assert!(bit < 0.05 && torque < 0.1, "bit {bit}, torque {torque}");
    assert!(
        (a.0 - b.0).abs() < 0.05 && (a.1 - b.1).abs() < 0.05,
        "{a:?} {b:?}"
    );
    assert!(
        (original.metrics.ssi - replayed.metrics.ssi).abs() < 0.01 * original.metrics.ssi,
        "SSI {} against {}",
        replayed.metrics.ssi,
        original.metrics.ssi
    );
}
