//! A CSV record read one line at a time.
//!
//! Written here rather than on the `csv` crate because the live twin needs what that
//! reader does not give: a growing file or a pipe followed line by line, where a last line
//! without its end of line is *waited for*, never parsed half-written. The format is what
//! rig and laboratory exports write: a header row of column names, then one row per
//! sample, separated by `,` (or `;`, or a tab: whichever the header uses), fields
//! optionally in double quotes; blank lines and lines starting with `#` are skipped.
//!
//! Times are numbers in the mapped unit, or timestamps (`2026-12-17T10:00:00.125Z`,
//! `2026-12-17 10:00:00.125`, with an optional `+hh:mm` offset), read as seconds from the
//! first row's. They must increase strictly. A value that is empty, `NaN`, `NA`, `N/A`,
//! `null` or LAS's null `-999.25` is missing (NaN in the [`Sample`]); any other text in a
//! mapped column is an error naming the file, the line and the column.

use super::{Mapping, RecordChannel, Sample, CHANNELS, DEFAULT_TIME_COLUMNS};
use std::io::{BufRead, ErrorKind};
use std::path::Path;
use std::time::{Duration, Instant};

/// A record that cannot be read, with where.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be opened or read.
    #[error("{file}: {source}")]
    Io {
        /// The record.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A line is wrong.
    #[error("{file}:{line}{}: {message}", column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
    Line {
        /// The record.
        file: String,
        /// 1-based line (0: the file as a whole).
        line: u64,
        /// The column, where one is at fault.
        column: Option<String>,
        /// What is wrong and what is expected.
        message: String,
    },
}

/// The longest line read (1 MiB): a binary file or a log without line ends is refused
/// after this, not read into memory whole.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// How a growing source is followed.
#[derive(Clone, Copy, Debug)]
pub struct Follow {
    /// Wait this long between looks at a source that has no new line.
    pub poll: Duration,
    /// Stop after this long without a new line (None: never; a pipe stops when closed).
    pub idle_exit: Option<Duration>,
}

#[derive(Clone, Copy, Debug)]
enum TimeFormat {
    /// Numbers × factor.
    Number(f64),
    /// Timestamps, seconds from the first.
    Timestamp,
}

/// A record being read.
pub struct RecordReader<R: BufRead> {
    source: R,
    file: String,
    line: u64,
    buf: Vec<u8>,
    delimiter: u8,
    time_column: usize,
    time_name: String,
    time_format: Option<TimeFormat>,
    /// The first timestamp: whole seconds and fraction (times count from it).
    origin: Option<(i64, f64)>,
    /// (field index, channel index, SI factor, column name), in field order.
    columns: Vec<(usize, usize, f64, String)>,
    /// The field count of the header.
    fields: usize,
    last: Option<(f64, u64)>,
    follow: Option<Follow>,
    /// Field boundaries of the current line, reused.
    bounds: Vec<(usize, usize)>,
    done: bool,
    /// The mapping read: the one given, or drillsim's own columns found in the header.
    mapping: Mapping,
    /// Bytes read from the source.
    consumed: u64,
    /// A followed file's path: its length is checked while waiting, so a file truncated or
    /// rotated under the twin is reported rather than waited on for ever.
    followed_path: Option<std::path::PathBuf>,
}

impl<R: BufRead> std::fmt::Debug for RecordReader<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordReader")
            .field("file", &self.file)
            .field("line", &self.line)
            .finish()
    }
}

/// Opens a record file.
pub fn open(
    path: &Path,
    mapping: &Mapping,
    follow: Option<Follow>,
) -> Result<RecordReader<std::io::BufReader<std::fs::File>>, RecordError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| RecordError::Io {
        file: file.clone(),
        source,
    })?;
    let mut r = RecordReader::new(
        file,
        std::io::BufReader::with_capacity(1 << 16, f),
        mapping,
        follow,
    )?;
    if follow.is_some() {
        r.followed_path = Some(path.to_path_buf());
    }
    Ok(r)
}

