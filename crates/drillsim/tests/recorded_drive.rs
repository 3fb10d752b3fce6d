//! The recorded drive (drives/recorded.rs): a run's own table speed, imposed on the same
//! string, gives back its bit speed; its voltage, imposed on the motor, gives back the run;
//! and hostile records and settings are refused naming the field.

use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario};
use drillsim::sim::{column, RunResult};
use std::path::{Path, PathBuf};

fn fig10() -> Scenario {
    Scenario::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig10.toml"))
        .unwrap()
}

fn run(s: &Scenario) -> RunResult {
    validate(s).unwrap();
    drillsim::sim::run(&Drillstring::new(s).unwrap(), |_| {}).unwrap()
}

/// A folder of this test binary's own.
fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-recorded-drive-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes columns of a run's rows as a CSV record (full precision: `{}` prints the shortest
/// text that reads back to the same double).
fn write_record(path: &Path, r: &RunResult, columns: &[&str]) {
    use std::fmt::Write;
    let idx: Vec<usize> = columns.iter().map(|c| column(c)).collect();
    let mut text = columns.join(",");
    text.push('\n');
    for row in &r.rows {
        let fields: Vec<String> = idx.iter().map(|&k| format!("{}", row[k])).collect();
        writeln!(text, "{}", fields.join(",")).unwrap();
    }
    std::fs::write(path, text).unwrap();
}

/// RMS of a − b over the rows with time in [t0, t1], the rows being at the same times.
fn rms_difference(a: &RunResult, b: &RunResult, name: &str, t0: f64, t1: f64) -> f64 {
    let (t, k) = (column("time_s"), column(name));
    assert_eq!(a.rows.len(), b.rows.len());
    let mut sum = 0.0;
    let mut n = 0;
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert_eq!(ra[t], rb[t]);
        if ra[t] >= t0 && ra[t] <= t1 {
            sum += (ra[k] - rb[k]).powi(2);
            n += 1;
        }
    }
    assert!(n > 0);
    (sum / n as f64).sqrt()
}

/// Fig. 10 (conventional drive, 15 rad/s) with a dense output: 1 ms rows.
fn dense_fig10() -> (Scenario, RunResult) {
    let mut s = fig10();
    s.set("simulation.output_interval_s=0.001").unwrap();
    let r = run(&s);
    (s, r)
}

