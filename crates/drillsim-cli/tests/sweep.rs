//! `drillsim sweep` and `drillsim merge`: results, failures, resumption after a kill,
//! shards, Parquet.

use std::path::{Path, PathBuf};
use std::process::Command;

fn drillsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_drillsim"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 2 × 3 grid of short LQR runs; the gains [0, 0, −1e4, 0, 0] make the loop unstable,
/// so those cases run away (fail) within a second of simulated time.
const FAILING: &str = r#"
name = "failing"
[base]
set = ["simulation.duration_s=3", "simulation.metrics_window_s=1", "drive.kind=lqr"]
[[axis]]
field = "drive.gains"
values = [[], [0.0, 0.0, -1e4, 0.0, 0.0]]
[[axis]]
field = "operation.rotary_speed_rad_s"
values = [12.0, 15.0, 18.0]
"#;

/// Twelve cases of a few seconds each: long enough to kill the sweep mid-way.
const TWELVE: &str = r#"
name = "twelve"
[base]
set = ["simulation.duration_s=40", "simulation.metrics_window_s=4"]
[[axis]]
field = "operation.wob_n"
values = [120e3, 160e3, 200e3]
[[axis]]
field = "operation.rotary_speed_rad_s"
count = 4
from = 8.0
to = 20.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    drillsim()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .args(extra)
        .output()
        .unwrap()
}

fn rows(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_failing_case_is_recorded_and_the_rest_finish() {
    let d = scratch("failing");
    let file = write(&d, "failing.toml", FAILING);
    let out = d.join("out");
    let o = sweep(&file, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&out);
    assert_eq!(rows.len(), 6);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r["case"], k);
        let unstable = k >= 3;
        assert_eq!(r["status"], if unstable { "failed" } else { "ok" }, "{r}");
        if unstable {
            let e = r["error"].as_str().unwrap();
            assert!(e.contains("ran away") && e.contains("table speed"), "{e}");
            assert!(r["ssi"].is_null());
        } else {
            assert!(r["error"].is_null() && r["ssi"].as_f64().unwrap() >= 0.0);
        }
    }
    // The CSV has the same rows, the axis values as columns.
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        &header[..5],
        [
            "case",
            "status",
            "error",
            "drive.gains",
            "operation.rotary_speed_rad_s"
        ]
    );
    assert_eq!(csv.lines().count(), 7);
}

