//! The command line: bad input gives a named error, a non-zero exit and no output files;
//! a good run writes readable files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn drillsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drillsim"))
}

fn scratch(name: &str) -> PathBuf {
    let d = scratch_path(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The scratch folder's path, as it is.
fn scratch_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("drillsim-test-{}-{name}", std::process::id()))
}

/// Runs `drillsim run` with `args`; expects failure with every `needles` in stderr, and no output.
fn rejects(args: &[&str], needles: &[&str]) {
    let out = scratch(&format!(
        "bad-{}",
        args.join("_").replace(['/', '=', '.'], "-")
    ));
    let o = drillsim()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks '{n}': {err}");
    }
    assert!(!out.exists(), "{args:?} left output in {}", out.display());
}

#[test]
fn validation_errors_name_field_value_and_range() {
    rejects(
        &["--set", "string.collar.length_m=-5"],
        &["string.collar.length_m", "-5", "> 0"],
    );
    rejects(
        &["--set", "string.pipe.inner_diameter_m=0.2"],
        &[
            "string.pipe.inner_diameter_m",
            "0.2",
            "less than string.pipe.outer_diameter_m",
        ],
    );
    rejects(
        &["--set", "string.pipe.segments=0"],
        &["string.pipe.segments", "0", "from 1 to 2000"],
    );
    rejects(
        &["--set", "operation.wob_n=nan"],
        &["operation.wob_n", "NaN", "finite"],
    );
    rejects(
        &["--set", "operation.wobb=1"],
        &["unknown key 'wobb'", "wob_n"],
    );
    rejects(
        &["--set", "simulation.rtol=1"],
        &["simulation.rtol", "[1e-12, 0.01]"],
    );
    rejects(
        &["--set", "operation.rotary_speed_rad_s=0"],
        &["operation.rotary_speed_rad_s", "(0, 200]"],
    );
    rejects(
        &["--preset", "paper-texts"],
        &["unknown preset", "paper-frequencies"],
    );
}

#[test]
fn file_errors_are_named() {
    let dir = scratch("files");
    std::fs::create_dir_all(&dir).unwrap();
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, "[operation]\nwob = 150e3\n").unwrap();
    rejects(
        &[typo.to_str().unwrap()],
        &["typo.toml", "unknown field `wob`", "wob_n"],
    );
    let corrupt = dir.join("corrupt.toml");
    std::fs::write(&corrupt, "[operation\nwob_n = 1\n").unwrap();
    rejects(&[corrupt.to_str().unwrap()], &["corrupt.toml", "line 1"]);
    let wrong_type = dir.join("type.toml");
    std::fs::write(&wrong_type, "[string.pipe]\nsegments = \"ten\"\n").unwrap();
    rejects(&[wrong_type.to_str().unwrap()], &["type.toml", "segments"]);
    rejects(
        &[dir.join("missing.toml").to_str().unwrap()],
        &["cannot read scenario file", "missing.toml"],
    );
}

#[test]
fn short_run_writes_readable_outputs() {
    let out = scratch("run");
    let o = drillsim()
        .args([
            "run",
            "scenarios/fig10.toml",
            "--set",
            "simulation.duration_s=3",
            "--set",
            "simulation.metrics_window_s=1",
            "-q",
            "--out",
        ])
        .arg(&out)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("time_s,table_speed_rad_s,bit_speed_rad_s"));
    assert_eq!(
        header.split(',').count(),
        drillsim::sim::NCOL_WITHOUT_OBSERVER
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 301, "3 s at 0.01 s, both ends included");
    for r in &rows {
        for v in r.split(',') {
            let x: f64 = v.parse().unwrap();
            assert!(x.is_finite());
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "stick_slip",
        "ssi",
        "bit_bounce",
        "lift_offs",
        "bit_speed_min_rad_s",
        "bit_speed_max_rad_s",
        "bit_speed_mean_rad_s",
        "mean_rop_m_s",
    ] {
        assert!(
            summary["metrics"].get(key).is_some(),
            "metrics.{key} missing"
        );
    }
    for key in [
        "steps",
        "rhs_evals",
        "wall_s",
        "simulated_s",
        "real_time_factor",
    ] {
        assert!(summary["solver"].get(key).is_some(), "solver.{key} missing");
    }
    assert_eq!(summary["scenario"]["simulation"]["duration_s"], 3.0);
    assert_png(&out.join("overview.png"));
    assert!(std::fs::read_to_string(out.join("overview.svg"))
        .unwrap()
        .contains("<svg"));
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

fn assert_png(p: &Path) {
    let bytes = std::fs::read(p).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000, "plot suspiciously small");
}