/// The key physics check: the string driven by the same table motion does the same. The
/// conventional run's table speed, written at 1 ms and imposed through the recorded drive's
/// speed source, gives back its bit speed.
#[test]
fn a_runs_own_table_speed_gives_back_its_bit_speed() {
    let (s, original) = dense_fig10();
    let path = scratch().join("fig10-table-speed.csv");
    // drillsim's own columns: the empty map reads them.
    write_record(&path, &original, &["time_s", "table_speed_rad_s"]);
    let mut rec = s.clone();
    rec.set_all(&[
        "drive.kind=\"recorded\"",
        &format!("drive.record={:?}", path.display().to_string()),
    ])
    .unwrap();
    let replayed = run(&rec);
    // The same run at a tenth of the solver's tolerance: how far the trajectory moves for
    // a change far below what the model claims to resolve (the reference the recorded
    // drive's difference is judged against).
    let mut tight = s.clone();
    tight
        .set(&format!("simulation.rtol={}", s.simulation.rtol / 10.0))
        .unwrap();
    let tight = run(&tight);
    let omega_d = s.operation.rotary_speed_rad_s;
    let rel = |other: &RunResult, name: &str, a: f64, b: f64| {
        rms_difference(&original, other, name, a, b) / omega_d
    };
    let table_40 = rel(&replayed, "table_speed_rad_s", 0.0, 40.0);
    let bit_20 = rel(&replayed, "bit_speed_rad_s", 0.0, 20.0);
    let bit_40 = rel(&replayed, "bit_speed_rad_s", 0.0, 40.0);
    let bit_window = rel(&replayed, "bit_speed_rad_s", 80.0, 100.0);
    let bit_slip = rel(&replayed, "bit_speed_rad_s", 20.0, 100.0);
    let tight_20 = rel(&tight, "bit_speed_rad_s", 0.0, 20.0);
    let tight_40 = rel(&tight, "bit_speed_rad_s", 0.0, 40.0);
    let tight_window = rel(&tight, "bit_speed_rad_s", 80.0, 100.0);
    let tight_slip = rel(&tight, "bit_speed_rad_s", 20.0, 100.0);
    eprintln!(
        "RMS difference / ω_d from the conventional run: table speed 0–40 s {table_40:.3e}; bit speed 0–20 s {bit_20:.3e} (rtol/10: {tight_20:.3e}), 0–40 s {bit_40:.3e} (rtol/10: {tight_40:.3e}), 80–100 s {bit_window:.3e} (rtol/10: {tight_window:.3e}), 20–100 s {bit_slip:.3e} (rtol/10: {tight_slip:.3e}); SSI {:.4} / {:.4}",
        original.metrics.ssi, replayed.metrics.ssi
    );
    // Both runs are in stick-slip with bit-bounce, the same metrics.
    assert!(original.metrics.stick_slip && replayed.metrics.stick_slip);
    assert_eq!(original.metrics.bit_bounce, replayed.metrics.bit_bounce);
    assert!(
        (original.metrics.ssi - replayed.metrics.ssi).abs() < 0.01 * original.metrics.ssi,
        "SSI {} against {}",
        original.metrics.ssi,
        replayed.metrics.ssi
    );
    // Measured: the table follows the record to 1.8e-8 of ω_d (the coupling at 1000 rad/s
    // and the 1 ms interpolation). Before the first stick (0–20 s) the bit follows to
    // 4e-6 of ω_d; once stick-slip sets in (between 20 and 40 s) every stick and slip
    // switch amplifies differences, and the bit differs by 6.0e-3 (0–40 s) and 1.8e-2
    // (80–100 s) of ω_d — as much as the conventional run differs from itself at a tenth
    // of the solver's tolerance (2.4e-2 over 0–40 s, 1.8e-2 over 80–100 s, 2.5e-2 over
    // 20–100 s). The margins: 25× on the table and before the first stick, about 3× after
    // it, and the recorded drive's difference within twice the solver's own over the
    // stick-slip (measured: 0.67 of it).
    assert!(table_40 < 5e-7, "table speed: {table_40:.3e}");
    assert!(bit_20 < 1e-4, "bit speed 0–20 s: {bit_20:.3e}");
    assert!(bit_40 < 2e-2, "bit speed 0–40 s: {bit_40:.3e}");
    assert!(bit_window < 5e-2, "bit speed 80–100 s: {bit_window:.3e}");
    assert!(
        bit_slip < 2.0 * tight_slip,
        "bit speed 20–100 s: {bit_slip:.3e} against the solver's own {tight_slip:.3e}"
    );
}

/// The conventional drive is a constant voltage: imposed on the motor from the record, it
/// gives back the run.
#[test]
fn a_runs_own_voltage_gives_back_the_run() {
    let (s, original) = dense_fig10();
    let path = scratch().join("fig10-voltage.csv");
    write_record(&path, &original, &["time_s", "motor_voltage_v"]);
    let mut rec = s.clone();
    rec.set_all(&[
        "drive.kind=\"recorded\"",
        "drive.imposes=\"voltage\"",
        &format!("drive.record={:?}", path.display().to_string()),
        "drive.map=[\"time=time_s:s\", \"voltage=motor_voltage_v:V\"]",
    ])
    .unwrap();
    let replayed = run(&rec);
    let omega_d = s.operation.rotary_speed_rad_s;
    let table = rms_difference(&original, &replayed, "table_speed_rad_s", 0.0, 100.0) / omega_d;
    let bit = rms_difference(&original, &replayed, "bit_speed_rad_s", 0.0, 100.0) / omega_d;
    eprintln!(
        "voltage imposed: RMS difference / ω_d over 0–100 s: table {table:.3e}, bit {bit:.3e}"
    );
    assert!(table < 1e-9 && bit < 1e-9, "table {table:e}, bit {bit:e}");
}

