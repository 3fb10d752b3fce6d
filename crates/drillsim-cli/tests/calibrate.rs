//! `drillsim calibrate` end to end: a record of a run, one field fitted, the folder's
//! files written and the calibrated scenario taken by `drillsim run`; bad arguments
//! refused with the argument named and no folder left.

use std::path::PathBuf;

mod common;
use std::process::Command;

fn drillsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drillsim"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "drillsim-cli-calibrate-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_record_is_fitted_and_the_calibrated_scenario_runs() {
    let dir = scratch("e2e");
    let run = dir.join("run");
    let ok = drillsim()
        .args(["run", "fig10-observer", "--quiet", "--out"])
        .arg(&run)
        .args([
            "--set",
            "simulation.duration_s=8",
            "--set",
            "simulation.metrics_window_s=8",
        ])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = dir.join("cal");
    let o = drillsim()
        .args(["calibrate", "fig10", "--quiet", "--record"])
        .arg(run.join("record.csv"))
        .args([
            "--set",
            "rock.friction_mu0=0.08",
            "--fit",
            "rock.friction_mu0:0.02:0.2",
            "--match",
            "surface_torque",
            "--window",
            "0:7.9",
            "--global",
            "6",
            "--stages",
            "2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "calibrated.toml",
        "calibrated-recorded.toml",
        "report.json",
        "report.md",
        "fit.csv",
        "overlay.png",
        "overlay.svg",
        "checkpoint.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // Another calibration into the same folder: refused while its checkpoint is there,
    // run with --fresh.
    let again = |fresh: bool| {
        let mut c = drillsim();
        c.args(["calibrate", "fig10", "--quiet", "--record"])
            .arg(run.join("record.csv"))
            .args([
                "--fit",
                "rock.friction_mu0:0.02:0.3",
                "--match",
                "surface_torque",
            ])
            .args([
                "--window", "0:7.9", "--global", "0", "--stages", "1", "--starts", "1",
            ])
            .arg("--out")
            .arg(dir.join("other"));
        if fresh {
            c.arg("--fresh");
        }
        c.output().unwrap()
    };
    assert!(again(false).status.success());
    let refused = drillsim()
        .args(["calibrate", "fig10", "--quiet", "--record"])
        .arg(run.join("record.csv"))
        .args([
            "--fit",
            "rock.friction_mu0:0.02:0.25",
            "--match",
            "surface_torque",
        ])
        .args([
            "--window", "0:7.9", "--global", "0", "--stages", "1", "--starts", "1",
        ])
        .arg("--out")
        .arg(dir.join("other"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--fresh"));
    assert!(again(true).status.success());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let mu0 = report["calibration"]["fields"][0]["value"]
        .as_f64()
        .unwrap();
    assert!((mu0 - 0.06).abs() < 0.003, "{mu0}");
    let ok = drillsim()
        .args([
            "run",
            "--quiet",
            "--set",
            "simulation.duration_s=1",
            "--set",
            "simulation.metrics_window_s=1",
            "--out",
        ])
        .arg(dir.join("again"))
        .arg(out.join("calibrated.toml"))
        .status()
        .unwrap();
    assert!(ok.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_arguments_name_themselves_and_leave_no_folder() {
    let dir = scratch("bad");
    let record = dir.join("r.csv");
    std::fs::write(
        &record,
        "time_s,table_speed_rad_s,surface_torque_n_m\n0,15,4000\n0.01,15,4001\n0.02,15,4002\n",
    )
    .unwrap();
    let parquet = dir.join("r.parquet");
    std::fs::write(&parquet, b"PAR1").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--fit".into(), "rock.friction_mu0".into()],
            "--fit rock.friction_mu0: expected FIELD:LO:HI",
        ),
        (
            vec![
                "--fit".into(),
                "rock.friction_mu0:0.02:0.2".into(),
                "--window".into(),
                "0:9".into(),
            ],
            "choose a window inside it",
        ),
        (
            vec![
                "--fit".into(),
                "rock.friction_mu0:0.02:0.2".into(),
                "--drive-from".into(),
                "torque".into(),
            ],
            "--drive-from torque",
        ),
        (
            vec![
                "--fit".into(),
                "rock.friction_mu0:0.02:0.2".into(),
                "--global".into(),
                "1000000000".into(),
            ],
            "--global 1000000000: must lie in [0, 100000]",
        ),
        (
            vec!["--fit".into(), "drive.stiffness_n_m_rad:1:2".into()],
            "is the drive's",
        ),
        (
            vec![
                "--fit".into(),
                "rock.friction_mu0:0.02:0.2".into(),
                "--wob-from".into(),
                "torque".into(),
            ],
            "--wob-from torque",
        ),
        (
            vec![
                "--fit".into(),
                "rock.friction_mu0:0.02:0.2".into(),
                "--wob-from".into(),
                "wob".into(),
            ],
            "--wob-from wob",
        ),
        (
            vec![
                "--fit".into(),
                "operation.wob_record.smoothing_s:0:1".into(),
                "--wob-from".into(),
                "hook_load".into(),
            ],
            "is the recorded WOB's",
        ),
    ];
    for (extra, want) in cases {
        let out = dir.join("out");
        let o = drillsim()
            .args(["calibrate", "fig10", "--quiet", "--record"])
            .arg(&record)
            .args(["--match", "surface_torque"])
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(want),
            "{extra:?}: {err}"
        );
        assert!(!out.exists(), "{extra:?} left a folder");
    }
    let o = drillsim()
        .args(["calibrate", "fig10", "--quiet", "--record"])
        .arg(&parquet)
        .args([
            "--match",
            "surface_torque",
            "--fit",
            "rock.friction_mu0:0.02:0.2",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not a readable Parquet file"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A Parquet record calibrates as its CSV does: the same report, field for field, and a
/// calibrated-recorded.toml that names the Parquet file and runs.
#[test]
fn a_parquet_record_calibrates_as_its_csv() {
    let dir = scratch("parquet");
    let csv = common::recorded_run(&dir);
    let (pq, rig) = (dir.join("record.parquet"), dir.join("rig.parquet"));
    common::write_parquet(&csv, &pq, false);
    common::write_parquet(&csv, &rig, true);
    let calibrate = |record: &std::path::Path, out: &str| {
        let o = drillsim()
            .args(["calibrate", "fig10", "--quiet", "--record"])
            .arg(record)
            .args([
                "--set",
                "rock.friction_mu0=0.08",
                "--fit",
                "rock.friction_mu0:0.02:0.2",
                "--match",
                "surface_torque",
                "--window",
                "0:11.9",
                "--global",
                "0",
                "--stages",
                "1",
                "--starts",
                "1",
                "--out",
            ])
            .arg(dir.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join(out).join("report.json")).unwrap())
                .unwrap();
        report["calibration"].clone()
    };
    let (from_csv, from_pq) = (calibrate(&csv, "csv"), calibrate(&pq, "pq"));
    // The same doubles: the same calibration.
    assert_eq!(from_csv["fields"], from_pq["fields"]);
    assert_eq!(from_csv["misfit_start"], from_pq["misfit_start"]);
    // A rig's types (millisecond timestamps, the hook load as f32 with a null): the times
    // are whole milliseconds rather than the CSV's decimal doubles, and the fit moves by
    // rounding (measured: 0.060131 against 0.060150).
    let from_rig = calibrate(&rig, "rig");
    let mu0 = |c: &serde_json::Value| c["fields"][0]["value"].as_f64().unwrap();
    assert!(
        (mu0(&from_csv) - mu0(&from_rig)).abs() < 1e-3 * mu0(&from_csv),
        "{} against {}",
        mu0(&from_rig),
        mu0(&from_csv)
    );
    let driven = std::fs::read_to_string(dir.join("pq").join("calibrated-recorded.toml")).unwrap();
    assert!(driven.contains("record.parquet"), "{driven}");
    let ok = drillsim()
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("again"))
        .arg(dir.join("pq").join("calibrated-recorded.toml"))
        .status()
        .unwrap();
    assert!(ok.success());
    let _ = std::fs::remove_dir_all(&dir);
}
