//! Recorded data: a rig's surface log, a memory tool's downhole record, a laboratory rig's
//! measurements (docs/recorded-data.md).
//!
//! - [`units`]: the units a rig uses and their SI factors;
//! - [`Mapping`]: which column of the record is which drillsim channel, in which unit, and
//!   how its missing samples are filled (`table_speed=TopRPM:rpm`);
//! - [`reader`]: a CSV record read one line at a time (a 10 GB file is streamed, a growing
//!   file followed), each line a [`Sample`] in SI units; `parquet` (with the `parquet`
//!   feature): a Parquet record batch by batch, by the same rules; [`open_any`] opens
//!   either by the file's extension;
//! - [`table`]: one channel of a record as a time/value table over a run, for what imposes
//!   it on the model (the recorded drive, the recorded WOB);
//! - [`resample`]: the channels at the times a consumer asks for (the observer's clock),
//!   held or interpolated, with the age of each value.
//!
//! This module knows nothing of the model: its channels are named here, and the layers
//! above turn them into the observer's and the drives' measurements.

#[cfg(feature = "parquet")]
pub mod parquet;
pub mod reader;
pub mod resample;
pub mod table;
pub mod units;

use std::fmt;
use units::{Quantity, Unit};

/// A channel a record can hold, in the order of [`RecordChannel::ALL`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RecordChannel {
    /// Rotary table / top-drive speed.
    TableSpeed,
    /// Top-drive motor armature current.
    Current,
    /// Top-drive motor voltage.
    Voltage,
    /// Surface torque (a torque sub, or the drive's torque reading).
    SurfaceTorque,
    /// Hook load.
    HookLoad,
    /// Weight on bit (the driller's indicated WOB, or a downhole sub's).
    Wob,
    /// Speed of the travelling block, positive down.
    BlockSpeed,
    /// Position of the travelling block (hook height), positive up.
    BlockPosition,
    /// Rate of penetration.
    Rop,
    /// Bit speed (a downhole memory or MWD tool).
    BitSpeed,
    /// Bit angle (a downhole tool).
    BitAngle,
}

/// Number of record channels.
pub const CHANNELS: usize = 11;

impl RecordChannel {
    /// Every channel.
    pub const ALL: [RecordChannel; CHANNELS] = [
        RecordChannel::TableSpeed,
        RecordChannel::Current,
        RecordChannel::Voltage,
        RecordChannel::SurfaceTorque,
        RecordChannel::HookLoad,
        RecordChannel::Wob,
        RecordChannel::BlockSpeed,
        RecordChannel::BlockPosition,
        RecordChannel::Rop,
        RecordChannel::BitSpeed,
        RecordChannel::BitAngle,
    ];

    /// Its name in mappings (the measurement channels' own names where they have one).
    pub fn name(self) -> &'static str {
        match self {
            RecordChannel::TableSpeed => "table_speed",
            RecordChannel::Current => "current",
            RecordChannel::Voltage => "voltage",
            RecordChannel::SurfaceTorque => "surface_torque",
            RecordChannel::HookLoad => "hook_load",
            RecordChannel::Wob => "wob",
            RecordChannel::BlockSpeed => "block_speed",
            RecordChannel::BlockPosition => "block_position",
            RecordChannel::Rop => "rop",
            RecordChannel::BitSpeed => "bit_speed",
            RecordChannel::BitAngle => "bit_angle",
        }
    }

    /// What it measures.
    pub fn quantity(self) -> Quantity {
        match self {
            RecordChannel::TableSpeed | RecordChannel::BitSpeed => Quantity::AngularSpeed,
            RecordChannel::Current => Quantity::Current,
            RecordChannel::Voltage => Quantity::Voltage,
            RecordChannel::SurfaceTorque => Quantity::Torque,
            RecordChannel::HookLoad | RecordChannel::Wob => Quantity::Force,
            RecordChannel::BlockSpeed | RecordChannel::Rop => Quantity::Speed,
            RecordChannel::BlockPosition => Quantity::Length,
            RecordChannel::BitAngle => Quantity::Angle,
        }
    }

    /// Its place in [`RecordChannel::ALL`].
    pub fn index(self) -> usize {
        RecordChannel::ALL
            .iter()
            .position(|&c| c == self)
            .expect("in ALL")
    }

    /// The channel called `name`.
    pub fn from_name(name: &str) -> Option<RecordChannel> {
        RecordChannel::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Every name, for messages.
    pub fn names() -> String {
        RecordChannel::ALL.map(|c| c.name()).join(", ")
    }
}