/// The drive's torque on the table, recorded as a top drive logs its motor torque and
/// imposed through an effort source on the same string, gives back the run: the string
/// below the drive sees the same torque, so it moves the same, to the interpolation of the
/// 1 ms record.
#[test]
fn a_runs_own_drive_torque_gives_back_the_run() {
    let (s, original) = dense_fig10();
    let path = scratch().join("fig10-drive-torque.csv");
    write_record(&path, &original, &["time_s", "drive_torque_n_m"]);
    let mut rec = s.clone();
    rec.set_all(&[
        "drive.kind=\"recorded\"",
        "drive.imposes=\"surface_torque\"",
        &format!("drive.record={:?}", path.display().to_string()),
        "drive.map=[\"time=time_s:s\", \"surface_torque=drive_torque_n_m:N.m\"]",
    ])
    .unwrap();
    let replayed = run(&rec);
    let omega_d = s.operation.rotary_speed_rad_s;
    let rel =
        |name: &str, a: f64, b: f64| rms_difference(&original, &replayed, name, a, b) / omega_d;
    let table_20 = rel("table_speed_rad_s", 0.0, 20.0);
    let bit_20 = rel("bit_speed_rad_s", 0.0, 20.0);
    let bit_window = rel("bit_speed_rad_s", 80.0, 100.0);
    let mean = |r: &RunResult| {
        let k = column("table_speed_rad_s");
        r.rows.iter().map(|row| row[k]).sum::<f64>() / r.rows.len() as f64
    };
    eprintln!(
        "drive torque imposed: RMS difference / ω_d: table 0–20 s {table_20:.3e}, bit 0–20 s {bit_20:.3e}, bit 80–100 s {bit_window:.3e}; mean table speed {:.4} / {:.4} rad/s; SSI {:.4} / {:.4}",
        mean(&original),
        mean(&replayed),
        original.metrics.ssi,
        replayed.metrics.ssi
    );
    // Measured: table 6.6e-11 and bit 4.0e-6 of ω_d over 0–20 s (before the first stick),
    // the bit 2.2e-2 over 80–100 s, where the conventional run differs from itself at a
    // tenth of the solver's tolerance by 1.8e-2; the mean speed held open loop (14.9993
    // against 14.9991 rad/s).
    assert!(replayed.metrics.stick_slip);
    assert!(table_20 < 1e-8, "table 0–20 s: {table_20:.3e}");
    assert!(bit_20 < 1e-4, "bit 0–20 s: {bit_20:.3e}");
    assert!(bit_window < 5e-2, "bit 80–100 s: {bit_window:.3e}");
    assert!((mean(&original) - mean(&replayed)).abs() < 1e-3 * omega_d);
    assert!(
        (original.metrics.ssi - replayed.metrics.ssi).abs() < 0.05 * original.metrics.ssi,
        "SSI {} against {}",
        original.metrics.ssi,
        replayed.metrics.ssi
    );
}

