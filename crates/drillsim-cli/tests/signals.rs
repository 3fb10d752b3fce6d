//! Real signals sent to a running `drillsim run`: SIGTERM while it writes its files leaves
//! the previous complete set or the new complete set, never a mix or a temporary file; SIGINT
//! during the simulation leaves nothing.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const FILES: [&str; 5] = [
    "timeseries.csv",
    "events.csv",
    "summary.json",
    "overview.svg",
    "overview.png",
];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("drillsim-signal-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `drillsim run` of Fig. 10 for `duration` s with a fine output interval (a 40 MB CSV at 20 s).
fn start(out: &Path, duration: f64) -> Child {
    Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .args(["run", "-q", "--out"])
        .arg(out)
        .args([
            "--set",
            "simulation.output_interval_s=2e-4",
            "--set",
            "simulation.metrics_window_s=5",
            "--set",
            &format!("simulation.duration_s={duration}"),
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on a child this test started and has not reaped.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(".tmp-"))
                .collect()
        })
        .unwrap_or_default()
}

fn read_set(dir: &Path) -> Vec<Vec<u8>> {
    FILES
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}")))
        .collect()
}

/// The simulated duration a whole set describes; panics on a partial or mixed set.
fn duration_of(set: &[Vec<u8>]) -> f64 {
    let summary: serde_json::Value = serde_json::from_slice(&set[2]).expect("summary.json whole");
    let duration = summary["scenario"]["simulation"]["duration_s"]
        .as_f64()
        .unwrap();
    let csv = std::str::from_utf8(&set[0]).unwrap();
    assert!(csv.ends_with('\n'), "timeseries.csv is cut");
    let last_time: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (last_time - duration).abs() < 1e-9,
        "timeseries.csv ends at {last_time} s, summary.json says {duration} s: a mixed set"
    );
    assert!(String::from_utf8_lossy(&set[3])
        .trim_end()
        .ends_with("</svg>"));
    assert!(
        set[4].ends_with(&[0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82]),
        "PNG is cut"
    );
    duration
}

#[test]
fn sigterm_while_writing_leaves_the_old_set_or_the_new_one() {
    let dir = scratch("write");
    assert!(start(&dir, 10.0).wait().unwrap().success());
    let old = read_set(&dir);
    assert_eq!(duration_of(&old), 10.0);
    // The write phase lasts tens of milliseconds: poll for its temporaries and signal then.
    let mut interrupted_while_writing = 0;
    for _attempt in 0..20 {
        let mut child = start(&dir, 20.0);
        let began = Instant::now();
        let mut seen = false;
        while began.elapsed() < Duration::from_secs(60) {
            if !temporaries(&dir).is_empty() {
                seen = true;
                signal(&child, libc::SIGTERM);
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        let status = child.wait().unwrap();
        assert!(temporaries(&dir).is_empty(), "left {:?}", temporaries(&dir));
        let now = read_set(&dir);
        let d = duration_of(&now);
        if d == 10.0 {
            assert!(now == old, "the old set changed");
        } else {
            assert_eq!(d, 20.0, "a set of neither run");
        }
        if seen && status.code() == Some(128 + libc::SIGTERM) {
            interrupted_while_writing += 1;
            if interrupted_while_writing == 3 {
                break;
            }
        }
        // Back to the old set for the next attempt.
        for (f, bytes) in FILES.iter().zip(&old) {
            std::fs::write(dir.join(f), bytes).unwrap();
        }
    }
    assert!(
        interrupted_while_writing > 0,
        "no attempt was interrupted in its write phase: the test proved nothing"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sigint_during_the_simulation_leaves_nothing() {
    let dir = scratch("run");
    let child = start(&dir, 300.0);
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, libc::SIGINT);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(128 + libc::SIGINT));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interrupted by SIGINT"), "{err}");
    assert!(!dir.exists(), "the run's folder is left");
}
