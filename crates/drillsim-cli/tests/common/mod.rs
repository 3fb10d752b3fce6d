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

/// The CSV record as a Parquet file: the same columns as f64, or with the time as a
/// millisecond timestamp and the hook load as f32 with a null.
#[allow(dead_code)] // not every test binary that shares this module writes one
pub fn write_parquet(csv: &Path, path: &Path, rig_types: bool) {
    use arrow_array::{
        ArrayRef, Float32Array, Float64Array, RecordBatch, TimestampMillisecondArray,
    };
    use std::sync::Arc;
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let mut fields: Vec<(String, ArrayRef)> = vec![];
    for (k, name) in header.iter().enumerate() {
        let array: ArrayRef = match (rig_types, *name) {
            (true, "time_s") => Arc::new(TimestampMillisecondArray::from(
                col(k)
                    .iter()
                    .map(|t| 1_797_000_000_000 + (t * 1000.0).round() as i64)
                    .collect::<Vec<_>>(),
            )),
            (true, "hook_load_n") => Arc::new(Float32Array::from(
                col(k)
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (i != 50).then_some(*v as f32))
                    .collect::<Vec<_>>(),
            )),
            _ => Arc::new(Float64Array::from(col(k))),
        };
        fields.push((name.to_string(), array));
    }
    let batch = RecordBatch::try_from_iter(fields).unwrap();
    let mut file = std::fs::File::create(path).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(&mut file, batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}