impl<R: BufRead> RecordReader<R> {
    /// A reader of `source` (called `file` in messages): reads the header and finds the
    /// mapped columns.
    pub fn new(
        file: String,
        source: R,
        mapping: &Mapping,
        follow: Option<Follow>,
    ) -> Result<Self, RecordError> {
        let mut r = RecordReader {
            source,
            file,
            line: 0,
            buf: Vec::with_capacity(256),
            delimiter: b',',
            time_column: 0,
            time_name: String::new(),
            time_format: None,
            origin: None,
            columns: vec![],
            fields: 0,
            last: None,
            follow,
            bounds: Vec::with_capacity(32),
            done: false,
            mapping: mapping.clone(),
            consumed: 0,
            followed_path: None,
        };
        if !r.next_line()? {
            return Err(r.err(0, None, "empty: no header row and no samples".into()));
        }
        let header_line = r.line;
        let text = String::from_utf8_lossy(&r.buf).into_owned();
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        // The separator the header uses outside quotes (a quoted name may hold a comma).
        let outside: Vec<u8> = {
            let mut quoted = false;
            text.bytes()
                .filter(|&c| {
                    if c == b'"' {
                        quoted = !quoted;
                    }
                    !quoted
                })
                .collect()
        };
        r.delimiter = [b',', b';', b'\t']
            .into_iter()
            .find(|d| outside.contains(d))
            .unwrap_or(b',');
        r.buf = text.as_bytes().to_vec();
        r.split_fields();
        let names: Vec<String> = (0..r.bounds.len())
            .map(|k| String::from_utf8_lossy(r.field(k)).into_owned())
            .collect();
        r.fields = names.len();
        let found = names.join(", ");
        let find = |want: &str| names.iter().position(|n| n == want);
        // A mapped name the header has twice is ambiguous.
        let twice = |want: &str| names.iter().filter(|n| *n == want).count() > 1;
        let mapped = mapping
            .channels
            .iter()
            .map(|c| c.column.as_str())
            .chain(mapping.time.column.as_deref());
        for c in mapped {
            if twice(c) {
                return Err(r.err(
                    header_line,
                    None,
                    format!("the header has two columns called `{c}`: rename one"),
                ));
            }
        }
        if mapping.channels.is_empty() && mapping.time.column.is_none() {
            // No mapping: a record drillsim wrote, every channel under its own column.
            let own: Vec<RecordChannel> = RecordChannel::ALL
                .into_iter()
                .filter(|&c| find(&super::own_column(c)).is_some())
                .collect();
            if own.is_empty() || find("time_s").is_none() {
                return Err(r.err(
                    header_line,
                    None,
                    format!(
                        "no mapping given and the header is not drillsim's own record's (time_s, table_speed_rad_s, …; found: {found}): map the columns, e.g. --map time=TIME:s --map table_speed=TopRPM:rpm"
                    ),
                ));
            }
            r.mapping = Mapping::own(&own);
        }
        let mapping = r.mapping.clone();
        r.time_column = match &mapping.time.column {
            Some(c) => find(c).ok_or_else(|| {
                r.err(
                    header_line,
                    None,
                    format!("no time column `{c}` (columns: {found})"),
                )
            })?,
            None => DEFAULT_TIME_COLUMNS
                .iter()
                .find_map(|c| find(c))
                .ok_or_else(|| {
                    r.err(
                        header_line,
                        None,
                        format!(
                            "no time column: none is called {} (columns: {found}); name it with --map time=COLUMN:UNIT",
                            DEFAULT_TIME_COLUMNS.join(", ")
                        ),
                    )
                })?,
        };
        r.time_name = names[r.time_column].clone();
        // A numeric time in the mapped unit; timestamps are recognised on the first row.
        r.time_format = Some(TimeFormat::Number(mapping.time.unit.factor));
        for c in &mapping.channels {
            let k = find(&c.column).ok_or_else(|| {
                r.err(
                    header_line,
                    None,
                    format!(
                        "no column `{}` for {} (columns: {found})",
                        c.column,
                        c.channel.name()
                    ),
                )
            })?;
            r.columns
                .push((k, c.channel.index(), c.unit.factor, c.column.clone()));
        }
        r.columns.sort_by_key(|c| c.0);
        Ok(r)
    }

    fn err(&self, line: u64, column: Option<&str>, message: String) -> RecordError {
        RecordError::Line {
            file: self.file.clone(),
            line,
            column: column.map(str::to_string),
            message,
        }
    }

