//! `drillsim replay`: a run's record replayed into a folder, a rig's log mapped in rig
//! units, the live twin on standard input, and hostile records refused by file, line and
//! column with nothing left behind.

mod common;

use common::{recorded_run, write_parquet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn drillsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drillsim"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn replay(args: &[&str]) -> std::process::Output {
    drillsim().arg("replay").args(args).output().unwrap()
}

#[test]
fn a_runs_record_replays_into_a_folder_and_follows_as_json_lines() {
    let dir = scratch("own");
    let record = recorded_run(&dir);
    let out = dir.join("replay");
    let o = drillsim()
        .arg("replay")
        .arg(&record)
        .args(["--scenario", "fig10-observer", "--window", "6:12", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("against the recorded bit speed"), "{text}");
    for f in [
        "timeseries.csv",
        "events.csv",
        "summary.json",
        "overview.png",
        "overview.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["window"]["start_s"], 6.0);
    assert!(summary["score"]["bit_speed_rms_rad_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(summary["sources"]["voltage"], "recorded");
    let series = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header = series.lines().next().unwrap();
    assert!(header.starts_with("time_s,table_speed_rad_s,"), "{header}");
    assert!(header.ends_with(",bit_speed_rad_s"), "{header}");
    // 12 s at 100 Hz, and the header.
    assert_eq!(series.lines().count(), 1202);

    // The live twin on standard input: one JSON line per update, the same estimates.
    let mut child = drillsim()
        .args(["replay", "-", "--scenario", "fig10-observer", "--follow"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // Written from a thread: the child's output is read meanwhile, or both pipes fill.
    let mut stdin = child.stdin.take().unwrap();
    let bytes = std::fs::read(&record).unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(&bytes));
    let o = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(o.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1201);
    let row = series.lines().nth(1001).unwrap();
    let est: f64 = row.split(',').nth(8).unwrap().parse().unwrap();
    assert_eq!(lines[1000]["bit_speed_est_rad_s"].as_f64().unwrap(), est);
    assert!(lines[1000]["alarms"].is_array());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario's `[record]` names the record and its mapping once: `replay` without a
/// RECORD reads it (relative to the scenario's folder) and gives what the explicit command
/// gives; the command line's record wins; a bad entry is refused by its field; no record
/// anywhere is an error that says where to give one.
#[test]
fn the_scenarios_record_table_names_the_record() {
    let dir = scratch("table");
    let record = recorded_run(&dir);
    let show = drillsim()
        .args(["show", "fig10-observer"])
        .output()
        .unwrap();
    assert!(show.status.success());
    let base = String::from_utf8(show.stdout).unwrap();
    let scenario = dir.join("with-record.toml");
    // Relative to the scenario's folder; the own columns mapped by name, as a rig's would be.
    let map = [
        "time=time_s:s",
        "table_speed=table_speed_rad_s:rad/s",
        "current=current_a:A",
        "voltage=voltage_v:V",
        "hook_load=hook_load_n:N",
        "block_speed=block_speed_m_s:m/s",
        "bit_speed=bit_speed_rad_s:rad/s",
    ];
    let quoted: Vec<String> = map.iter().map(|m| format!("\"{m}\"")).collect();
    std::fs::write(
        &scenario,
        format!(
            "{base}\n[record]\nfile = \"run/record.csv\"\nmap = [{}]\n",
            quoted.join(", ")
        ),
    )
    .unwrap();
    let score = |out: &Path| -> serde_json::Value {
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["score"].clone()
    };
    let (a, b) = (dir.join("a"), dir.join("b"));
    let o = drillsim()
        .arg("replay")
        .arg("--scenario")
        .arg(&scenario)
        .args(["--window", "6:12", "-q", "--out"])
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = drillsim()
        .arg("replay")
        .arg(&record)
        .args(["--scenario", "fig10-observer", "--window", "6:12", "-q"])
        .args(map.iter().flat_map(|m| ["--map", m]))
        .arg("--out")
        .arg(&b)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(score(&a), score(&b));
    assert!(score(&a)["bit_speed_rms_rad_s"].as_f64().unwrap() >= 0.0);

    // The command line's record wins over the table's (here: a file that is not there).
    let o = drillsim()
        .arg("replay")
        .arg(dir.join("missing.csv"))
        .arg("--scenario")
        .arg(&scenario)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("missing.csv"), "{err}");

    // A bad entry is refused by its field, before any file is read.
    let o = drillsim()
        .arg("replay")
        .arg("--scenario")
        .arg(&scenario)
        .args(["--set", "record.map=[\"table_speed=X:furlongs\"]"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("record.map[0]"),
        "{err}"
    );

    // No record on the command line nor in the scenario.
    let o = replay(&["--scenario", "fig10-observer"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no record") && err.contains("[record]"),
        "{err}"
    );
}

#[test]
fn a_followed_stream_that_stops_mid_line_is_not_misread() {
    let mut child = drillsim()
        .args(["replay", "-", "--scenario", "fig10-observer", "--follow"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let text = "time_s,table_speed_rad_s,current_a,hook_load_n\n0,15,250,958000\n0.01,15,250,958000\n0.02,15,2";
    child
        .stdin
        .take()
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("<stdin>:4") && err.contains("no end of line"),
        "{err}"
    );
    // The two whole lines were processed and written before.
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 2);
}

#[test]
fn hostile_records_get_named_errors_and_leave_nothing() {
    let dir = scratch("hostile");
    let cases: &[(&str, &[&str], &[&str])] = &[
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n1,fast,250,900\n",
            &[],
            &["rec.csv:3", "column `RPM`", "`fast` is not a number"],
        ),
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n0,61,250,900\n",
            &[],
            &["rec.csv:3", "repeats line 2"],
        ),
        (
            "TIME,RPM,I,HKLD\n1,60,250,900\n0.5,61,250,900\n",
            &[],
            &["earlier than"],
        ),
        (
            "TIME,RPM,HKLD\n0,60,900\n",
            &[],
            &["no column `I` for current"],
        ),
        (
            "T,RPM,I,HKLD\n0,60,250,900\n",
            &[],
            &["no time column `TIME`"],
        ),
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n1,60,250\n",
            &[],
            &["rec.csv:3", "3 fields where the header has 4"],
        ),
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n1,60,250,900\n",
            &["--window", "0:30"],
            &["ends at 1 s", "before the window's end"],
        ),
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n",
            &["--map", "hook_load=HKLD:stone"],
            &["unknown unit `stone`"],
        ),
        (
            "TIME,RPM,I,HKLD\n0,60,250,900\n",
            &["--map", "hook_load=HKLD:rpm"],
            &["is an angular speed but hook_load is a force"],
        ),
    ];
    for (k, (text, extra, needles)) in cases.iter().enumerate() {
        let record = dir.join("rec.csv");
        std::fs::write(&record, text).unwrap();
        let out = dir.join(format!("out-{k}"));
        let mut args: Vec<String> = vec![
            "rec.csv".into(),
            "--scenario".into(),
            "fig10-observer".into(),
            "--map".into(),
            "time=TIME:s".into(),
            "--map".into(),
            "table_speed=RPM:rpm".into(),
            "--map".into(),
            "current=I:A".into(),
        ];
        if !extra.contains(&"--map") {
            args.extend(["--map".into(), "hook_load=HKLD:kN".into()]);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        args.extend(["--out".into(), out.display().to_string()]);
        let o = drillsim()
            .current_dir(&dir)
            .arg("replay")
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "case {k} should fail");
        for n in *needles {
            assert!(err.contains(n), "case {k}: stderr lacks '{n}': {err}");
        }
        assert!(!out.exists(), "case {k} left {}", out.display());
    }
    // Standard input without --follow, a missing file, a scenario without an observer.
    let o = replay(&["-", "--scenario", "fig10-observer"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs --follow"));
    let o = replay(&["/nonexistent/rec.csv", "--scenario", "fig10-observer"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such file"));
    std::fs::write(dir.join("rec.csv"), "time_s,table_speed_rad_s\n0,1\n").unwrap();
    let o = replay(&[dir.join("rec.csv").to_str().unwrap(), "--scenario", "fig10"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("observer.enabled"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_parquet_record_replays_like_its_csv() {
    let dir = scratch("parquet");
    let record = recorded_run(&dir);
    let run = |input: &Path, out: &str| {
        let o = drillsim()
            .arg("replay")
            .arg(input)
            .args(["--scenario", "fig10-observer", "-q", "--out"])
            .arg(dir.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(dir.join(out).join("timeseries.csv")).unwrap()
    };
    let from_csv = run(&record, "csv");
    let pq = dir.join("record.parquet");
    write_parquet(&record, &pq, false);
    assert_eq!(
        run(&pq, "parquet"),
        from_csv,
        "the same estimates, byte for byte"
    );
    // Rig types: a timestamp time (ms), an f32 hook load with a null (held).
    let pq = dir.join("rig.parquet");
    write_parquet(&record, &pq, true);
    let rig = String::from_utf8(run(&pq, "rig")).unwrap();
    assert_eq!(rig.lines().count(), 1202);
    let summary = std::fs::read_to_string(dir.join("rig/summary.json")).unwrap();
    assert!(summary.contains("\"start_s\": 0.0"), "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hostile_parquet_records_get_named_errors_and_leave_nothing() {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray};
    use std::sync::Arc;
    let dir = scratch("parquet-hostile");
    let write = |name: &str, cols: Vec<(&str, ArrayRef)>| {
        let path = dir.join(name);
        let batch = RecordBatch::try_from_iter(cols).unwrap();
        let mut f = std::fs::File::create(&path).unwrap();
        let mut w = parquet::arrow::ArrowWriter::try_new(&mut f, batch.schema(), None).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
        path
    };
    let f = |v: &[f64]| -> ArrayRef { Arc::new(Float64Array::from(v.to_vec())) };
    let good = |t: &[f64]| {
        vec![
            ("time_s", f(t)),
            ("table_speed_rad_s", f(&[15.0, 15.0, 15.0])),
            ("current_a", f(&[250.0, 250.0, 250.0])),
        ]
    };
    let mut repeat = good(&[0.0, 0.01, 0.01]);
    repeat.push(("hook_load_n", f(&[9e5, 9e5, 9e5])));
    let mut text = good(&[0.0, 0.01, 0.02]);
    text.push((
        "hook_load_n",
        Arc::new(StringArray::from(vec!["a", "b", "c"])),
    ));
    let cases = [
        (write("repeat.parquet", repeat), "repeats the row before's"),
        (
            write("nohook.parquet", good(&[0.0, 0.01, 0.02])),
            "hook load",
        ),
        (write("text.parquet", text), "channels are numbers"),
    ];
    std::fs::write(dir.join("junk.parquet"), b"not parquet at all").unwrap();
    let mut all: Vec<(PathBuf, &str)> = cases.into_iter().collect();
    all.push((dir.join("junk.parquet"), "not a readable Parquet file"));
    for (k, (path, says)) in all.iter().enumerate() {
        let out = dir.join(format!("out-{k}"));
        let o = drillsim()
            .arg("replay")
            .arg(path)
            .args(["--scenario", "fig10-observer", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "case {k} should fail");
        assert!(err.contains(says), "case {k}: stderr lacks '{says}': {err}");
        assert!(!out.exists(), "case {k} left {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