/// How a channel's value between its samples, and across missing ones, is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Fill {
    /// The last valid sample (what a rig's acquisition shows; the simulator's channels do
    /// the same): the default.
    #[default]
    Hold,
    /// Linear between the samples either side; a missing sample is bridged by holding the
    /// last valid one (the interpolation would need the next valid one, which a live
    /// stream does not have yet).
    Linear,
}

impl Fill {
    fn parse(text: &str) -> Option<Fill> {
        match text {
            "hold" => Some(Fill::Hold),
            "linear" => Some(Fill::Linear),
            _ => None,
        }
    }
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Fill::Hold => "hold",
            Fill::Linear => "linear",
        }
    }
}

/// One column mapped to a channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnMap {
    /// The channel.
    pub channel: RecordChannel,
    /// The record's column name.
    pub column: String,
    /// Its unit.
    pub unit: Unit,
    /// How gaps are filled.
    pub fill: Fill,
}

/// How the time column is read.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeMap {
    /// The column; `None`: the first of `time`, `TIME`, `time_s`, `Time` the header has.
    pub column: Option<String>,
    /// Its unit when it holds numbers (timestamps are read as such whatever this is).
    pub unit: Unit,
}

/// Which columns are which channels: `--map CHANNEL=COLUMN:UNIT[:FILL]` (and `time=COLUMN:UNIT`).
#[derive(Clone, Debug, PartialEq)]
pub struct Mapping {
    /// The time column.
    pub time: TimeMap,
    /// The mapped channels, each at most once.
    pub channels: Vec<ColumnMap>,
}

impl Default for Mapping {
    fn default() -> Self {
        Mapping {
            time: TimeMap {
                column: None,
                unit: units::si(Quantity::Time),
            },
            channels: vec![],
        }
    }
}

/// The time columns looked for when none is named.
pub const DEFAULT_TIME_COLUMNS: [&str; 4] = ["time", "TIME", "time_s", "Time"];