/// A speed record that is steady drilling's (15 rad/s throughout) starts the string as the
/// conventional drive does: the table holds 15 rad/s from t = 0 without a jolt, and the bit
/// does what it does under the (stiff) conventional drive — the rock profile, held still in
/// the steady state, sets it moving from the start in either run.
#[test]
fn a_steady_record_starts_in_steady_drilling() {
    let path = scratch().join("steady.csv");
    let mut text = String::from("TIME,TopRPM\n");
    for k in 0..=200 {
        text.push_str(&format!(
            "{},{}\n",
            5.0 + 0.05 * k as f64,
            15.0 * 30.0 / std::f64::consts::PI
        ));
    }
    std::fs::write(&path, text).unwrap();
    let mut conventional = fig10();
    conventional
        .set_all(&[
            "simulation.duration_s=2",
            "simulation.metrics_window_s=1",
            "simulation.output_interval_s=0.001",
        ])
        .unwrap();
    let mut s = conventional.clone();
    s.set_all(&[
        "drive.kind=\"recorded\"",
        &format!("drive.record={:?}", path.display().to_string()),
        "drive.map=[\"time=TIME:s\", \"table_speed=TopRPM:rpm\"]",
    ])
    .unwrap();
    let (c, r) = (run(&conventional), run(&s));
    let (tk, bk, dk) = (
        column("table_speed_rad_s"),
        column("bit_speed_rad_s"),
        column("surface_torque_n_m"),
    );
    let table = r
        .rows
        .iter()
        .map(|row| (row[tk] - 15.0).abs())
        .fold(0.0, f64::max);
    let torque_jump = (r.rows[1][dk] - c.rows[1][dk]).abs();
    let bit = rms_difference(&c, &r, "bit_speed_rad_s", 0.0, 2.0);
    let bit_moves = c
        .rows
        .iter()
        .map(|row| (row[bk] - 15.0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "steady record, 0–2 s: table off 15 rad/s by at most {table:.3e} rad/s; surface torque at 1 ms {torque_jump:.3e} N m from the conventional run's; bit speed RMS {bit:.3e} rad/s from the conventional run's (which moves {bit_moves:.3} rad/s off 15)"
    );
    assert!(table < 1e-3, "{table}");
    assert!(torque_jump < 1.0, "{torque_jump}");
    assert!(bit < 0.05 * bit_moves, "{bit} against {bit_moves}");
}

fn error_of(s: &Scenario) -> String {
    validate(s).unwrap_err().to_string()
}

#[test]
fn hostile_records_and_settings_name_the_field() {
    let dir = scratch();
    let good = dir.join("good.csv");
    let mut text = String::from("time_s,table_speed_rad_s\n");
    for k in 0..=100 {
        text.push_str(&format!("{},15\n", 0.1 * k as f64));
    }
    std::fs::write(&good, &text).unwrap();
    let with = |sets: &[&str]| {
        let mut s = fig10();
        let mut all = vec![
            "drive.kind=\"recorded\"".to_string(),
            "simulation.duration_s=10".to_string(),
            "simulation.metrics_window_s=5".to_string(),
            format!("drive.record={:?}", good.display().to_string()),
        ];
        all.extend(sets.iter().map(|s| s.to_string()));
        s.set_all(&all).unwrap();
        s
    };
    validate(&with(&[])).unwrap();

    // No file.
    let e = error_of(&with(&["drive.record=\"/nonexistent/rig.csv\""]));
    assert!(
        e.contains("drive.record = /nonexistent/rig.csv") && e.contains("No such file"),
        "{e}"
    );
    let mut s = fig10();
    s.set("drive.kind=\"recorded\"").unwrap();
    assert!(
        error_of(&s).contains("drive.record = : required"),
        "{}",
        error_of(&s)
    );

    // A column the record lacks, a bad unit, an unknown channel.
    let e = error_of(&with(&[
        "drive.map=[\"time=time_s:s\", \"table_speed=TopRPM:rpm\"]",
    ]));
    assert!(
        e.contains("drive.map[1] = table_speed=TopRPM:rpm")
            && e.contains("no column `TopRPM` for table_speed"),
        "{e}"
    );
    let e = error_of(&with(&[
        "drive.map=[\"time=TIME:s\", \"table_speed=table_speed_rad_s:rad/s\"]",
    ]));
    assert!(
        e.contains("drive.map[0]") && e.contains("no time column `TIME`"),
        "{e}"
    );
    let e = error_of(&with(&[
        "drive.map=[\"table_speed=table_speed_rad_s:kN.m\"]",
    ]));
    assert!(
        e.contains("drive.map[0]") && e.contains("is a torque"),
        "{e}"
    );
    let e = error_of(&with(&["drive.imposes=\"voltage\""]));
    assert!(
        e.contains("drive.map") && e.contains("not `voltage_v`"),
        "{e}"
    );

    // A run longer than the record.
    let e = error_of(&with(&["simulation.duration_s=12"]));
    assert!(
        e.contains("simulation.duration_s = 12: is longer than drive.record allows")
            && e.contains("spans 0 to 10 s of record time (10 s)")
            && e.contains("at most 10 s"),
        "{e}"
    );
    let e = error_of(&with(&["drive.start_s=4"]));
    assert!(
        e.contains("simulation.duration_s = 10") && e.contains("at most 6 s"),
        "{e}"
    );
    let e = error_of(&with(&["drive.start_s=-1"]));
    assert!(
        e.contains("drive.start_s = -1: must lie within the record"),
        "{e}"
    );
    validate(&with(&["drive.start_s=0", "simulation.duration_s=9.99"])).unwrap();
    // The moving average: a negative or an absurd width is refused by name.
    for (w, text) in [("-1", "-1"), ("1e9", "1000000000")] {
        let e = error_of(&with(&[&format!("drive.smoothing_s={w}")]));
        assert!(
            e.contains(&format!("drive.smoothing_s = {text}: must lie in [0, 10]")),
            "{e}"
        );
    }
    validate(&with(&["drive.smoothing_s=1"])).unwrap();

    // Times that go back: the reader's error, with the line and the column, under the field.
    let back = dir.join("back.csv");
    std::fs::write(
        &back,
        "time_s,table_speed_rad_s\n0,15\n1,15\n0.5,15\n2,15\n",
    )
    .unwrap();
    let e = error_of(&with(&[&format!(
        "drive.record={:?}",
        back.display().to_string()
    )]));
    assert!(
        e.contains("drive.record = ")
            && e.contains("back.csv:4, column `time_s`")
            && e.contains("times must increase"),
        "{e}"
    );
    // Text in the number column.
    let text_in = dir.join("text.csv");
    std::fs::write(&text_in, "time_s,table_speed_rad_s\n0,15\n1,fast\n2,15\n").unwrap();
    let e = error_of(&with(&[&format!(
        "drive.record={:?}",
        text_in.display().to_string()
    )]));
    assert!(
        e.contains("text.csv:3, column `table_speed_rad_s`: `fast` is not a number"),
        "{e}"
    );

    // A channel the drive does not impose.
    let mut s = fig10();
    let e = s
        .set_all(&["drive.kind=\"recorded\"", "drive.imposes=\"torque\""])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drive.imposes") && e.contains("table_speed") && e.contains("voltage"),
        "{e}"
    );

    // The record's speed at the start is not the speed the run starts from.
    let e = error_of(&with(&["operation.rotary_speed_rad_s=14"]));
    assert!(
        e.contains("operation.rotary_speed_rad_s = 14: must be the recorded table speed at simulation time 0")
            && e.contains("15 rad/s"),
        "{e}"
    );
    let e = error_of(&with(&["initial.state=\"static\""]));
    assert!(
        e.contains("initial.state = from rest: starts the string at rest"),
        "{e}"
    );
    // A speed set point changes nothing, a sampled speed would step, the motor's limits and
    // the observer have no motor to act on.
    let mut s = with(&[]);
    s.schedule = Scenario::from_toml("[[schedule]]\nat_s = 5.0\nrotary_speed_rad_s = 20.0\n", "t")
        .unwrap()
        .schedule;
    let e = error_of(&s);
    assert!(
        e.contains("schedule[0].rotary_speed_rad_s = 20: changes nothing"),
        "{e}"
    );
    let e = error_of(&with(&["measurement.drive_rate_hz=100"]));
    assert!(
        e.contains("measurement.drive_rate_hz = 100: must be 0"),
        "{e}"
    );
    let e = error_of(&with(&["motor.current_limit_a=1400"]));
    assert!(e.contains("drive.imposes = \"voltage\""), "{e}");

    // A schedule's switch to a recorded voltage: the record must span the run from the
    // switch on.
    let volts = dir.join("volts.csv");
    let mut v = String::from("t,V\n");
    for k in 0..=100 {
        v.push_str(&format!("{},650\n", 0.1 * k as f64));
    }
    std::fs::write(&volts, v).unwrap();
    let switch = |duration: f64| {
        Scenario::from_toml(
            &format!(
                "[simulation]\nduration_s = {duration}\nmetrics_window_s = 5.0\n[[schedule]]\nat_s = 5.0\ndrive = {{ kind = \"recorded\", imposes = \"voltage\", record = {:?}, map = [\"time=t:s\", \"voltage=V:V\"] }}\n",
                volts.display().to_string()
            ),
            "t",
        )
        .unwrap()
    };
    validate(&switch(10.0)).unwrap();
    let e = error_of(&switch(12.0));
    assert!(
        e.contains("simulation.duration_s = 12: is longer than schedule[0].drive.record allows"),
        "{e}"
    );

    // No threshold speed for a drive without a set point.
    let e = drillsim::analysis::threshold::threshold(
        &with(&[]),
        drillsim::analysis::threshold::SPEED_FIELD,
        5.0,
        40.0,
        8,
        0.1,
        drillsim::analysis::threshold::Criterion::Linear,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("drive.kind = \"recorded\": imposes a record, not a speed set point"),
        "{e}"
    );
}