#[test]
fn a_bad_value_fails_the_sweep_before_any_case_runs() {
    let d = scratch("bad");
    let file = write(
        &d,
        "bad.toml",
        "[[axis]]\nfield = \"operation.wob_n\"\nvalues = [1e5, -5.0]\n",
    );
    let out = d.join("out");
    let o = sweep(&file, &out, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("case 1 (operation.wob_n=-5.0)")
            && err.contains("must be a finite number > 0"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "nothing is written for a sweep that cannot run"
    );
}

#[test]
fn a_killed_sweep_resumes_and_runs_every_case_exactly_once() {
    let d = scratch("resume");
    let file = write(&d, "twelve.toml", TWELVE);
    let clean = d.join("clean");
    assert!(sweep(&file, &clean, &["--jobs", "2"]).status.success());
    // Kill a sweep with one job once some cases are on disk.
    let out = d.join("killed");
    let mut child = drillsim()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["-q", "--jobs", "1"])
        .spawn()
        .unwrap();
    let results = out.join("results.jsonl");
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&results).map_or(0, |t| t.lines().count());
        if n >= 2 {
            break;
        }
        assert!(t0.elapsed().as_secs() < 120, "no results after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let before = std::fs::read_to_string(&results).unwrap().lines().count();
    assert!(
        before < 12,
        "the sweep finished before the kill ({before} rows)"
    );
    // A write cut off by the kill (or by the machine dying) leaves a partial last line.
    use std::io::Write;
    std::fs::OpenOptions::new()
        .append(true)
        .open(&results)
        .unwrap()
        .write_all(b"{\"case\": 11, \"sta")
        .unwrap();
    // Rerun the same command: the finished cases are skipped, the rest run.
    let o = sweep(&file, &out, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = rows(&out);
    let cases: Vec<u64> = got.iter().map(|r| r["case"].as_u64().unwrap()).collect();
    assert_eq!(
        cases,
        (0..12).collect::<Vec<_>>(),
        "each case exactly once, in order"
    );
    // Identical to the clean run, byte for byte (no row holds a wall-clock figure).
    for f in ["results.jsonl", "results.csv"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(clean.join(f)).unwrap(),
            "{f}"
        );
    }
    // A changed sweep file in the same folder is an error, not a mix.
    let changed = write(&d, "twelve.toml", &TWELVE.replace("to = 20.0", "to = 22.0"));
    let o = sweep(&changed, &out, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holds the results of another sweep"), "{err}");
}

#[test]
fn merged_shards_equal_the_unsharded_sweep_and_the_parquet_reads_back() {
    let d = scratch("shards");
    let file = write(&d, "failing.toml", FAILING);
    let whole = d.join("whole");
    assert!(sweep(&file, &whole, &[]).status.success());
    let mut parts = vec![];
    for k in 1..=3 {
        let p = d.join(format!("part{k}"));
        assert!(sweep(&file, &p, &["--shard", &format!("{k}/3")])
            .status
            .success());
        assert_eq!(rows(&p).len(), 2, "shard {k}/3 has every third case");
        parts.push(p);
    }
    // Merging two of three shards is an error naming the missing cases.
    let merged = d.join("merged");
    let o = drillsim()
        .args(["merge", "-q", "--out"])
        .arg(&merged)
        .args(&parts[..2])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("have no result"));
    let o = drillsim()
        .args(["merge", "-q", "--out"])
        .arg(&merged)
        .args(&parts)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "results.jsonl",
        "results.csv",
        "results.parquet",
        "manifest.json",
    ] {
        assert_eq!(
            std::fs::read(merged.join(f)).unwrap(),
            std::fs::read(whole.join(f)).unwrap(),
            "{f}"
        );
    }
    // The Parquet file, read back with the arrow reader: the rows of the JSON lines.
    use arrow_array::cast::AsArray;
    use arrow_array::Array;
    let f = std::fs::File::open(whole.join("results.parquet")).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
    let batch = arrow_select_concat(&batches);
    let want = rows(&whole);
    assert_eq!(batch.num_rows(), want.len());
    let case = batch
        .column_by_name("case")
        .unwrap()
        .as_primitive::<arrow_array::types::Int64Type>();
    let status = batch.column_by_name("status").unwrap().as_string::<i32>();
    let speed = batch
        .column_by_name("operation.rotary_speed_rad_s")
        .unwrap()
        .as_primitive::<arrow_array::types::Float64Type>();
    let ssi = batch
        .column_by_name("ssi")
        .unwrap()
        .as_primitive::<arrow_array::types::Float64Type>();
    for (i, r) in want.iter().enumerate() {
        assert_eq!(case.value(i) as u64, r["case"].as_u64().unwrap());
        assert_eq!(status.value(i), r["status"].as_str().unwrap());
        assert_eq!(
            speed.value(i),
            r["operation.rotary_speed_rad_s"].as_f64().unwrap()
        );
        match r["ssi"].as_f64() {
            Some(v) => assert_eq!(ssi.value(i), v),
            None => assert!(ssi.is_null(i)),
        }
    }
}

/// The batches of a small file: one row group, so one batch.
fn arrow_select_concat(batches: &[arrow_array::RecordBatch]) -> arrow_array::RecordBatch {
    assert_eq!(batches.len(), 1);
    batches[0].clone()
}

#[test]
fn the_slurm_recipe_runs_the_shards_and_merges_them() {
    // deploy/slurm/sweep-array.sh as Slurm runs it (one task per shard, the task's id and
    // the array's size in the environment), then deploy/slurm/merge.sh.
    let d = scratch("slurm");
    let file = write(&d, "failing.toml", FAILING);
    let whole = d.join("whole");
    assert!(sweep(&file, &whole, &[]).status.success());
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_drillsim"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let results = d.join("results");
    for k in 1..=3 {
        let o = Command::new("bash")
            .arg(root.join("deploy/slurm/sweep-array.sh"))
            .arg(&file)
            .arg(&results)
            .env("PATH", &path)
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "task {k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let o = Command::new("bash")
        .arg(root.join("deploy/slurm/merge.sh"))
        .arg(&file)
        .arg(&results)
        .env("PATH", &path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "merge: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read(results.join("merged/results.csv")).unwrap(),
        std::fs::read(whole.join("results.csv")).unwrap()
    );
    assert!(results.join("merged/bit_speed_against_axis.png").exists());
}