/// A mapping entry that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("mapping `{entry}`: {message}")]
pub struct MappingError {
    /// The entry as given.
    pub entry: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl Mapping {
    /// Adds one entry `CHANNEL=COLUMN:UNIT[:FILL]` (the unit may be left out for a time in
    /// seconds; the column may hold `:` if the unit is given: the last fields are read first).
    pub fn add(&mut self, entry: &str) -> Result<(), MappingError> {
        let err = |message: String| MappingError {
            entry: entry.to_string(),
            message,
        };
        let (name, rest) = entry.split_once('=').ok_or_else(|| {
            err("expected CHANNEL=COLUMN:UNIT, e.g. table_speed=TopRPM:rpm".into())
        })?;
        let name = name.trim();
        let mut parts: Vec<&str> = rest.split(':').collect();
        let mut fill = Fill::Hold;
        if parts.len() >= 3 {
            if let Some(f) = Fill::parse(parts[parts.len() - 1].trim()) {
                fill = f;
                parts.pop();
            }
        }
        let (column, unit_text) = if parts.len() >= 2 {
            let unit = parts.pop().expect("two parts");
            (parts.join(":"), Some(unit.trim()))
        } else {
            (parts[0].to_string(), None)
        };
        let column = column.trim().to_string();
        if column.is_empty() {
            return Err(err("the column name is empty".into()));
        }
        let unit = |q: Quantity| -> Result<Unit, MappingError> {
            let Some(text) = unit_text else {
                return if q == Quantity::Time {
                    Ok(units::si(q))
                } else {
                    Err(err(format!(
                        "no unit: write {name}={column}:UNIT, with UNIT {} (one of {})",
                        q.name(),
                        q.units().join(", ")
                    )))
                };
            };
            let u = units::parse(text).map_err(|e| err(e.to_string()))?;
            if u.quantity != q {
                return Err(err(format!(
                    "`{text}` is {} but {name} is {} (units: {})",
                    u.quantity.name(),
                    q.name(),
                    q.units().join(", ")
                )));
            }
            Ok(u)
        };
        if name == "time" {
            if fill != Fill::Hold {
                return Err(err("the time column takes no fill".into()));
            }
            let unit = unit(Quantity::Time)?;
            self.time = TimeMap {
                column: Some(column),
                unit,
            };
            return Ok(());
        }
        let channel = RecordChannel::from_name(name).ok_or_else(|| {
            err(format!(
                "unknown channel `{name}` (channels: time, {})",
                RecordChannel::names()
            ))
        })?;
        if self.channels.iter().any(|c| c.channel == channel) {
            return Err(err(format!("{name} is mapped twice")));
        }
        let unit = unit(channel.quantity())?;
        self.channels.push(ColumnMap {
            channel,
            column,
            unit,
            fill,
        });
        Ok(())
    }

    /// A mapping from its entries.
    pub fn parse<S: AsRef<str>>(entries: &[S]) -> Result<Mapping, MappingError> {
        let mut m = Mapping::default();
        for e in entries {
            m.add(e.as_ref())?;
        }
        Ok(m)
    }

    /// The entry of `channel`, if mapped.
    pub fn get(&self, channel: RecordChannel) -> Option<&ColumnMap> {
        self.channels.iter().find(|c| c.channel == channel)
    }

    /// Whether `channel` is mapped.
    pub fn has(&self, channel: RecordChannel) -> bool {
        self.get(channel).is_some()
    }

    /// The mapping of a record drillsim wrote itself: every channel under its own name, in
    /// SI units (`drillsim run --record`).
    pub fn own(channels: &[RecordChannel]) -> Mapping {
        Mapping {
            time: TimeMap {
                column: Some("time_s".into()),
                unit: units::si(Quantity::Time),
            },
            channels: channels
                .iter()
                .map(|&c| ColumnMap {
                    channel: c,
                    column: own_column(c),
                    unit: units::si(c.quantity()),
                    fill: Fill::Hold,
                })
                .collect(),
        }
    }
}

/// The column drillsim writes a channel under: its name and SI unit (`table_speed_rad_s`).
pub fn own_column(c: RecordChannel) -> String {
    let suffix = match c.quantity() {
        Quantity::Time => "s",
        Quantity::Angle => "rad",
        Quantity::AngularSpeed => "rad_s",
        Quantity::Torque => "n_m",
        Quantity::Force => "n",
        Quantity::Length => "m",
        Quantity::Speed => "m_s",
        Quantity::Current => "a",
        Quantity::Voltage => "v",
        Quantity::Pressure => "pa",
        Quantity::Flow => "m3_s",
    };
    format!("{}_{suffix}", c.name())
}

impl fmt::Display for Mapping {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let time = self.time.column.as_deref().unwrap_or("time");
        write!(f, "time={time}:{}", self.time.unit)?;
        for c in &self.channels {
            write!(f, " {}={}:{}", c.channel.name(), c.column, c.unit)?;
            if c.fill != Fill::Hold {
                write!(f, ":{}", c.fill.name())?;
            }
        }
        Ok(())
    }
}

/// Whether a path names a Parquet file (by its extension, `.parquet` or `.pq`).
pub fn is_parquet(path: &std::path::Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet") || e.eq_ignore_ascii_case("pq"))
}

/// A record file being read: CSV (line by line) or Parquet (batch by batch).
pub enum Records {
    /// A CSV file.
    Csv(reader::RecordReader<std::io::BufReader<std::fs::File>>),
    /// A Parquet file.
    #[cfg(feature = "parquet")]
    Parquet(parquet::ParquetRecord),
}

impl Records {
    /// The mapping read (the one given, or drillsim's own columns found).
    pub fn mapping(&self) -> &Mapping {
        match self {
            Records::Csv(r) => r.mapping(),
            #[cfg(feature = "parquet")]
            Records::Parquet(r) => r.mapping(),
        }
    }
    /// The next sample; false at the end.
    pub fn next_sample(&mut self, s: &mut Sample) -> Result<bool, reader::RecordError> {
        match self {
            Records::Csv(r) => r.next_sample(s),
            #[cfg(feature = "parquet")]
            Records::Parquet(r) => r.next_sample(s),
        }
    }
    /// The line (CSV) or row (Parquet) of the last sample read, 1-based.
    pub fn line(&self) -> u64 {
        match self {
            Records::Csv(r) => r.line(),
            #[cfg(feature = "parquet")]
            Records::Parquet(r) => r.line(),
        }
    }
}

