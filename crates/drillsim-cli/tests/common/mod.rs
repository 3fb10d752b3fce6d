//! What more than one of these tests needs.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A 12 s Fig. 10 observer run's folder in `dir`, and its record.csv (drillsim's own
/// columns, with the bit speed a memory tool would record).
pub fn recorded_run(dir: &Path) -> PathBuf {
    let out = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .args(["run", "fig10-observer", "--set", "simulation.duration_s=12"])
        .args(["--set", "simulation.metrics_window_s=4", "-q", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("record.csv")
}
