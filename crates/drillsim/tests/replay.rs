//! The observer on a record (docs/recorded-data.md): a run's own record replayed gives the
//! run's estimates to rounding; a record at another rate, with gaps and in rig units, is
//! read and resampled; missing channels are derived or refused by name.

use drillsim::model::Drillstring;
use drillsim::record::{reader::RecordReader, Mapping, Sample};
use drillsim::replay::{Replay, Row, Source, Window, COLUMNS};
use drillsim::scenario::Scenario;
use drillsim::sim::{self, columns::column, RunResult, RECORD_CHANNELS};

fn observer_run(duration: f64, extra: &[&str]) -> (Drillstring, RunResult) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/fig10-observer.toml"
    );
    let mut s = Scenario::from_file(std::path::Path::new(path)).unwrap();
    s.set(&format!("simulation.duration_s={duration}")).unwrap();
    s.set("simulation.metrics_window_s=5").unwrap();
    // Output times that never meet the observer's updates (0.01 s apart) within the run,
    // so a row reads the estimate of the update before it without a tie.
    s.set("simulation.output_interval_s=0.0071234").unwrap();
    for e in extra {
        s.set(e).unwrap();
    }
    let model = Drillstring::new(&s).unwrap();
    let r = sim::run(&model, |_| {}).unwrap();
    (model, r)
}

/// The run's record as `drillsim run` writes it (shortest round-trip decimals).
fn record_csv(r: &RunResult) -> String {
    let mapping = Mapping::own(&RECORD_CHANNELS);
    let mut text = String::from("time_s");
    for c in &mapping.channels {
        text += &format!(",{}", c.column);
    }
    text += "\n";
    for i in &r.observer_inputs {
        text += &i.t.to_string();
        for v in i.values {
            text += &format!(",{v}");
        }
        text += "\n";
    }
    text
}

fn replay(
    model: &Drillstring,
    text: &str,
    mapping: &Mapping,
) -> (Vec<Row>, drillsim::replay::Summary) {
    let mut reader =
        RecordReader::new("record.csv".into(), text.as_bytes(), mapping, None).unwrap();
    let mut replay = Replay::new(model.params(), mapping, Window::default()).unwrap();
    let mut rows = vec![];
    let mut s = Sample::empty(0.0);
    while reader.next_sample(&mut s).unwrap() {
        replay.push(&s, &mut |row, _| rows.push(*row)).unwrap();
    }
    (rows, replay.finish().unwrap())
}

#[test]
fn a_runs_own_record_replays_to_its_estimates() {
    let (model, run) = observer_run(12.0, &[]);
    let mapping = Mapping::own(&RECORD_CHANNELS);
    let (rows, summary) = replay(&model, &record_csv(&run), &mapping);
    assert_eq!(rows.len(), run.observer_inputs.len());
    assert!(summary.score.is_some());
    let pairs = [
        ("bit_speed_est_rad_s", 15.0),
        ("tob_est_n_m", 1e4),
        ("wob_est_n", 1e5),
        ("bit_speed_lagged_rad_s", 15.0),
        ("friction_mu0_est", 0.1),
    ];
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for r in &run.rows {
        let t = r[0];
        // The update at or before the row.
        let k = rows.partition_point(|x| x.values[0] <= t);
        if k == 0 {
            continue;
        }
        let x = &rows[k - 1];
        for (name, scale) in pairs {
            let sim_v = r[column(name)];
            let rep_v = x.values[COLUMNS.iter().position(|c| *c == name).unwrap()];
            if sim_v.is_nan() && rep_v.is_nan() {
                continue;
            }
            // The run writes 0 for a lagged estimate not yet valid; the replay NaN.
            if rep_v.is_nan() {
                continue;
            }
            worst = worst.max((sim_v - rep_v).abs() / scale);
            compared += 1;
        }
    }
    assert!(compared > 5000, "{compared}");
    eprintln!("compared {compared} values, largest difference {worst:e} of its scale");
    assert!(worst < 1e-9, "largest difference {worst:e} of its scale");
}