/// Opens a record file whole (not followed): Parquet by its extension, else CSV.
pub fn open_any(path: &std::path::Path, mapping: &Mapping) -> Result<Records, reader::RecordError> {
    if is_parquet(path) {
        #[cfg(feature = "parquet")]
        return Ok(Records::Parquet(parquet::ParquetRecord::open(
            path, mapping,
        )?));
        #[cfg(not(feature = "parquet"))]
        return Err(reader::RecordError::Line {
            file: path.display().to_string(),
            line: 0,
            column: None,
            message: "a Parquet record, and this build of drillsim reads CSV records only (the command-line tool reads Parquet; from Python, read it with pandas.read_parquet and pass the frame)".into(),
        });
    }
    Ok(Records::Csv(reader::open(path, mapping, None)?))
}

/// One line of a record, in SI units: NaN where the record has no valid value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time (s), from the record's time origin.
    pub t: f64,
    /// The channels, in the order of [`RecordChannel::ALL`].
    pub values: [f64; CHANNELS],
}

impl Sample {
    /// A sample at `t` with no values.
    pub fn empty(t: f64) -> Sample {
        Sample {
            t,
            values: [f64::NAN; CHANNELS],
        }
    }
    /// The value of `c` (NaN if missing).
    pub fn get(&self, c: RecordChannel) -> f64 {
        self.values[c.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mappings_read_channel_column_unit_and_fill() {
        let m = Mapping::parse(&[
            "table_speed=TopRPM:rpm",
            "surface_torque=STOR:kN.m",
            "hook_load=HKLD:klbf:linear",
            "time=TIME:ms",
            "wob=WOB (avg):tf",
        ])
        .unwrap();
        assert_eq!(m.time.column.as_deref(), Some("TIME"));
        assert_eq!(m.time.unit.factor, 1e-3);
        let h = m.get(RecordChannel::HookLoad).unwrap();
        assert_eq!((h.column.as_str(), h.fill), ("HKLD", Fill::Linear));
        assert_eq!(m.get(RecordChannel::Wob).unwrap().column, "WOB (avg)");
        assert_eq!(
            m.to_string(),
            "time=TIME:ms table_speed=TopRPM:rpm surface_torque=STOR:kN.m \
             hook_load=HKLD:klbf:linear wob=WOB (avg):tf"
        );
        // A column holding ':' is read from the right.
        let m = Mapping::parse(&["current=a:b:A"]).unwrap();
        assert_eq!(m.channels[0].column, "a:b");
    }

    #[test]
    fn bad_mappings_name_the_entry_and_what_is_allowed() {
        let e = |entry: &str| Mapping::parse(&[entry]).unwrap_err().to_string();
        assert!(e("table_speed").contains("CHANNEL=COLUMN:UNIT"));
        assert!(e("speed=X:rpm").contains("unknown channel `speed`"));
        let wrong = e("surface_torque=STOR:rpm");
        assert!(
            wrong.contains("an angular speed") && wrong.contains("kN.m"),
            "{wrong}"
        );
        assert!(e("hook_load=HKLD").contains("no unit"));
        assert!(e("hook_load=HKLD:stone").contains("unknown unit `stone`"));
        let twice = Mapping::parse(&["current=I:A", "current=J:A"]).unwrap_err();
        assert!(twice.to_string().contains("mapped twice"));
        assert!(e("time=:s").contains("empty"));
    }

    #[test]
    fn channels_have_one_order_and_own_columns() {
        for (k, c) in RecordChannel::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), k);
            assert_eq!(RecordChannel::from_name(c.name()), Some(c));
        }
        assert_eq!(own_column(RecordChannel::TableSpeed), "table_speed_rad_s");
        assert_eq!(own_column(RecordChannel::HookLoad), "hook_load_n");
        let m = Mapping::own(&[RecordChannel::SurfaceTorque]);
        assert_eq!(m.channels[0].column, "surface_torque_n_m");
    }
}