#[test]
fn graph_prints_dot_and_help_explains_flags() {
    let o = drillsim()
        .args([
            "graph",
            "--set",
            "string.pipe.segments=2",
            "--set",
            "string.collar.segments=2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let dot = String::from_utf8(o.stdout).unwrap();
    assert!(dot.starts_with("digraph"));
    assert!(
        dot.contains("bit-rock torque")
            && dot.contains("derrick spring")
            && dot.contains("armature inductance")
    );
    let o = drillsim().args(["run", "--help"]).output().unwrap();
    let help = String::from_utf8(o.stdout).unwrap();
    for flag in ["--out", "--preset", "--set", "--quiet", "SCENARIO"] {
        assert!(help.contains(flag), "run --help lacks {flag}");
    }
}

#[test]
fn scenario_file_is_the_default() {
    let file = drillsim::scenario::Scenario::from_file(
        &Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenarios/fig10.toml"),
    )
    .unwrap();
    assert_eq!(file, drillsim::scenario::Scenario::default());
}

#[test]
fn analysis_commands_print_json_in_the_documented_shape() {
    let o = drillsim()
        .args(["modes", "scenarios/table-c1.toml", "--json"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["axial_off_bottom", "torsional", "axial_on_bottom"] {
        let w: Vec<f64> = serde_json::from_value(v[key].clone()).unwrap();
        assert!(
            w.len() >= 8 && w.windows(2).all(|p| p[0] <= p[1]),
            "{key}: {w:?}"
        );
    }
    let o = drillsim()
        .args(["lqr", "--depths", "2200,4200", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.len(), 2);
    assert_eq!(v[1]["depth_m"], 4200.0);
    assert_eq!(v[1]["gains"].as_array().unwrap().len(), 5);
    assert_eq!(v[1]["closed_loop_poles"].as_array().unwrap().len(), 5);
    let o = drillsim()
        .args(["lqr", "--depths", "1000:5000:250", "--json"])
        .output()
        .unwrap();
    assert_eq!(
        serde_json::from_slice::<Vec<serde_json::Value>>(&o.stdout)
            .unwrap()
            .len(),
        17
    );
    let o = drillsim()
        .args(["stability", "--omega", "15", "--wob", "175e3", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["stable"], false);
    for bad in ["5000:1000:250", "a,b", "1:2", "-5"] {
        let o = drillsim()
            .args(["lqr", &format!("--depths={bad}")])
            .output()
            .unwrap();
        assert!(!o.status.success(), "--depths {bad} should fail");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--depths"),
            "{bad}"
        );
    }
    let o = drillsim()
        .args(["stability", "--omega=-3"])
        .output()
        .unwrap();
    assert!(
        !o.status.success()
            && String::from_utf8_lossy(&o.stderr).contains("operation.rotary_speed_rad_s")
    );
}

#[test]
fn analysis_outputs_are_written() {
    let out = scratch("analysis");
    for args in [
        vec!["modes", "--out"],
        vec!["lqr", "--depths", "2000:3000:500", "--out"],
        vec!["stability", "--out"],
    ] {
        let o = drillsim().args(&args).arg(&out).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    for f in [
        "mode_shapes.csv",
        "modes.json",
        "torsional.png",
        "axial_off_bottom.svg",
        "lqr_gains.csv",
        "lqr_gains.png",
        "stability.json",
        "eigenvalues.csv",
        "unstable_modes.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    assert_png(&out.join("lqr_gains.png"));
}

#[test]
fn scan_and_compare_commands() {
    let o = drillsim()
        .args([
            "scan",
            "drive.stiffness_n_m_rad",
            "1000,1300,2000",
            "--set",
            "drive.kind=strs",
            "--set",
            "operation.rotary_speed_rad_s=24",
            "--json",
            "--out",
        ])
        .arg(scratch("scan"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    let stable: Vec<bool> = v
        .iter()
        .map(|r| r["linear_stable"].as_bool().unwrap())
        .collect();
    assert_eq!(stable, [false, true, false], "{v:?}");
    // A one-axis sweep: the sweep's files.
    let csv = std::fs::read_to_string(scratch_path("scan").join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    // A step that would give more values than a sweep may have is an error, not an empty
    // table (it was: the count wrapped).
    let o = drillsim()
        .args(["scan", "operation.wob_n", "1000:2000:1e-300", "--out"])
        .arg(scratch("scan-huge"))
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("has more than"));
    let o = drillsim()
        .args(["lqr", "--depths", "1000:2000:1e-300"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("1.000e303 points; at most 10000") && err.len() < 200,
        "{err}"
    );
    let o = drillsim()
        .args(["scan", "no.such.field", "1,2"])
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("unknown key 'no'"));
    let out = scratch("compare");
    let o = drillsim()
        .args([
            "compare",
            "fig10",
            "fig13",
            "--set",
            "simulation.duration_s=5",
            "--set",
            "simulation.metrics_window_s=2",
            "--out",
        ])
        .arg(&out)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert_png(&out.join("compare.png"));
    let o = drillsim()
        .args(["compare", "no-such-scenario"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("no-such-scenario"));
}

#[test]
fn threshold_command() {
    let out = scratch("threshold");
    let o = drillsim()
        .args([
            "threshold",
            "--wob",
            "100e3,175e3",
            "--drives",
            "conventional,lqr",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.len(), 4);
    assert_eq!(v[0]["drive"], "conventional");
    assert!(v[1]["threshold"]["threshold"].as_f64().unwrap() > 40.0);
    assert!(v[3]["threshold"]["threshold"].as_f64().unwrap() < 15.0);
    for f in ["threshold.csv", "threshold.json", "threshold.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert_png(&out.join("threshold.png"));
    for bad in [
        vec!["--omega", "5"],
        vec!["--criterion", "fast"],
        vec!["--drives", "pid"],
        vec!["--wob", "x"],
    ] {
        let o = drillsim()
            .arg("threshold")
            .args(&bad)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{bad:?} should fail");
    }
}

#[test]
fn torque_drag_command() {
    let out = scratch("torque-drag");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let o = drillsim()
        .args([
            "torque-drag",
            "scenarios/j-well.toml",
            "--step-m",
            "250",
            "--out",
        ])
        .arg(&out)
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for op in [
        "rotating-on-bottom",
        "rotating-off-bottom",
        "tripping-in",
        "tripping-out",
    ] {
        assert!(stdout.contains(op), "the table lacks {op}: {stdout}");
    }
    for f in [
        "torque_drag.csv",
        "torque_drag_profile.csv",
        "torque_drag.json",
        "torque_drag.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert_png(&out.join("torque_drag.png"));
    // Bit depths 160 (the collars), 410, …, 2410 and TD 2500: 11; × 4 factors × 4 operations.
    let mut r = csv::Reader::from_path(out.join("torque_drag.csv")).unwrap();
    assert_eq!(
        r.headers().unwrap(),
        vec![
            "friction_factor",
            "operation",
            "bit_md_m",
            "hook_load_n",
            "surface_torque_n_m"
        ]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 11 * 4 * 4);
    for row in &rows {
        for k in [0, 2, 3, 4] {
            assert!(row[k].parse::<f64>().unwrap().is_finite(), "{row:?}");
        }
    }
    let depths: Vec<f64> = rows[..11].iter().map(|r| r[2].parse().unwrap()).collect();
    assert_eq!(depths[0], 160.0);
    assert_eq!(depths[10], 2500.0);
    let mut p = csv::Reader::from_path(out.join("torque_drag_profile.csv")).unwrap();
    assert_eq!(
        p.headers().unwrap(),
        vec![
            "md_m",
            "operation",
            "tension_n",
            "torque_n_m",
            "normal_force_n_m"
        ]
    );
    assert!(p.records().count() > 4 * 10);
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("torque_drag.json")).unwrap()).unwrap();
    assert_eq!(v["torque_drag"]["curves"].as_array().unwrap().len(), 16);
    // Every flag is in --help.
    let o = drillsim().args(["torque-drag", "--help"]).output().unwrap();
    let help = String::from_utf8(o.stdout).unwrap();
    for flag in [
        "--friction",
        "--cased-friction",
        "--step-m",
        "--out",
        "--set",
        "--preset",
        "--json",
        "SCENARIO",
    ] {
        assert!(help.contains(flag), "torque-drag --help lacks {flag}");
    }
    // Bad values are refused naming the flag, the value and the range, and write nothing.
    let bad_out = scratch("torque-drag-bad");
    for (args, needles) in [
        (vec!["--friction", "1.5"], vec!["--friction", "1.5", "0–1"]),
        (vec!["--friction", ""], vec!["--friction", "empty"]),
        (vec!["--friction", "0.2,x"], vec!["--friction", "'x'"]),
        (
            vec!["--cased-friction=-0.1"],
            vec!["--cased-friction", "-0.1", "0–1"],
        ),
        (vec!["--step-m", "0"], vec!["--step-m", "0", "(0, ∞) m"]),
        (vec!["--step-m", "NaN"], vec!["--step-m", "NaN"]),
        (vec!["--step-m", "0.0001"], vec!["--step-m", "100000"]),
    ] {
        let o = drillsim()
            .arg("torque-drag")
            .args(&args)
            .arg("--out")
            .arg(&bad_out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        for n in needles {
            assert!(err.contains(n), "{args:?}: stderr lacks '{n}': {err}");
        }
        assert!(!bad_out.exists(), "{args:?} left output");
    }
}

#[test]
fn an_operation_writes_its_events() {
    let out = scratch("events");
    let o = drillsim()
        .args([
            "run",
            "scenarios/mitigate-rpm.toml",
            "--set",
            "simulation.duration_s=3",
            "--set",
            "simulation.metrics_window_s=1",
            "--set",
            "schedule[0].at_s=1",
            "--set",
            "schedule[0].ramp_s=1.5",
            "-q",
            "--out",
        ])
        .arg(&out)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let lines: Vec<&str> = events.lines().collect();
    assert_eq!(lines[0], "time_s,kind,detail");
    assert!(
        lines.contains(&"1,schedule,rotary speed up: rotary speed → 90 rad/s over 1.5 s"),
        "{events}"
    );
    assert!(
        lines.contains(&"2.5,ramp-end,set point reached"),
        "{events}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["operation"]["events"]["schedule"], 1);
    // A --set on a list entry past its end names the list's length.
    let o = drillsim()
        .args([
            "show",
            "scenarios/mitigate-rpm.toml",
            "--set",
            "schedule[3].at_s=1",
        ])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("has 1 entries; index 3"), "{err}");
}

#[test]
fn threshold_searches_a_schedule_field_only_in_simulation() {
    let o = drillsim()
        .args([
            "threshold",
            "scenarios/mitigate-rpm.toml",
            "--vary",
            "schedule[0].rotary_speed_rad_s",
            "--wob",
            "175e3",
        ])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--criterion simulated"), "{err}");
}

#[test]
fn hostile_inputs_get_named_errors_and_leave_nothing() {
    let dir = scratch("hostile");
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    // An empty file is a mistake, not the default; the message says how to get it.
    rejects(
        &[&file("empty.toml", "  \n")],
        &["empty.toml", "the file is empty", "drillsim show"],
    );
    // No size cap was read from /dev/zero without end.
    #[cfg(unix)]
    rejects(&["/dev/zero"], &["/dev/zero", "larger than 1048576 bytes"]);
    rejects(&[&file("bytes.toml", "\u{0}\u{0}\n")], &["bytes.toml"]);
    // A number TOML cannot hold is said to be one, not "invalid type: string".
    rejects(
        &["--set", "operation.wob_n=1e400"],
        &["'1e400' is not a finite number"],
    );
    // Huge values are echoed short, and have physical bounds.
    rejects(
        &["--set", "string.depth_m=1e308"],
        &["string.depth_m = 1e308", "at most 15000 m"],
    );
    rejects(
        &["--set", "string.kelly.outer_diameter_m=10.5"],
        &["string.kelly.outer_diameter_m = 10.5", "at most 1 m"],
    );
    // What the model cannot represent: a WOB above the hanging weight, no gravity,
    // negative friction shape parameters, a stick band wider than any rotary speed.
    rejects(
        &["--set", "operation.wob_n=2e6"],
        &[
            "operation.wob_n = 2000000",
            "weight of the string below the hook (1000628 N",
        ],
    );
    rejects(
        &["--set", "well.gravity_m_s2=0"],
        &["well.gravity_m_s2 = 0"],
    );
    rejects(
        &["--set", "rock.friction_alpha=-1"],
        &["rock.friction_alpha = -1"],
    );
    rejects(
        &["--set", "rock.friction_nu=-0.1"],
        &["rock.friction_nu = -0.1"],
    );
    // A stick band of 10⁶ rad/s (the bit ran away at 25 µs).
    rejects(
        &["--set", "rock.rop_c1=1e-12"],
        &[
            "rock.rop_c1 = 1e-12",
            "4.715e6 rad/s",
            "C1 must be at least 2 |C2| / (WOB √200) = 1.535e-10",
        ],
    );
    rejects(
        &["--set", "rock.stick_speed_rad_s=1e6"],
        &[
            "rock.stick_speed_rad_s = 1000000",
            "must be at most 200 rad/s",
        ],
    );
    // A 30 000-element list (an argument near the OS limit) is not echoed whole.
    let huge = format!("operation.wob_n=[{}]", vec!["1"; 30_000].join(","));
    let o = drillsim()
        .args(["run", "-q", "--set", &huge])
        .output()
        .unwrap();
    assert!(
        !o.status.success() && o.stderr.len() < 2000,
        "{} bytes",
        o.stderr.len()
    );
    // The rotary speed in rpm, one of the two keys.
    let both = file(
        "both.toml",
        "[operation]\nrotary_speed_rpm = 120\nrotary_speed_rad_s = 3\n",
    );
    rejects(
        &[&both],
        &[
            "both.toml",
            "rotary_speed_rad_s or rotary_speed_rpm, not both",
        ],
    );
    let rpm = file(
        "rpm.toml",
        "[operation]\nrotary_speed_rpm = 120\n[string.collar]\nlength_m = 150.0\n",
    );
    let o = drillsim().args(["show", &rpm]).output().unwrap();
    let shown = String::from_utf8_lossy(&o.stdout);
    assert!(
        shown.contains("rotary_speed_rad_s = 12.566370614359172"),
        "{shown}"
    );
    // A partial section keeps the other defaults.
    assert!(
        shown.contains("length_m = 150.0\nouter_diameter_m = 0.171"),
        "{shown}"
    );
    // The threshold's tolerance is bounded (1e-15 looped for ever), and --drives takes a
    // name, not TOML.
    let o = drillsim()
        .args([
            "threshold",
            "--wob",
            "175e3",
            "--tolerance",
            "1e-15",
            "--out",
        ])
        .arg(dir.join("t1"))
        .output()
        .unwrap();
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("tolerance = 1e-15")
    );
    let o = drillsim()
        .args([
            "threshold",
            "--wob",
            "175e3",
            "--drives",
            "strs\"\nstiffness_n_m_rad = 5e3\n#",
            "--out",
        ])
        .arg(dir.join("t2"))
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("unknown drive"));
    assert!(!dir.join("t1").exists() && !dir.join("t2").exists());
}

#[test]
fn a_changed_run_writes_beside_the_unchanged_one_and_names_are_safe() {
    // From a folder without scenarios/: the built-in scenarios, and out/<name>-changed-…
    // for a run changed by --set, whose header says so.
    let dir = scratch("names");
    std::fs::create_dir_all(&dir).unwrap();
    let short = [
        "--set",
        "simulation.duration_s=1",
        "--set",
        "simulation.metrics_window_s=0.5",
    ];
    let o = drillsim()
        .arg("run")
        .arg("fig11")
        .args(short)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let head = String::from_utf8_lossy(&o.stdout);
    assert!(
        head.contains("[changed: simulation.duration_s=1, simulation.metrics_window_s=0.5]"),
        "{head}"
    );
    let made: Vec<String> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(made.len(), 1);
    assert!(made[0].starts_with("fig11-changed-"), "{made:?}");
    // A name that climbs out of out/ stays inside it.
    std::fs::write(dir.join("climb.toml"), "name = \"../../../x\"\n").unwrap();
    let o = drillsim()
        .args(["run", "climb.toml", "-q"])
        .args(short)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("x").exists() && !dir.parent().unwrap().join("x").exists());
    assert!(std::fs::read_dir(dir.join("out")).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with("x-changed-")));
}

/// Every scenario of `scenarios/` is built into the binary (README: "Every scenario of
/// `scenarios/` is built in"): `drillsim show NAME` from a folder without the files gives
/// the file's scenario.
#[test]
fn every_scenario_file_is_built_in() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let empty = std::env::temp_dir().join(format!("drillsim-builtin-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let out = drillsim()
            .current_dir(&empty)
            .args(["show", &name])
            .output()
            .unwrap();
        assert!(out.status.success(), "{name} is not built in");
        let shown: toml::Value = toml::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
        let file: toml::Value = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(shown.get("name"), file.get("name"), "{name}");
    }
    std::fs::remove_dir_all(&empty).unwrap();
}

/// A recorded drive whose record is no Parquet file, though named so, is refused by the
/// field, before anything is written (the library reads Parquet with the CLI's feature on).
#[test]
fn a_junk_parquet_drive_record_is_refused_by_name() {
    let dir = scratch("junk-parquet");
    std::fs::create_dir_all(&dir).unwrap();
    let junk = dir.join("rig.parquet");
    std::fs::write(&junk, b"PAR1 this is not a Parquet file").unwrap();
    let record = format!("drive.record={:?}", junk.display().to_string());
    rejects(
        &[
            "fig10",
            "--set",
            "drive.kind=\"recorded\"",
            "--set",
            "drive.imposes=\"surface_torque\"",
            "--set",
            &record,
            "--set",
            "drive.map=[\"time=time_s:s\", \"surface_torque=drive_torque_n_m:N.m\"]",
        ],
        &[
            "drive.record = ",
            "rig.parquet",
            "not a readable Parquet file",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}