/// The run's record rewritten as a rig would log it: times in ms under `TIME`, speed in
/// rpm, current in A, torque in kN·m, hook load in klbf, ten rows per update (1 kHz, each
/// held until the next update's value), blank lines and a comment.
fn rig_csv(r: &RunResult, drop: &[&str]) -> String {
    let cols = [
        ("TopRPM", 30.0 / std::f64::consts::PI, 0),
        ("MotorCurrent", 1.0, 1),
        ("Volts", 1.0, 2),
        ("STOR", 1e-3, 3),
        ("HKLD", 1.0 / 4_448.221_615_260_5, 4),
        ("BlockVel", 1.0, 5),
        ("MemBitRPM", 30.0 / std::f64::consts::PI, 6),
    ];
    let kept: Vec<_> = cols.iter().filter(|c| !drop.contains(&c.0)).collect();
    let mut text = String::from("# rig log\nTIME");
    for c in &kept {
        text += &format!(",{}", c.0);
    }
    text += "\n\n";
    for (k, i) in r.observer_inputs.iter().enumerate() {
        let next = r.observer_inputs.get(k + 1).map_or(i.t + 0.01, |n| n.t);
        for j in 0..10 {
            let t = i.t + j as f64 * (next - i.t) / 10.0;
            if j > 0 && t >= next - 1e-9 {
                break;
            }
            text += &format!("{}", t * 1e3);
            for c in &kept {
                text += &format!(",{}", i.values[c.2] * c.1);
            }
            text += "\n";
        }
    }
    text
}

fn rig_mapping(drop: &[&str]) -> Mapping {
    let all = [
        ("TopRPM", "table_speed=TopRPM:rpm"),
        ("MotorCurrent", "current=MotorCurrent:A"),
        ("Volts", "voltage=Volts:V"),
        ("STOR", "surface_torque=STOR:kN.m"),
        ("HKLD", "hook_load=HKLD:klbf"),
        ("BlockVel", "block_speed=BlockVel:m/s"),
        ("MemBitRPM", "bit_speed=MemBitRPM:rpm"),
    ];
    let mut entries = vec!["time=TIME:ms"];
    entries.extend(all.iter().filter(|a| !drop.contains(&a.0)).map(|a| a.1));
    Mapping::parse(&entries).unwrap()
}

fn bit_speed_est(rows: &[Row]) -> Vec<(f64, f64)> {
    column_of(rows, "bit_speed_est_rad_s")
}

fn column_of(rows: &[Row], name: &str) -> Vec<(f64, f64)> {
    let k = COLUMNS.iter().position(|c| *c == name).unwrap();
    rows.iter().map(|r| (r.values[0], r.values[k])).collect()
}