/// A relative record path is the scenario file's folder's, as `well.survey_file`.
#[test]
fn a_relative_record_is_the_scenario_folders() {
    let dir = scratch().join("relative");
    std::fs::create_dir_all(dir.join("records")).unwrap();
    let mut text = String::from("time_s,table_speed_rad_s\n");
    for k in 0..=20 {
        text.push_str(&format!("{},15\n", 0.5 * k as f64));
    }
    std::fs::write(dir.join("records/rig.csv"), text).unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        "[drive]\nkind = \"recorded\"\nrecord = \"records/rig.csv\"\n[simulation]\nduration_s = 10.0\nmetrics_window_s = 5.0\n",
    )
    .unwrap();
    let s = Scenario::from_file(&file).unwrap();
    validate(&s).unwrap();
    let shown = toml::to_string(&s).unwrap();
    assert!(
        shown.contains("kind = \"recorded\"")
            && shown.contains("records/rig.csv")
            && shown.contains("imposes = \"table_speed\""),
        "{shown}"
    );
}

/// A torque record a rig could not have logged: a value of 10⁹ N·m drives the table away,
/// and the run stops saying when and which state, with nothing written; an infinite value
/// is refused by the reader, naming the line and the column.
#[test]
fn hostile_torque_records_are_named() {
    let dir = scratch();
    let torque = |name: &str, value: &str| {
        let path = dir.join(name);
        let mut text = String::from("time_s,drive_torque_n_m\n");
        for k in 0..=100 {
            text.push_str(&format!("{},{value}\n", 0.1 * k as f64));
        }
        std::fs::write(&path, text).unwrap();
        let mut s = fig10();
        s.set_all(&[
            "drive.kind=\"recorded\"".to_string(),
            "drive.imposes=\"surface_torque\"".to_string(),
            "simulation.duration_s=10".to_string(),
            "simulation.metrics_window_s=5".to_string(),
            format!("drive.record={:?}", path.display().to_string()),
            "drive.map=[\"time=time_s:s\", \"surface_torque=drive_torque_n_m:N.m\"]".to_string(),
        ])
        .unwrap();
        s
    };
    let huge = torque("huge.csv", "1e9");
    validate(&huge).unwrap();
    let e = drillsim::sim::run(&Drillstring::new(&huge).unwrap(), |_| {}).unwrap_err();
    let e = drillsim::error_chain(&e);
    assert!(
        e.contains("ran away at t = ") && e.contains("the table speed (state"),
        "{e}"
    );

    let e = error_of(&torque("inf.csv", "inf"));
    assert!(
        e.contains("drive.record = ")
            && e.contains("inf.csv:2, column `drive_torque_n_m`")
            && e.contains("is not a number"),
        "{e}"
    );
}
