//! A Parquet record read batch by batch into samples, by the CSV reader's rules: the same
//! mapping, time column defaults, missing values as NaN, strictly increasing times, errors
//! naming the file, the row (as the CSV reader's line) and the column. Behind the
//! `parquet` feature (the CLI's), since Arrow is a large build the Python module does not
//! need.

use super::reader::RecordError;
use super::{own_column, Mapping, RecordChannel, Sample, CHANNELS, DEFAULT_TIME_COLUMNS};
use arrow_array::{Array, RecordBatch};
use arrow_schema::{DataType, TimeUnit};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use std::path::Path;

/// An error about the file as a whole.
fn whole(file: &str, message: String) -> RecordError {
    RecordError::Line {
        file: file.to_string(),
        line: 0,
        column: None,
        message,
    }
}

/// A Parquet record being read.
pub struct ParquetRecord {
    file: String,
    batches: ParquetRecordBatchReader,
    batch: Option<RecordBatch>,
    row: usize,
    /// Rows before the current batch.
    offset: u64,
    time_column: String,
    time_factor: f64,
    /// (column name, channel index, SI factor).
    columns: Vec<(String, usize, f64)>,
    mapping: Mapping,
    last: Option<f64>,
    /// The first timestamp in its column's unit, for a timestamp time column (subtracted as
    /// an integer: seconds since 1970 as a float would lose the microseconds).
    origin: Option<i64>,
}

impl ParquetRecord {
    /// Opens `path` and finds the mapped columns (no mapping: drillsim's own).
    pub fn open(path: &Path, mapping: &Mapping) -> Result<ParquetRecord, RecordError> {
        let file = path.display().to_string();
        let f = std::fs::File::open(path).map_err(|source| RecordError::Io {
            file: file.clone(),
            source,
        })?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(f)
            .map_err(|e| whole(&file, format!("not a readable Parquet file: {e}")))?;
        let names: Vec<String> = builder
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let found = names.join(", ");
        let has = |n: &str| names.iter().any(|x| x == n);
        let mapping = if mapping.channels.is_empty() && mapping.time.column.is_none() {
            let own: Vec<RecordChannel> = RecordChannel::ALL
                .into_iter()
                .filter(|&c| has(&own_column(c)))
                .collect();
            if own.is_empty() || !has("time_s") {
                return Err(whole(&file, format!("no mapping given and the columns are not drillsim's own record's (time_s, table_speed_rad_s, …; found: {found}): map them with --map")));
            }
            Mapping::own(&own)
        } else {
            mapping.clone()
        };
        let time_column = match &mapping.time.column {
            Some(c) if has(c) => c.clone(),
            Some(c) => {
                return Err(whole(
                    &file,
                    format!("no time column `{c}` (columns: {found})"),
                ))
            }
            None => DEFAULT_TIME_COLUMNS
                .iter()
                .find(|c| has(c))
                .map(|c| c.to_string())
                .ok_or_else(|| whole(&file, format!("no time column: none is called {} (columns: {found}); name it with --map time=COLUMN:UNIT", DEFAULT_TIME_COLUMNS.join(", "))))?,
        };
        let mut columns = vec![];
        for c in &mapping.channels {
            if !has(&c.column) {
                return Err(whole(
                    &file,
                    format!(
                        "no column `{}` for {} (columns: {found})",
                        c.column,
                        c.channel.name()
                    ),
                ));
            }
            columns.push((c.column.clone(), c.channel.index(), c.unit.factor));
        }
        let batches = builder
            .with_batch_size(8192)
            .build()
            .map_err(|e| whole(&file, e.to_string()))?;
        Ok(ParquetRecord {
            file,
            batches,
            batch: None,
            row: 0,
            offset: 0,
            time_column,
            time_factor: mapping.time.unit.factor,
            columns,
            mapping,
            last: None,
            origin: None,
        })
    }

    /// The mapping read.
    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    /// The row of the last sample read (1-based; 0 before the first), as the CSV reader's
    /// line.
    pub fn line(&self) -> u64 {
        self.offset + self.row as u64
    }

    /// The time column's name.
    pub fn time_column(&self) -> &str {
        &self.time_column
    }