    /// Reads the next non-blank, non-comment line into `buf` (without its line end). False
    /// at the end of the record.
    fn next_line(&mut self) -> Result<bool, RecordError> {
        loop {
            self.buf.clear();
            if !self.read_whole_line()? {
                return Ok(false);
            }
            self.line += 1;
            while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
                self.buf.pop();
            }
            let blank = self.buf.iter().all(u8::is_ascii_whitespace);
            let comment = self.buf.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'#');
            if !blank && !comment {
                return Ok(true);
            }
        }
    }

    /// One line with its end of line (or, not following, the last line without one).
    fn read_whole_line(&mut self) -> Result<bool, RecordError> {
        let mut idle_since = Instant::now();
        loop {
            let before = self.buf.len();
            let room = (MAX_LINE_BYTES + 1).saturating_sub(before) as u64;
            let n = match std::io::Read::take(self.source.by_ref(), room)
                .read_until(b'\n', &mut self.buf)
            {
                Ok(n) => {
                    self.consumed += n as u64;
                    n
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(source) => {
                    return Err(RecordError::Io {
                        file: self.file.clone(),
                        source,
                    })
                }
            };
            if self.buf.last() == Some(&b'\n') {
                return Ok(true);
            }
            if self.buf.len() > MAX_LINE_BYTES {
                return Err(self.err(
                    self.line + 1,
                    None,
                    format!("a line longer than {MAX_LINE_BYTES} bytes: not a text record"),
                ));
            }
            if n > 0 {
                idle_since = Instant::now();
            }
            match self.follow {
                // A last line without its end of line is read (many exports end so); one cut
                // short shows as a line with too few fields.
                None => return Ok(!self.buf.is_empty()),
                Some(f) => {
                    // At the end of what is there: wait for more (a half-written last line
                    // is completed by the writer, not read now).
                    if f.idle_exit.is_some_and(|d| idle_since.elapsed() >= d) {
                        return self.end_following();
                    }
                    if n == 0 && self.is_closed_pipe() {
                        return self.end_following();
                    }
                    if let Some(p) = &self.followed_path {
                        let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
                        if n == 0 && len < self.consumed {
                            return Err(self.err(
                                self.line + 1,
                                None,
                                format!(
                                    "the file shrank to {len} bytes after {} were read (truncated or rotated while followed): start the twin again on the new file",
                                    self.consumed
                                ),
                            ));
                        }
                    }
                    std::thread::sleep(f.poll);
                }
            }
        }
    }

    /// The end of a followed source: a partial last line is reported, not read.
    fn end_following(&mut self) -> Result<bool, RecordError> {
        if self.buf.is_empty() {
            return Ok(false);
        }
        Err(self.err(
            self.line + 1,
            None,
            format!(
                "the last line has no end of line ({} bytes): the writer stopped in the middle of it; it was not read",
                self.buf.len()
            ),
        ))
    }

    /// A pipe (standard input) reports its end by returning nothing while closed: there
    /// is no way to tell "closed" from "no data yet" on a file, so a file is followed until
    /// the idle limit, a pipe until it closes.
    fn is_closed_pipe(&self) -> bool {
        self.file == "-" || self.file == "<stdin>"
    }

    /// The mapping read: the one given, or, given none, drillsim's own columns.
    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    /// The time column's name.
    pub fn time_column(&self) -> &str {
        &self.time_name
    }

    /// The current line number (1-based; the last line read).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The next sample into `out`; false at the end of the record.
    pub fn next_sample(&mut self, out: &mut Sample) -> Result<bool, RecordError> {
        if self.done {
            return Ok(false);
        }
        if !self.next_line()? {
            self.done = true;
            return Ok(false);
        }
        self.split_fields();
        if self.bounds.len() < self.fields {
            return Err(self.err(
                self.line,
                None,
                format!(
                    "{} fields where the header has {}: a truncated or malformed line",
                    self.bounds.len(),
                    self.fields
                ),
            ));
        }
        let t = self.parse_time()?;
        if let Some((prev, line)) = self.last {
            if t <= prev || t.is_nan() {
                let how = if t == prev {
                    "repeats"
                } else {
                    "is earlier than"
                };
                return Err(self.err(
                    self.line,
                    Some(&self.time_name.clone()),
                    format!("time {t} s {how} line {line}'s ({prev} s): times must increase"),
                ));
            }
        }
        self.last = Some((t, self.line));
        out.t = t;
        out.values = [f64::NAN; CHANNELS];
        for i in 0..self.columns.len() {
            let (k, ch, factor, _) = self.columns[i];
            let field = self.field(k);
            match parse_value(field) {
                Ok(v) if (v * factor).is_finite() || v.is_nan() => out.values[ch] = v * factor,
                Ok(v) => {
                    let name = self.columns[i].3.clone();
                    return Err(self.err(
                        self.line,
                        Some(&name),
                        format!("{v} overflows in SI units"),
                    ));
                }
                Err(()) => {
                    let text = String::from_utf8_lossy(field).into_owned();
                    let name = self.columns[i].3.clone();
                    return Err(self.err(
                        self.line,
                        Some(&name),
                        format!(
                            "`{text}` is not a number ({} expects numbers; missing values may be empty, NaN or NA)",
                            RecordChannel::ALL[ch].name()
                        ),
                    ));
                }
            }
        }
        Ok(true)
    }

    fn split_fields(&mut self) {
        self.bounds.clear();
        let b = &self.buf;
        let mut start = 0;
        let mut quoted = false;
        for (i, &c) in b.iter().enumerate() {
            if c == b'"' {
                quoted = !quoted;
            } else if c == self.delimiter && !quoted {
                self.bounds.push((start, i));
                start = i + 1;
            }
        }
        self.bounds.push((start, b.len()));
    }

    fn field(&self, k: usize) -> &[u8] {
        let (a, b) = self.bounds[k];
        let f = self.buf[a..b].trim_ascii();
        f.strip_prefix(b"\"")
            .and_then(|f| f.strip_suffix(b"\""))
            .unwrap_or(f)
            .trim_ascii()
    }

    fn parse_time(&mut self) -> Result<f64, RecordError> {
        let field = self.field(self.time_column);
        let text = std::str::from_utf8(field).unwrap_or("");
        let bad = |r: &Self, what: &str| {
            r.err(
                r.line,
                Some(&r.time_name.clone()),
                format!(
                    "`{}` is not a time ({what}; times are numbers in the mapped unit or timestamps like 2026-12-17T10:00:00.125Z)",
                    String::from_utf8_lossy(field)
                ),
            )
        };
        match self.time_format {
            Some(TimeFormat::Number(factor)) => {
                if let Ok(v) = text.parse::<f64>() {
                    if !v.is_finite() {
                        return Err(bad(self, "not finite"));
                    }
                    if self.origin.is_some() {
                        return Err(bad(self, "the first rows held timestamps"));
                    }
                    return Ok(v * factor);
                }
                if self.last.is_some() {
                    return Err(bad(self, "the first rows held numbers"));
                }
                let (secs, frac) = timestamp(text).ok_or_else(|| bad(self, "not a number"))?;
                self.time_format = Some(TimeFormat::Timestamp);
                self.origin = Some((secs, frac));
                Ok(0.0)
            }
            Some(TimeFormat::Timestamp) | None => {
                let (secs, frac) = timestamp(text).ok_or_else(|| bad(self, "not a timestamp"))?;
                let (s0, f0) = self.origin.unwrap_or((secs, frac));
                Ok((secs - s0) as f64 + (frac - f0))
            }
        }
    }
}