/// RMS difference of two estimate series at the first's times (the second held).
fn rms_between(a: &[(f64, f64)], b: &[(f64, f64)], from: f64) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for &(t, v) in a.iter().filter(|p| p.0 >= from) {
        let k = b.partition_point(|p| p.0 <= t + 1e-9);
        if k > 0 {
            sum += (v - b[k - 1].1).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

#[test]
fn a_rig_log_in_rig_units_at_1_khz_gives_the_same_estimates() {
    let (model, run) = observer_run(12.0, &[]);
    let own = Mapping::own(&RECORD_CHANNELS);
    let (reference, _) = replay(&model, &record_csv(&run), &own);
    let (rows, summary) = replay(&model, &rig_csv(&run, &[]), &rig_mapping(&[]));
    assert!(summary.samples > 9 * run.observer_inputs.len() as u64);
    assert_eq!(rows.len(), reference.len());
    let worst = reference
        .iter()
        .zip(&rows)
        .map(|(a, b)| {
            assert!((a.values[0] - b.values[0]).abs() < 1e-9);
            (a.values[8] - b.values[8]).abs()
        })
        .fold(0.0, f64::max);
    // Unit conversions round; the estimates follow to far below the noise.
    assert!(worst < 1e-6, "bit speed estimates differ by {worst} rad/s");
}

#[test]
fn missing_voltage_and_current_are_derived_from_the_drive_equations() {
    let (model, run) = observer_run(20.0, &[]);
    let (reference_rows, full) = replay(&model, &rig_csv(&run, &[]), &rig_mapping(&[]));
    let reference = bit_speed_est(&reference_rows);
    eprintln!("all recorded: {:?}", full.score);
    // Without the voltage: the armature equation.
    let drop = ["Volts"];
    let m = rig_mapping(&drop);
    let r = Replay::new(model.params(), &m, Window::default()).unwrap();
    assert_eq!(r.sources.voltage, Source::Armature);
    let (rows, _) = replay(&model, &rig_csv(&run, &drop), &m);
    // The bit speed, now and at lag, reads the table speed and the current, not the
    // voltage: unchanged. The chain observer's twist does read it, and with R = 0.01 Ω a
    // volt of error is 100 A: its change is measured (docs/recorded-data.md).
    let d_voltage = rms_between(&bit_speed_est(&rows), &reference, 2.0);
    let d_lagged = rms_between(
        &column_of(&rows, "bit_speed_lagged_rad_s"),
        &column_of(&reference_rows, "bit_speed_lagged_rad_s"),
        2.0,
    );
    let d_twist = rms_between(
        &column_of(&rows, "twist_est_rad"),
        &column_of(&reference_rows, "twist_est_rad"),
        2.0,
    );
    // Without the current: the table's equation on the surface torque.
    let drop = ["Volts", "MotorCurrent"];
    let m = rig_mapping(&drop);
    let r = Replay::new(model.params(), &m, Window::default()).unwrap();
    assert_eq!(r.sources.current, Source::TableEquation);
    let (rows, summary) = replay(&model, &rig_csv(&run, &drop), &m);
    let d_current = rms_between(&bit_speed_est(&rows), &reference, 2.0);
    eprintln!("current derived: {:?}", summary.score);
    eprintln!("RMS change with the voltage derived: bit speed {d_voltage:.2e} rad/s now, {d_lagged:.2e} at lag, chain twist {d_twist:.2} rad; with the current derived too: bit speed {d_current:.3} rad/s");
    assert!(
        d_voltage < 1e-9 && d_lagged < 1e-9,
        "{d_voltage} {d_lagged}"
    );
    // The torque read directly (the observer switches to it, as with a torque sub): the
    // lagged estimate is better than from the noisy current, the real-time one within the
    // observer's target (docs/recorded-data.md).
    let (with_current, with_torque) = (full.score.unwrap(), summary.score.unwrap());
    assert!(
        with_torque.bit_speed_lagged_rms_rad_s < with_current.bit_speed_lagged_rms_rad_s,
        "{with_torque:?}"
    );
    assert!(
        with_torque.bit_speed_rms_over_table_speed < 0.25,
        "{with_torque:?}"
    );
    // Without the block's speed: zero, and said so.
    let drop = ["BlockVel"];
    let m = rig_mapping(&drop);
    let r = Replay::new(model.params(), &m, Window::default()).unwrap();
    assert_eq!(r.sources.block_speed, Source::Zero);
}

#[test]
fn what_the_observer_cannot_do_without_is_named() {
    let (model, _) = observer_run(6.0, &[]);
    let e = |entries: &[&str]| {
        Replay::new(
            model.params(),
            &Mapping::parse(entries).unwrap(),
            Window::default(),
        )
        .unwrap_err()
        .to_string()
    };
    assert!(e(&["hook_load=H:N", "current=I:A"]).contains("table speed"));
    assert!(e(&["table_speed=W:rpm", "current=I:A"]).contains("hook load"));
    assert!(e(&["table_speed=W:rpm", "hook_load=H:N"]).contains("current or surface torque"));
    // A scenario without an observer.
    let plain = Drillstring::new(&Scenario::default()).unwrap();
    let m = Mapping::parse(&["table_speed=W:rpm", "hook_load=H:N", "current=I:A"]).unwrap();
    let err = Replay::new(plain.params(), &m, Window::default()).unwrap_err();
    assert!(err.to_string().contains("observer.enabled"), "{err}");
}

#[test]
fn a_window_outside_the_record_is_refused() {
    let (model, run) = observer_run(6.0, &[]);
    let mapping = Mapping::own(&RECORD_CHANNELS);
    let text = record_csv(&run);
    for (window, says) in [((2.0, 10.0), "ends at"), ((-5.0, 4.0), "starts at")] {
        let mut reader =
            RecordReader::new("record.csv".into(), text.as_bytes(), &mapping, None).unwrap();
        let w = Window {
            start_s: window.0,
            end_s: window.1,
        };
        let mut replay = Replay::new(model.params(), &mapping, w).unwrap();
        let mut s = Sample::empty(0.0);
        while reader.next_sample(&mut s).unwrap() {
            replay.push(&s, &mut |_, _| {}).unwrap();
        }
        let e = replay.finish().unwrap_err().to_string();
        assert!(e.contains(says), "{e}");
    }
}

/// A steady synthetic log at 100 Hz: table 15 rad/s, 250 A, 958 kN, and the block's
/// position (falling 1 cm/s) every `block_every` rows, from t0 with a gap after `gap_at`.
fn steady_log(t0: f64, rows: usize, block_every: usize, gap: Option<(usize, f64)>) -> String {
    let mut text = String::from("time,W,I,H,B\n");
    let mut t = t0;
    for k in 0..rows {
        if let Some((at, len)) = gap {
            if k == at {
                t += len;
            }
        }
        let b = if k % block_every == 0 {
            format!("{}", 30.0 - 0.01 * (t - t0))
        } else {
            String::new()
        };
        text += &format!("{t},15,250,958000,{b}\n");
        t += 0.01;
    }
    text
}

fn steady_mapping() -> Mapping {
    Mapping::parse(&[
        "table_speed=W:rad/s",
        "current=I:A",
        "hook_load=H:N",
        "block_position=B:m",
    ])
    .unwrap()
}

fn push_all(
    model: &Drillstring,
    text: &str,
    window: Window,
) -> Result<(Vec<Row>, Replay), drillsim::replay::ReplayError> {
    let m = steady_mapping();
    let mut reader = RecordReader::new("log.csv".into(), text.as_bytes(), &m, None).unwrap();
    let mut replay = Replay::new(model.params(), &m, window).unwrap();
    let mut rows = vec![];
    let mut s = Sample::empty(0.0);
    while reader.next_sample(&mut s).unwrap() {
        replay.push(&s, &mut |row, _| rows.push(*row))?;
    }
    Ok((rows, replay))
}

#[test]
fn a_slow_channel_is_differentiated_between_its_own_samples() {
    let (model, _) = observer_run(6.0, &[]);
    // The block's position once a second, the rest at 100 Hz.
    let (rows, _) = push_all(&model, &steady_log(0.0, 500, 100, None), Window::default()).unwrap();
    let k = COLUMNS
        .iter()
        .position(|c| *c == "block_speed_m_s")
        .unwrap();
    for r in rows.iter().filter(|r| r.values[0] > 1.05) {
        assert!(
            (r.values[k] - 0.01).abs() < 1e-9,
            "t = {}: {}",
            r.values[0],
            r.values[k]
        );
    }
}

#[test]
fn a_gap_restarts_the_observer_and_a_clock_that_cannot_tick_is_refused() {
    let (model, _) = observer_run(6.0, &[]);
    let (rows, replay) = push_all(
        &model,
        &steady_log(0.0, 400, 1, Some((200, 30.0))),
        Window::default(),
    )
    .unwrap();
    assert_eq!(replay.restarts, 1);
    // No update inside the gap, and every sample an update.
    assert!(!rows
        .iter()
        .any(|r| r.values[0] > 2.0 && r.values[0] < 31.99));
    assert_eq!(rows.len(), 400);
    // Unix microseconds read as seconds: one period does not move the clock.
    let e = push_all(&model, &steady_log(1.7e15, 10, 1, None), Window::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not change it"), "{e}");
    // A window after the record's end.
    let (_, replay) = push_all(
        &model,
        &steady_log(0.0, 300, 1, None),
        Window {
            start_s: 10.0,
            end_s: f64::INFINITY,
        },
    )
    .unwrap();
    let e = replay.finish().unwrap_err().to_string();
    assert!(e.contains("no observer update"), "{e}");
}

#[test]
fn a_window_is_read_from_start_colon_end() {
    let w = Window::parse("40:60").unwrap();
    assert_eq!((w.start_s, w.end_s), (40.0, 60.0));
    let w = Window::parse(" 40 :").unwrap();
    assert_eq!((w.start_s, w.end_s), (40.0, f64::INFINITY));
    assert_eq!(Window::parse(":").unwrap(), Window::default());
    let e = |t: &str| Window::parse(t).unwrap_err();
    assert!(e("40").contains("expected START:END"), "{}", e("40"));
    assert!(e("a:60").contains("`a` is not a number"));
    assert!(e("40:inf").contains("`inf` is not a number"));
    assert!(e("60:40").contains("the end must be after the start"));
}