    /// The next sample; false at the end.
    pub fn next_sample(&mut self, out: &mut Sample) -> Result<bool, RecordError> {
        loop {
            if let Some(b) = &self.batch {
                if self.row < b.num_rows() {
                    break;
                }
                self.offset += b.num_rows() as u64;
            }
            match self.batches.next() {
                None => return Ok(false),
                Some(b) => {
                    self.batch = Some(b.map_err(|e| whole(&self.file, e.to_string()))?);
                    self.row = 0;
                }
            }
        }
        let b = self.batch.as_ref().expect("a batch");
        let k = self.row;
        let line = self.offset + k as u64 + 1;
        let err = |column: &str, message: String| RecordError::Line {
            file: self.file.clone(),
            line,
            column: Some(column.to_string()),
            message,
        };
        let tcol = b.column_by_name(&self.time_column).expect("found at open");
        let t = match value(tcol.as_ref(), k) {
            Value::Number(v) if v.is_finite() => v * self.time_factor,
            Value::Stamp(v, scale) => (v - *self.origin.get_or_insert(v)) as f64 * scale,
            Value::Missing | Value::Number(_) => {
                return Err(err(
                    &self.time_column,
                    "no time (null or not finite)".into(),
                ))
            }
            Value::Unsupported(ty) => {
                return Err(err(
                    &self.time_column,
                    format!("a {ty} column; times are numbers or timestamps"),
                ))
            }
        };
        if let Some(prev) = self.last {
            if t <= prev {
                let how = if t == prev {
                    "repeats"
                } else {
                    "is earlier than"
                };
                return Err(err(
                    &self.time_column,
                    format!("time {t} s {how} the row before's ({prev} s): times must increase"),
                ));
            }
        }
        self.last = Some(t);
        out.t = t;
        out.values = [f64::NAN; CHANNELS];
        for (name, ch, factor) in &self.columns {
            let col = b.column_by_name(name).expect("found at open");
            match value(col.as_ref(), k) {
                // LAS's null, as the CSV reader reads it.
                Value::Number(-999.25) => {}
                Value::Number(v) if (v * factor).is_finite() => out.values[*ch] = v * factor,
                Value::Number(v) if v.is_nan() => {}
                Value::Missing => {}
                Value::Number(v) => return Err(err(name, format!("{v} is not a finite number"))),
                Value::Stamp(..) | Value::Unsupported(_) => {
                    return Err(err(
                        name,
                        format!("a {} column; channels are numbers", col.data_type()),
                    ))
                }
            }
        }
        self.row += 1;
        Ok(true)
    }
}

enum Value {
    Number(f64),
    /// A timestamp: its value and the seconds per unit.
    Stamp(i64, f64),
    Missing,
    Unsupported(DataType),
}

fn value(col: &dyn Array, k: usize) -> Value {
    use arrow_array::cast::AsArray;
    use arrow_array::types::*;
    if col.is_null(k) {
        return Value::Missing;
    }
    match col.data_type() {
        DataType::Float64 => Value::Number(col.as_primitive::<Float64Type>().value(k)),
        DataType::Float32 => Value::Number(col.as_primitive::<Float32Type>().value(k) as f64),
        DataType::Int64 => Value::Number(col.as_primitive::<Int64Type>().value(k) as f64),
        DataType::Int32 => Value::Number(col.as_primitive::<Int32Type>().value(k) as f64),
        DataType::UInt32 => Value::Number(col.as_primitive::<UInt32Type>().value(k) as f64),
        DataType::Int16 => Value::Number(col.as_primitive::<Int16Type>().value(k) as f64),
        DataType::Int8 => Value::Number(col.as_primitive::<Int8Type>().value(k) as f64),
        DataType::UInt64 => Value::Number(col.as_primitive::<UInt64Type>().value(k) as f64),
        DataType::UInt16 => Value::Number(col.as_primitive::<UInt16Type>().value(k) as f64),
        DataType::UInt8 => Value::Number(col.as_primitive::<UInt8Type>().value(k) as f64),
        DataType::Timestamp(unit, _) => {
            let (v, scale) = match unit {
                TimeUnit::Second => (col.as_primitive::<TimestampSecondType>().value(k), 1.0),
                TimeUnit::Millisecond => (
                    col.as_primitive::<TimestampMillisecondType>().value(k),
                    1e-3,
                ),
                TimeUnit::Microsecond => (
                    col.as_primitive::<TimestampMicrosecondType>().value(k),
                    1e-6,
                ),
                TimeUnit::Nanosecond => {
                    (col.as_primitive::<TimestampNanosecondType>().value(k), 1e-9)
                }
            };
            Value::Stamp(v, scale)
        }
        other => Value::Unsupported(other.clone()),
    }
}