impl<T: std::io::Read> RecordReader<std::io::BufReader<T>> {
    /// Whether no whole line is waiting in the buffer: the next sample needs a read that
    /// may wait (a live writer should see what is done so far).
    pub fn is_idle(&self) -> bool {
        !self.source.buffer().contains(&b'\n')
    }
}

/// A value in a mapped column: a number, or missing (NaN).
fn parse_value(field: &[u8]) -> Result<f64, ()> {
    if field.is_empty() {
        return Ok(f64::NAN);
    }
    let text = std::str::from_utf8(field).map_err(|_| ())?;
    match text.parse::<f64>() {
        // LAS's null value.
        Ok(-999.25) => Ok(f64::NAN),
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) if v.is_nan() => Ok(f64::NAN),
        Ok(_) => Err(()),
        Err(_) => {
            if ["NA", "N/A", "na", "n/a", "null", "NULL", "-"].contains(&text) {
                Ok(f64::NAN)
            } else {
                Err(())
            }
        }
    }
}

/// A timestamp `YYYY-MM-DD[T ]hh:mm:ss[.fff][Z|±hh:mm]`: whole seconds since 1970 (UTC) and
/// the fraction.
fn timestamp(text: &str) -> Option<(i64, f64)> {
    let b = text.as_bytes();
    if b.len() < 19 || b[4] != b'-' || b[7] != b'-' || !(b[10] == b'T' || b[10] == b' ') {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<i64> {
        let s = text.get(r)?;
        s.bytes()
            .all(|c| c.is_ascii_digit())
            .then(|| s.parse().ok())?
    };
    let (y, mo, d) = (num(0..4)?, num(5..7)?, num(8..10)?);
    if b[13] != b':' || b[16] != b':' {
        return None;
    }
    let (h, mi, s) = (num(11..13)?, num(14..16)?, num(17..19)?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60 {
        return None;
    }
    let mut rest = &text[19..];
    let mut frac = 0.0;
    if let Some(r) = rest.strip_prefix('.') {
        let digits = r.bytes().take_while(u8::is_ascii_digit).count();
        if digits == 0 {
            return None;
        }
        frac = format!("0.{}", &r[..digits]).parse().ok()?;
        rest = &r[digits..];
    }
    let offset = match rest {
        "" | "Z" | "z" => 0,
        _ => {
            let sign = match rest.as_bytes()[0] {
                b'+' => 1,
                b'-' => -1,
                _ => return None,
            };
            let r = rest[1..].replace(':', "");
            if r.len() != 4 || !r.bytes().all(|c| c.is_ascii_digit()) {
                return None;
            }
            let (oh, om): (i64, i64) = (r[..2].parse().ok()?, r[2..].parse().ok()?);
            sign * (oh * 3600 + om * 60)
        }
    };
    // Days from the civil date (proleptic Gregorian; H. Hinnant's algorithm).
    let y = if mo <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (mo + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some((days * 86_400 + h * 3600 + mi * 60 + s - offset, frac))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, map: &[&str]) -> Result<Vec<Sample>, RecordError> {
        let m = Mapping::parse(map).unwrap();
        let mut r = RecordReader::new("rec.csv".into(), text.as_bytes(), &m, None)?;
        let mut out = vec![];
        let mut s = Sample::empty(0.0);
        while r.next_sample(&mut s)? {
            out.push(s);
        }
        Ok(out)
    }

    #[test]
    fn reads_columns_in_si_with_missing_values() {
        let text = "# a rig log\nTIME;TopRPM;\"STOR\";HKLD\n0;60;10;200\n0.5;;NaN;-999.25\n\n1.0;120;\"12.5\";NA\n";
        let s = read(
            text,
            &[
                "table_speed=TopRPM:rpm",
                "surface_torque=STOR:kN.m",
                "hook_load=HKLD:klbf",
            ],
        )
        .unwrap();
        assert_eq!(s.len(), 3);
        let pi = std::f64::consts::PI;
        assert!((s[0].get(RecordChannel::TableSpeed) - 2.0 * pi).abs() < 1e-12);
        assert_eq!(s[0].get(RecordChannel::SurfaceTorque), 10_000.0);
        assert!((s[0].get(RecordChannel::HookLoad) - 200.0 * 4448.2216152605).abs() < 1e-6);
        assert!(s[1].values.iter().all(|v| v.is_nan()));
        assert_eq!(s[2].t, 1.0);
        assert_eq!(s[2].get(RecordChannel::SurfaceTorque), 12_500.0);
        assert!(s[2].get(RecordChannel::Wob).is_nan());
    }

    #[test]
    fn a_quoted_header_name_may_hold_the_separator_and_a_doubled_name_is_refused() {
        let text = "\"Torque, kN.m\";TIME;RPM\n1.5;0;60\n";
        let s = read(text, &["time=TIME:s", "surface_torque=Torque, kN.m:kN.m"]).unwrap();
        assert_eq!(s[0].get(RecordChannel::SurfaceTorque), 1500.0);
        let e = read("time,rpm,rpm\n0,1,2\n", &["table_speed=rpm:rpm"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("two columns called `rpm`"), "{e}");
    }

    #[test]
    fn timestamps_are_seconds_from_the_first() {
        let text = "time,rpm\n2026-12-17T23:59:59.5Z,1\n2026-12-18 00:00:00.25,2\n";
        let s = read(text, &["table_speed=rpm:rad/s"]).unwrap();
        assert_eq!(s[0].t, 0.0);
        assert!((s[1].t - 0.75).abs() < 1e-12);
        // The same instant as the second row, in another zone: refused as a repeat.
        let again = format!("{text}2026-12-18T01:00:00.25+01:00,3\n");
        let e = read(&again, &["table_speed=rpm:rad/s"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("repeats line 3"), "{e}");
        assert_eq!(timestamp("1970-01-01T00:00:00Z"), Some((0, 0.0)));
        assert_eq!(timestamp("2000-03-01T00:00:00Z").unwrap().0, 951_868_800);
    }

    #[test]
    fn hostile_lines_name_file_line_and_column() {
        let map = ["table_speed=rpm:rpm"];
        let e = |text: &str| read(text, &map).unwrap_err().to_string();
        assert!(e("").contains("empty"));
        let m = e("t,rpm\n0,1\n");
        assert!(m.contains("no time column") && m.contains("t, rpm"), "{m}");
        let m = read("time,x\n0,1\n", &map).unwrap_err().to_string();
        assert!(m.contains("no column `rpm` for table_speed"), "{m}");
        let m = e("time,rpm\n0,1\n1,fast\n");
        assert!(
            m.starts_with("rec.csv:3, column `rpm`: `fast` is not a number"),
            "{m}"
        );
        let m = e("time,rpm\n0,1\n0,2\n");
        assert!(
            m.contains("rec.csv:3, column `time`") && m.contains("repeats line 2"),
            "{m}"
        );
        let m = e("time,rpm\n1,1\n0.5,2\n");
        assert!(m.contains("earlier than"), "{m}");
        let m = e("time,rpm\n0,1\n1\n");
        assert!(
            m.contains("rec.csv:3") && m.contains("1 fields where the header has 2"),
            "{m}"
        );
        let m = e("time,rpm\n0,1\nsoon,2\n");
        assert!(m.contains("`soon` is not a time"), "{m}");
        let m = e("time,rpm\n0,inf\n");
        assert!(m.contains("`inf` is not a number"), "{m}");
        let long = format!("time,rpm\n0,{}\n", "1".repeat(MAX_LINE_BYTES + 10));
        assert!(e(&long).contains("longer than"));
    }

    #[test]
    fn a_followed_file_that_shrinks_is_reported() {
        let dir = std::env::temp_dir().join(format!("drillsim-follow-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.csv");
        std::fs::write(&path, "time,rpm\n0,1\n1,2\n").unwrap();
        let m = Mapping::parse(&["table_speed=rpm:rad/s"]).unwrap();
        let follow = Follow {
            poll: Duration::from_millis(1),
            idle_exit: Some(Duration::from_secs(5)),
        };
        let mut r = open(&path, &m, Some(follow)).unwrap();
        let mut s = Sample::empty(0.0);
        assert!(r.next_sample(&mut s).unwrap() && r.next_sample(&mut s).unwrap());
        // Rotated: a new, shorter file under the same name.
        std::fs::write(&path, "time,rpm\n").unwrap();
        let e = r.next_sample(&mut s).unwrap_err().to_string();
        assert!(e.contains("shrank"), "{e}");
        // Growing: a line appended is read.
        std::fs::write(&path, "time,rpm\n0,1\n").unwrap();
        let mut r = open(&path, &m, Some(follow)).unwrap();
        assert!(r.next_sample(&mut s).unwrap());
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        std::io::Write::write_all(&mut f, b"0.5,3\n").unwrap();
        assert!(r.next_sample(&mut s).unwrap());
        assert_eq!((s.t, s.get(RecordChannel::TableSpeed)), (0.5, 3.0));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_followed_pipe_waits_for_a_line_and_never_reads_half_of_one() {
        let m = Mapping::parse(&["table_speed=rpm:rad/s"]).unwrap();
        let follow = Follow {
            poll: Duration::from_millis(1),
            idle_exit: None,
        };
        let text = "time,rpm\n0,1\n1,2.5";
        let mut r = RecordReader::new("<stdin>".into(), text.as_bytes(), &m, Some(follow)).unwrap();
        let mut s = Sample::empty(0.0);
        assert!(r.next_sample(&mut s).unwrap());
        let e = r.next_sample(&mut s).unwrap_err().to_string();
        assert!(
            e.contains("no end of line") && e.contains("not read"),
            "{e}"
        );
        // Not following, the last line without its end is read.
        let mut r = RecordReader::new("rec.csv".into(), text.as_bytes(), &m, None).unwrap();
        assert!(r.next_sample(&mut s).unwrap() && r.next_sample(&mut s).unwrap());
        assert_eq!(s.get(RecordChannel::TableSpeed), 2.5);
    }
}
