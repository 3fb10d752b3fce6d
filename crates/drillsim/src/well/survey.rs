//! The well path from survey stations by the minimum-curvature method.
//!
//! Between two stations the path is the circular arc that leaves the first station along
//! its tangent and arrives at the second along its own, in the plane of the two tangents
//! (the industry-standard minimum-curvature method; Sawaryn & Thorogood, "A Compendium of
//! Directional Calculations Based on the Minimum Curvature Method", SPE-84246 / SPE
//! Drilling & Completion 2005). Axes: north, east, true vertical depth (down), metres; the
//! unit tangent of inclination I and azimuth A is t = (sin I cos A, sin I sin A, cos I).
//!
//! Stations are validated when the path is built ([`WellPath::new`]); every error names the
//! station (1-based, as the user numbered the rows) with its value and the allowed range.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The largest dog-leg severity a survey may have, in degrees per 30 m.
///
/// The soft-string model ([`mod@super::soft_string`]) ignores the string's bending stiffness:
/// it is a cable that follows the hole's centre line. That holds while the hole's radius
/// of curvature is long against the pipe's bending length; at 30°/30 m (a radius of about
/// 57 m) drill pipe is already far from a cable, so sharper doglegs are refused rather
/// than given a torque and drag the model cannot stand behind.
pub const MAX_DOGLEG_DEG_PER_30M: f64 = 30.0;

/// The largest dog-leg angle between two adjacent stations (degrees): two nearly opposite
/// tangents do not define the plane of the arc between them, and its position would hang
/// on the last digits of the survey.
const MAX_DOGLEG_DEG: f64 = 179.0;

/// Dog-leg angles below this (rad) are a straight tangent: the arc's plane is undefined
/// and the straight line is the minimum-curvature path to within rounding.
const STRAIGHT_RAD: f64 = 1e-12;

/// One survey station: a measured depth and the hole's direction there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Station {
    /// Measured depth along the hole from the surface (m), ≥ 0.
    pub md_m: f64,
    /// Inclination from the vertical (degrees), 0–180: 0 straight down, 90 horizontal.
    pub inclination_deg: f64,
    /// Azimuth clockwise from north (degrees), 0–360.
    pub azimuth_deg: f64,
}

impl Station {
    /// The station at measured depth `md_m`, inclination and azimuth in degrees.
    pub fn new(md_m: f64, inclination_deg: f64, azimuth_deg: f64) -> Station {
        Station {
            md_m,
            inclination_deg,
            azimuth_deg,
        }
    }
}

/// A survey that cannot be a well path, or a CSV survey file that cannot be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WellPathError {
    /// No stations at all.
    #[error("well.survey has no stations: at least one is needed")]
    Empty,
    /// A value is NaN or infinite.
    #[error("well.survey station {index}: {field} {value} is not a finite number")]
    NotFinite {
        /// The station, 1-based.
        index: usize,
        /// Which value.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A negative measured depth.
    #[error("well.survey station {index}: measured depth {md_m} m is negative (allowed: ≥ 0 m)")]
    NegativeDepth {
        /// The station, 1-based.
        index: usize,
        /// Its measured depth (m).
        md_m: f64,
    },
    /// A measured depth not beyond the previous station's.
    #[error(
        "well.survey station {index}: measured depth {md_m} m is not greater than station \
         {previous}'s {previous_md_m} m (depths must increase strictly)"
    )]
    NotIncreasing {
        /// The station, 1-based.
        index: usize,
        /// Its measured depth (m).
        md_m: f64,
        /// The station before it, 1-based.
        previous: usize,
        /// That station's measured depth (m).
        previous_md_m: f64,
    },
    /// An inclination outside 0–180°.
    #[error("well.survey station {index}: inclination {value}° is outside 0–180°")]
    Inclination {
        /// The station, 1-based.
        index: usize,
        /// The inclination (degrees).
        value: f64,
    },
    /// An azimuth outside 0–360°.
    #[error("well.survey station {index}: azimuth {value}° is outside 0–360°")]
    Azimuth {
        /// The station, 1-based.
        index: usize,
        /// The azimuth (degrees).
        value: f64,
    },
    /// A dog-leg severity beyond [`MAX_DOGLEG_DEG_PER_30M`].
    #[error(
        "well.survey station {index}: dog-leg severity {dls_deg_per_30m:.3}°/30 m from {from} \
         exceeds the soft-string limit of {limit_deg_per_30m}°/30 m (the model ignores the \
         pipe's bending stiffness)"
    )]
    Dogleg {
        /// The station, 1-based.
        index: usize,
        /// The station the arc starts from, in words.
        from: String,
        /// The arc's dog-leg severity (°/30 m).
        dls_deg_per_30m: f64,
        /// The limit (°/30 m).
        limit_deg_per_30m: f64,
    },
    /// Two adjacent stations pointing nearly opposite ways.
    #[error(
        "well.survey station {index}: dog-leg of {angle_deg:.3}° from {from} is beyond \
         {limit_deg}°: the plane of the arc between nearly opposite directions is undefined \
         (add stations between them)"
    )]
    Reversal {
        /// The station, 1-based.
        index: usize,
        /// The station the arc starts from, in words.
        from: String,
        /// The dog-leg angle (degrees).
        angle_deg: f64,
        /// The limit (degrees).
        limit_deg: f64,
    },
    /// The survey ends above the depth the string reaches.
    #[error(
        "well.survey ends at measured depth {last_md_m} m, shallower than the string's \
         depth {depth_m} m: give stations down to the bit"
    )]
    TooShort {
        /// The last station's measured depth (m).
        last_md_m: f64,
        /// The depth asked for (m).
        depth_m: f64,
    },
    /// A survey file cannot be read.
    #[error("{}: cannot read the survey: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A survey file's text is not a survey.
    #[error("{}{}: {message}", file.display(), where_in_file(*line, column))]
    Csv {
        /// The file.
        file: PathBuf,
        /// The line (1-based); 0 when the whole file is meant.
        line: usize,
        /// The column's header name, when one column is meant.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
}

fn where_in_file(line: usize, column: &Option<String>) -> String {
    let mut s = String::new();
    if line > 0 {
        let _ = write!(s, " line {line}");
    }
    if let Some(c) = column {
        let _ = write!(s, ", column `{c}`");
    }
    s
}

/// A point of the well path: its direction, curvature and position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// Measured depth (m).
    pub md_m: f64,
    /// Inclination from the vertical (rad), 0–π.
    pub inclination_rad: f64,
    /// Azimuth clockwise from north (rad), in [0, 2π). Where the hole is vertical the
    /// azimuth is undefined; the survey's azimuth is given there.
    pub azimuth_rad: f64,
    /// Unit tangent, pointing down-hole (increasing md): north, east, down.
    pub tangent: [f64; 3],
    /// Curvature vector dt/ds (1/m): magnitude β/ΔMD along an arc, pointing to the arc's
    /// centre; zero on a straight tangent.
    pub curvature: [f64; 3],
    /// Position: north, east, true vertical depth (m).
    pub position: [f64; 3],
}

/// A station with the path's state there, and the arc to the next one.
#[derive(Clone, Copy, Debug)]
struct Node {
    md_m: f64,
    azimuth_rad: f64,
    tangent: [f64; 3],
    position: [f64; 3],
    /// Curvature of the arc to the next station (1/m): β/ΔMD; 0 when straight or last.
    kappa: f64,
    /// The arc's unit normal at this station, toward the centre; zero when straight.
    normal: [f64; 3],
}

/// A well path: survey stations joined by minimum-curvature arcs, with the positions of
/// the stations computed once so that [`WellPath::at`] is a binary search and a closed form.
#[derive(Clone, Debug)]
pub struct WellPath {
    stations: Vec<Station>,
    nodes: Vec<Node>,
    /// The deepest md the path is known to (m): the last station's, or without end for
    /// [`WellPath::vertical`].
    reach_m: f64,
}

fn tangent(inclination_rad: f64, azimuth_rad: f64) -> [f64; 3] {
    let (si, ci) = inclination_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    [si * ca, si * sa, ci]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn axpy(a: f64, x: [f64; 3], y: [f64; 3]) -> [f64; 3] {
    [a * x[0] + y[0], a * x[1] + y[1], a * x[2] + y[2]]
}

fn scale(a: f64, x: [f64; 3]) -> [f64; 3] {
    [a * x[0], a * x[1], a * x[2]]
}

/// The dog-leg angle between two unit tangents, β = 2 atan2(|t₂ − t₁|, |t₂ + t₁|).
///
/// The same angle as the textbook β = acos(cos(I₂−I₁) − sin I₁ sin I₂ (1 − cos(A₂−A₁)))
/// (SPE-84246 eq. 1), but exact near 0 and π where acos loses half the digits: it is the
/// haversine form sin²(β/2) = sin²(ΔI/2) + sin I₁ sin I₂ sin²(ΔA/2) read off the chord.
fn dogleg(t1: [f64; 3], t2: [f64; 3]) -> f64 {
    let d = norm(axpy(-1.0, t1, t2));
    let s = norm(axpy(1.0, t1, t2));
    2.0 * d.atan2(s)
}

/// The ratio factor RF = (2/β) tan(β/2) of the minimum-curvature positions, → 1 as β → 0
/// (SPE-84246 eq. 3); its series below 1e-4 rad, where the quotient loses digits.
fn ratio_factor(beta: f64) -> f64 {
    if beta < 1e-4 {
        1.0 + beta * beta / 12.0
    } else {
        2.0 / beta * (beta / 2.0).tan()
    }
}

/// sin φ / φ, 1 at 0.
fn sinc(phi: f64) -> f64 {
    if phi == 0.0 {
        1.0
    } else {
        phi.sin() / phi
    }
}

/// (1 − cos φ) / φ = 2 sin²(φ/2) / φ, exact for small φ; 0 at 0.
fn versc(phi: f64) -> f64 {
    if phi == 0.0 {
        0.0
    } else {
        let h = (phi / 2.0).sin();
        2.0 * h * h / phi
    }
}

fn check_station(index: usize, s: &Station) -> Result<(), WellPathError> {
    for (field, value) in [
        ("measured depth", s.md_m),
        ("inclination", s.inclination_deg),
        ("azimuth", s.azimuth_deg),
    ] {
        if !value.is_finite() {
            return Err(WellPathError::NotFinite {
                index,
                field,
                value,
            });
        }
    }
    if s.md_m < 0.0 {
        return Err(WellPathError::NegativeDepth {
            index,
            md_m: s.md_m,
        });
    }
    if !(0.0..=180.0).contains(&s.inclination_deg) {
        return Err(WellPathError::Inclination {
            index,
            value: s.inclination_deg,
        });
    }
    if !(0.0..=360.0).contains(&s.azimuth_deg) {
        return Err(WellPathError::Azimuth {
            index,
            value: s.azimuth_deg,
        });
    }
    Ok(())
}

impl WellPath {
    /// A well path through `stations`, validated.
    ///
    /// A survey starts at the surface or at a tie-in: when the first station is deeper
    /// than md 0, a vertical station (md 0, inclination 0, the first station's azimuth) is
    /// put before it, as for a survey measured from a vertical top hole. Stations are
    /// numbered from 1 in the errors, as given (the added surface station has no number).
    ///
    /// Refused: no stations; NaN or infinite values; a negative md; an md not greater than
    /// the previous station's; an inclination outside 0–180° or an azimuth outside
    /// 0–360°; a dog-leg severity beyond [`MAX_DOGLEG_DEG_PER_30M`]; a dog-leg beyond 179°
    /// between two stations (the arc's plane is undefined).
    pub fn new(stations: &[Station]) -> Result<WellPath, WellPathError> {
        let first = stations.first().ok_or(WellPathError::Empty)?;
        for (i, s) in stations.iter().enumerate() {
            check_station(i + 1, s)?;
        }
        for (i, w) in stations.windows(2).enumerate() {
            if w[1].md_m <= w[0].md_m {
                return Err(WellPathError::NotIncreasing {
                    index: i + 2,
                    md_m: w[1].md_m,
                    previous: i + 1,
                    previous_md_m: w[0].md_m,
                });
            }
        }
        let prepended = first.md_m > 0.0;
        let mut all = Vec::with_capacity(stations.len() + usize::from(prepended));
        if prepended {
            all.push(Station {
                md_m: 0.0,
                inclination_deg: 0.0,
                azimuth_deg: first.azimuth_deg,
            });
        }
        all.extend_from_slice(stations);

        let mut nodes: Vec<Node> = all
            .iter()
            .map(|s| {
                let azimuth_rad = s.azimuth_deg.to_radians();
                Node {
                    md_m: s.md_m,
                    azimuth_rad,
                    tangent: tangent(s.inclination_deg.to_radians(), azimuth_rad),
                    position: [0.0; 3],
                    kappa: 0.0,
                    normal: [0.0; 3],
                }
            })
            .collect();
        for k in 0..nodes.len() - 1 {
            let (a, b) = (nodes[k], nodes[k + 1]);
            let dmd = b.md_m - a.md_m;
            let beta = dogleg(a.tangent, b.tangent);
            // The user's numbering: node k+1 is station k+1 (1-based) when nothing was
            // prepended, station k when the surface station was.
            let index = k + 1 + usize::from(!prepended);
            let from = if prepended && k == 0 {
                "the surface (md 0, inclination 0, put before station 1)".to_string()
            } else {
                format!("station {}", index - 1)
            };
            let angle_deg = beta.to_degrees();
            let dls = angle_deg / dmd * 30.0;
            // A relative allowance so that a survey planned at exactly the limit is not
            // refused for the rounding of its degrees.
            if dls > MAX_DOGLEG_DEG_PER_30M * (1.0 + 1e-9) {
                return Err(WellPathError::Dogleg {
                    index,
                    from,
                    dls_deg_per_30m: dls,
                    limit_deg_per_30m: MAX_DOGLEG_DEG_PER_30M,
                });
            }
            if angle_deg > MAX_DOGLEG_DEG {
                return Err(WellPathError::Reversal {
                    index,
                    from,
                    angle_deg,
                    limit_deg: MAX_DOGLEG_DEG,
                });
            }
            // Δr = ΔMD/2 · RF · (t₁ + t₂) (SPE-84246 eq. 4).
            let step = scale(
                dmd / 2.0 * ratio_factor(beta),
                axpy(1.0, a.tangent, b.tangent),
            );
            nodes[k + 1].position = axpy(1.0, step, a.position);
            if beta > STRAIGHT_RAD {
                // The arc's normal at its start: the part of t₂ across t₁, normalised by
                // its own length (= sin β) so rounding in t₂ − cos β t₁ cancels.
                let d = axpy(-beta.cos(), a.tangent, b.tangent);
                nodes[k].normal = scale(1.0 / norm(d), d);
                nodes[k].kappa = beta / dmd;
            }
        }
        let reach_m = all.last().map_or(0.0, |s| s.md_m);
        Ok(WellPath {
            stations: all,
            nodes,
            reach_m,
        })
    }

    /// The vertical well of any depth: one station at md 0, inclination 0, azimuth 0;
    /// tvd = md, and [`WellPath::check_reaches`] accepts every depth (a survey of the
    /// same one station would reach md 0 only).
    pub fn vertical() -> WellPath {
        let s = Station {
            md_m: 0.0,
            inclination_deg: 0.0,
            azimuth_deg: 0.0,
        };
        // One valid station: the constructor cannot fail; built by hand all the same so
        // no `unwrap` stands in library code.
        WellPath {
            stations: vec![s],
            nodes: vec![Node {
                md_m: 0.0,
                azimuth_rad: 0.0,
                tangent: [0.0, 0.0, 1.0],
                position: [0.0; 3],
                kappa: 0.0,
                normal: [0.0; 3],
            }],
            reach_m: f64::INFINITY,
        }
    }

    /// Whether every station is vertical (inclination 0): the string then has no contact
    /// with the wall in the soft-string model.
    pub fn is_vertical(&self) -> bool {
        self.stations.iter().all(|s| s.inclination_deg == 0.0)
    }

    /// The stations, with the surface station when [`WellPath::new`] put one first.
    pub fn stations(&self) -> &[Station] {
        &self.stations
    }

    /// The last station's measured depth (m).
    pub fn last_md_m(&self) -> f64 {
        self.stations.last().map_or(0.0, |s| s.md_m)
    }

    /// Refuses a survey that ends above `depth_m` (a string reaching deeper than the
    /// survey): the path beyond the last station would be a guess. A NaN depth is refused;
    /// [`WellPath::vertical`] reaches every depth.
    pub fn check_reaches(&self, depth_m: f64) -> Result<(), WellPathError> {
        if self.reach_m >= depth_m {
            Ok(())
        } else {
            Err(WellPathError::TooShort {
                last_md_m: self.last_md_m(),
                depth_m,
            })
        }
    }

    /// The index of the station that starts the arc holding `md_m`: the last one at or
    /// above it, 0 above the first (and for NaN).
    pub(super) fn segment(&self, md_m: f64) -> usize {
        self.nodes
            .partition_point(|n| n.md_m <= md_m)
            .saturating_sub(1)
    }

    /// The path at `md_m`: a binary search for its arc, then the arc's closed form. No
    /// allocation. Beyond the last station (and above the first) the path goes straight
    /// on along that station's tangent; [`WellPath::check_reaches`] keeps a string from
    /// relying on it.
    pub fn at(&self, md_m: f64) -> PathPoint {
        self.in_segment(self.segment(md_m), md_m)
    }

    /// The path at `md_m` on the arc that starts at station `k` (or its straight
    /// continuation): the soft-string integration evaluates a step's ends on the step's
    /// own arc, not on the next one where a station sits at the end.
    pub(super) fn in_segment(&self, k: usize, md_m: f64) -> PathPoint {
        let n = &self.nodes[k];
        let s = md_m - n.md_m;
        // Straight above the first station and beyond the last: `kappa` is 0 there only
        // for the last; above the first the arc would otherwise be continued backwards.
        let kappa = if s < 0.0 { 0.0 } else { n.kappa };
        let phi = kappa * s;
        let (sp, cp) = phi.sin_cos();
        // t(φ) = cos φ t₁ + sin φ n: the slerp of t₁ to t₂ within their plane.
        let t = axpy(sp, n.normal, scale(cp, n.tangent));
        // r(s) = r₁ + R sin φ t₁ + R (1 − cos φ) n with R = s/φ, in forms exact at φ → 0.
        let position = axpy(
            s * versc(phi),
            n.normal,
            axpy(s * sinc(phi), n.tangent, n.position),
        );
        let curvature = scale(kappa, axpy(cp, n.normal, scale(-sp, n.tangent)));
        let horizontal = t[0].hypot(t[1]);
        let azimuth_rad = if horizontal < 1e-12 {
            // Vertical: the azimuth is undefined; the survey's, toward the next station.
            self.nodes
                .get(k + 1)
                .filter(|_| s > 0.0)
                .unwrap_or(n)
                .azimuth_rad
        } else {
            t[1].atan2(t[0]).rem_euclid(std::f64::consts::TAU)
        };
        PathPoint {
            md_m,
            inclination_rad: horizontal.atan2(t[2]),
            azimuth_rad,
            tangent: t,
            curvature,
            position,
        }
    }
}

impl Default for WellPath {
    fn default() -> Self {
        WellPath::vertical()
    }
}

/// The accepted header names of the three columns (compared case-insensitively).
const MD_NAMES: &[&str] = &["md", "md_m", "measured_depth_m"];
const INC_NAMES: &[&str] = &["inc", "inc_deg", "inclination_deg"];
const AZI_NAMES: &[&str] = &["azi", "azi_deg", "azimuth_deg"];

/// Survey stations from a CSV file.
///
/// A header row is required; the columns are found by name, case-insensitively: the
/// measured depth (m) as `md`, `md_m` or `measured_depth_m`, the inclination (degrees) as
/// `inc`, `inc_deg` or `inclination_deg`, the azimuth (degrees) as `azi`, `azi_deg` or
/// `azimuth_deg`; other columns are ignored. Comma separated, no quoting; blank lines and
/// lines starting with `#` are skipped. Errors name the file, the line and the column.
/// The values are not validated here: [`WellPath::new`] does (station n is the n-th data
/// row).
pub fn read_csv(path: &Path) -> Result<Vec<Station>, WellPathError> {
    use std::io::Read;
    let io = |source| WellPathError::Io {
        file: path.to_path_buf(),
        source,
    };
    let whole = |message: String| WellPathError::Csv {
        file: path.to_path_buf(),
        line: 0,
        column: None,
        message,
    };
    // Read at most one byte past the limit: /dev/zero or a log by mistake is refused, not
    // read whole.
    let mut bytes = vec![];
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_SURVEY_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_SURVEY_BYTES {
        return Err(whole(format!(
            "larger than {MAX_SURVEY_BYTES} bytes; a survey is a few columns per station (a million stations is about 30 MB)"
        )));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        whole(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    parse_csv(path, &text)
}

/// The largest survey file read (64 MiB).
pub const MAX_SURVEY_BYTES: u64 = 64 << 20;

fn parse_csv(path: &Path, text: &str) -> Result<Vec<Station>, WellPathError> {
    let err = |line: usize, column: Option<&str>, message: String| WellPathError::Csv {
        file: path.to_path_buf(),
        line,
        column: column.map(str::to_string),
        message,
    };
    // A byte-order mark from a spreadsheet export is not part of the first header name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines.next().ok_or_else(|| {
        err(
            0,
            None,
            "no header row (md, inc, azi) and no stations".to_string(),
        )
    })?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |what: &str, accepted: &[&str]| -> Result<usize, WellPathError> {
        let hits: Vec<usize> = names
            .iter()
            .enumerate()
            .filter(|(_, n)| accepted.iter().any(|a| a.eq_ignore_ascii_case(n)))
            .map(|(i, _)| i)
            .collect();
        match hits.as_slice() {
            [i] => Ok(*i),
            [] => Err(err(
                header_line,
                None,
                format!(
                    "the header has no {what} column (one of {}; found: {})",
                    accepted.join(", "),
                    names.join(", ")
                ),
            )),
            _ => Err(err(
                header_line,
                None,
                format!(
                    "the header has {} {what} columns ({}): keep one",
                    hits.len(),
                    hits.iter()
                        .map(|&i| names[i])
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    };
    let columns = [
        find("measured depth", MD_NAMES)?,
        find("inclination", INC_NAMES)?,
        find("azimuth", AZI_NAMES)?,
    ];
    let mut stations = Vec::new();
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(err(
                line,
                None,
                format!(
                    "{} fields, the header (line {header_line}) has {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let mut v = [0.0; 3];
        for (value, &c) in v.iter_mut().zip(&columns) {
            *value = fields[c].parse::<f64>().map_err(|_| {
                err(
                    line,
                    Some(names[c]),
                    format!("`{}` is not a number", fields[c]),
                )
            })?;
        }
        stations.push(Station {
            md_m: v[0],
            inclination_deg: v[1],
            azimuth_deg: v[2],
        });
    }
    Ok(stations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn st(md_m: f64, inclination_deg: f64, azimuth_deg: f64) -> Station {
        Station::new(md_m, inclination_deg, azimuth_deg)
    }

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    #[test]
    fn vertical_path_has_tvd_equal_to_md_and_no_curvature() {
        for path in [
            WellPath::vertical(),
            WellPath::new(&[st(0.0, 0.0, 0.0), st(3000.0, 0.0, 0.0)]).unwrap(),
            WellPath::new(&[st(500.0, 0.0, 120.0), st(3000.0, 0.0, 120.0)]).unwrap(),
        ] {
            assert!(path.is_vertical());
            assert!(path.check_reaches(3000.0).is_ok());
            for md in [0.0, 1.0, 1234.5, 3000.0, 4000.0] {
                let p = path.at(md);
                assert!(close(p.position, [0.0, 0.0, md], 1e-9), "{p:?}");
                assert_eq!(p.curvature, [0.0; 3]);
                assert!(close(p.tangent, [0.0, 0.0, 1.0], 1e-15));
                assert_eq!(p.inclination_rad, 0.0);
            }
        }
    }

    #[test]
    fn straight_inclined_tangent_is_a_line() {
        let path = WellPath::new(&[st(0.0, 60.0, 45.0), st(2000.0, 60.0, 45.0)]).unwrap();
        assert!(!path.is_vertical());
        let (s60, c60) = 60f64.to_radians().sin_cos();
        let (s45, c45) = 45f64.to_radians().sin_cos();
        for md in [0.0, 10.0, 777.7, 2000.0, 2500.0] {
            let p = path.at(md);
            let want = [md * s60 * c45, md * s60 * s45, md * c60];
            assert!(close(p.position, want, 1e-9), "{md}: {p:?}");
            assert!(close(p.curvature, [0.0; 3], 1e-15));
            assert!((p.inclination_rad - PI / 3.0).abs() < 1e-12);
            assert!((p.azimuth_rad - PI / 4.0).abs() < 1e-12);
        }
    }

    /// Stations every 30 m at +3°/30 m from vertical, azimuth 0: a circle in the
    /// north–down plane of radius R = 30 m / (3° in rad) centred at (R, 0, 0).
    #[test]
    fn constant_build_is_a_circle() {
        let stations: Vec<Station> = (0..=30)
            .map(|i| st(30.0 * i as f64, 3.0 * i as f64, 0.0))
            .collect();
        let path = WellPath::new(&stations).unwrap();
        let r = 30.0 / 3f64.to_radians();
        for md in [0.0, 15.0, 30.0, 100.0, 449.9, 450.0, 899.0] {
            let p = path.at(md);
            let inc = md / r;
            assert!((p.inclination_rad - inc).abs() < 1e-12, "{md}");
            let want = [r * (1.0 - inc.cos()), 0.0, r * inc.sin()];
            assert!(close(p.position, want, 1e-9), "{md}: {p:?} vs {want:?}");
            // dt/ds = (1/R) · (unit vector from the point to the centre).
            let to_centre = axpy(-1.0, p.position, [r, 0.0, 0.0]);
            let want_k = scale(1.0 / (r * norm(to_centre)), to_centre);
            assert!(close(p.curvature, want_k, 1e-12), "{md}: {p:?}");
            assert!((norm(p.curvature) - 1.0 / r).abs() < 1e-14);
        }
    }

    /// Horizontal (inclination 90°) turning at 2°/30 m from azimuth 0: a circle in the
    /// horizontal plane of radius R, tvd constant.
    #[test]
    fn turn_at_ninety_degrees_is_a_horizontal_circle() {
        let stations: Vec<Station> = (0..=20)
            .map(|i| st(1000.0 + 30.0 * i as f64, 90.0, 2.0 * i as f64))
            .collect();
        let path = WellPath::new(&[&[st(0.0, 90.0, 0.0)], &stations[..]].concat());
        // md 0 horizontal at the surface is odd but legal (a tie-in); the straight part
        // first, then the turn.
        let path = path.unwrap();
        let r = 30.0 / 2f64.to_radians();
        for md in [1000.0, 1010.0, 1300.0, 1599.0] {
            let p = path.at(md);
            let a = (md - 1000.0) / r;
            let want = [1000.0 + r * a.sin(), r * (1.0 - a.cos()), 0.0];
            assert!(close(p.position, want, 1e-9), "{md}: {p:?}");
            assert!((p.azimuth_rad - a).abs() < 1e-12);
            assert!((p.inclination_rad - PI / 2.0).abs() < 1e-12);
            let to_centre = axpy(-1.0, p.position, [1000.0, r, 0.0]);
            assert!(close(p.curvature, scale(1.0 / (r * r), to_centre), 1e-12));
        }
    }

    /// A 3D arc surveyed every 100 m and every 10 m: the coarse survey's interpolation
    /// gives the fine survey's stations (the arc is the same circle).
    #[test]
    fn interpolation_reproduces_a_finer_survey_of_the_same_arc() {
        // An arc from (inc 20°, azi 30°) toward (inc 50°, azi 80°): the stations of the
        // fine survey are on the great circle between the two tangents.
        let (t1, t2) = (
            tangent(20f64.to_radians(), 30f64.to_radians()),
            tangent(50f64.to_radians(), 80f64.to_radians()),
        );
        let beta = dogleg(t1, t2);
        let length = 1000.0;
        let at = |f: f64| {
            let t = axpy(
                (f * beta).sin() / beta.sin(),
                t2,
                scale(((1.0 - f) * beta).sin() / beta.sin(), t1),
            );
            st(
                f * length + 500.0,
                t[0].hypot(t[1]).atan2(t[2]).to_degrees(),
                t[1].atan2(t[0]).rem_euclid(2.0 * PI).to_degrees(),
            )
        };
        let tie = st(500.0, 20.0, 30.0);
        let coarse = WellPath::new(&[st(0.0, 20.0, 30.0), tie, at(1.0)]).unwrap();
        let fine_stations: Vec<Station> = std::iter::once(st(0.0, 20.0, 30.0))
            .chain((0..=100).map(|i| at(i as f64 / 100.0)))
            .collect();
        let fine = WellPath::new(&fine_stations).unwrap();
        for (i, s) in fine.stations().iter().enumerate() {
            let (c, f) = (coarse.at(s.md_m), fine.at(s.md_m));
            assert!(close(c.position, f.position, 1e-8), "{i}: {c:?} vs {f:?}");
            assert!(close(c.tangent, f.tangent, 1e-12));
            assert!((c.inclination_rad.to_degrees() - s.inclination_deg).abs() < 1e-9);
        }
        // Between the fine stations too, and the curvature is the arc's.
        let p = coarse.at(1234.5);
        let q = fine.at(1234.5);
        assert!(close(p.position, q.position, 1e-8));
        assert!(close(p.curvature, q.curvature, 1e-12));
        assert!((norm(p.curvature) - beta / length).abs() < 1e-15);
    }

    #[test]
    fn dogleg_is_the_textbook_angle() {
        let cases = [
            (10.0, 20.0, 30.0, 60.0),
            (0.0, 0.0, 5.0, 270.0),
            (89.0, 1.0, 91.0, 359.0),
        ];
        for (i1, a1, i2, a2) in cases {
            let (i1, a1, i2, a2): (f64, f64, f64, f64) = (
                f64::to_radians(i1),
                f64::to_radians(a1),
                f64::to_radians(i2),
                f64::to_radians(a2),
            );
            let textbook = ((i2 - i1).cos() - i1.sin() * i2.sin() * (1.0 - (a2 - a1).cos())).acos();
            let b = dogleg(tangent(i1, a1), tangent(i2, a2));
            assert!((b - textbook).abs() < 1e-12, "{b} {textbook}");
        }
        // Near zero, where acos would give about 1e-8 for 1e-12.
        let tiny = dogleg(tangent(0.3, 1.0), tangent(0.3 + 1e-12, 1.0));
        assert!((tiny - 1e-12).abs() < 1e-15, "{tiny}");
    }

    #[test]
    fn beyond_the_last_station_the_path_goes_straight() {
        let path = WellPath::new(&[st(0.0, 0.0, 0.0), st(300.0, 30.0, 90.0)]).unwrap();
        let end = path.at(300.0);
        let p = path.at(400.0);
        assert!(close(
            p.position,
            axpy(100.0, end.tangent, end.position),
            1e-9
        ));
        assert_eq!(p.curvature, [0.0; 3]);
        assert!(path.check_reaches(300.0).is_ok());
        let e = path.check_reaches(300.5).unwrap_err().to_string();
        assert!(e.contains("300 m") && e.contains("300.5 m"), "{e}");
        assert!(path.check_reaches(f64::NAN).is_err());
        assert!(WellPath::vertical().check_reaches(f64::NAN).is_err());
        // A one-station survey reaches its station only; the vertical default, any depth.
        let one = WellPath::new(&[st(0.0, 0.0, 0.0)]).unwrap();
        assert!(one.check_reaches(1.0).is_err());
        assert!(WellPath::vertical().check_reaches(1e5).is_ok());
        // No panic on a NaN or negative md.
        assert!(path.at(f64::NAN).position[2].is_nan());
        assert!(close(path.at(-10.0).position, [0.0, 0.0, -10.0], 1e-12));
    }

    #[test]
    fn a_deep_first_station_gets_a_vertical_surface_station() {
        let path = WellPath::new(&[st(600.0, 30.0, 90.0), st(900.0, 30.0, 90.0)]).unwrap();
        assert_eq!(path.stations()[0], st(0.0, 0.0, 90.0));
        assert_eq!(path.stations().len(), 3);
        let p = path.at(600.0);
        assert!((p.inclination_rad - PI / 6.0).abs() < 1e-12);
        // A circle of 30° over 600 m in the east–down plane.
        let r = 600.0 / (PI / 6.0);
        assert!(close(
            p.position,
            [0.0, r * (1.0 - (PI / 6.0).cos()), r * 0.5],
            1e-9
        ));
        // Its dog-leg is reported against the surface.
        let e = WellPath::new(&[st(60.0, 90.0, 0.0)])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("well.survey station 1: dog-leg severity 45.000°/30 m from the surface"),
            "{e}"
        );
    }

    #[test]
    fn each_validation_error_names_the_station_and_the_range() {
        let err = |s: &[Station]| WellPath::new(s).unwrap_err().to_string();
        assert_eq!(
            err(&[]),
            "well.survey has no stations: at least one is needed"
        );
        assert_eq!(
            err(&[st(0.0, 0.0, 0.0), st(f64::NAN, 0.0, 0.0)]),
            "well.survey station 2: measured depth NaN is not a finite number"
        );
        assert_eq!(
            err(&[st(0.0, f64::INFINITY, 0.0)]),
            "well.survey station 1: inclination inf is not a finite number"
        );
        assert_eq!(
            err(&[st(0.0, 0.0, f64::NEG_INFINITY)]),
            "well.survey station 1: azimuth -inf is not a finite number"
        );
        assert_eq!(
            err(&[st(-5.0, 0.0, 0.0)]),
            "well.survey station 1: measured depth -5 m is negative (allowed: ≥ 0 m)"
        );
        assert_eq!(
            err(&[
                st(0.0, 0.0, 0.0),
                st(1250.0, 10.0, 0.0),
                st(1200.0, 10.0, 0.0)
            ]),
            "well.survey station 3: measured depth 1200 m is not greater than station 2's \
             1250 m (depths must increase strictly)"
        );
        assert!(
            err(&[st(0.0, 0.0, 0.0), st(0.0, 0.0, 0.0)]).contains("station 2: measured depth 0 m")
        );
        assert_eq!(
            err(&[st(0.0, 0.0, 0.0), st(100.0, 180.5, 0.0)]),
            "well.survey station 2: inclination 180.5° is outside 0–180°"
        );
        assert_eq!(
            err(&[st(0.0, -1.0, 0.0)]),
            "well.survey station 1: inclination -1° is outside 0–180°"
        );
        assert_eq!(
            err(&[st(0.0, 0.0, 360.1)]),
            "well.survey station 1: azimuth 360.1° is outside 0–360°"
        );
        assert!(WellPath::new(&[st(0.0, 0.0, 360.0), st(10.0, 0.0, 0.0)]).is_ok());
        assert_eq!(
            err(&[st(0.0, 0.0, 0.0), st(30.0, 3.0, 0.0), st(40.0, 15.0, 0.0)]),
            "well.survey station 3: dog-leg severity 36.000°/30 m from station 2 exceeds the \
             soft-string limit of 30°/30 m (the model ignores the pipe's bending stiffness)"
        );
        // Exactly at the limit is accepted.
        assert!(WellPath::new(&[st(0.0, 0.0, 0.0), st(30.0, 30.0, 0.0)]).is_ok());
        let reversal = err(&[st(0.0, 0.0, 0.0), st(200.0, 180.0, 0.0)]);
        assert!(
            reversal.starts_with(
                "well.survey station 2: dog-leg of 180.000° from station 1 is beyond 179°"
            ),
            "{reversal}"
        );
    }

    fn write_temp(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("drillsim-well-{}-{name}", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn csv_finds_columns_by_name_and_skips_comments() {
        let p = write_temp(
            "ok.csv",
            "\u{feff}# survey of well X\n\nTVD, Azimuth_Deg ,MD,Inc\n0,0,0,0\n\n# tie-in\n\
             99,45,100,10.5\r\n",
        );
        let s = read_csv(&p).unwrap();
        assert_eq!(s, vec![st(0.0, 0.0, 0.0), st(100.0, 10.5, 45.0)]);
        std::fs::remove_file(p).unwrap();
    }

    #[test]
    fn csv_errors_name_the_file_line_and_column() {
        let cases = [
            (
                "empty",
                "# nothing\n",
                ": no header row (md, inc, azi) and no stations",
            ),
            (
                "nomd",
                "depth,inc,azi\n",
                " line 1: the header has no measured depth column (one of md, md_m, \
                 measured_depth_m; found: depth, inc, azi)",
            ),
            (
                "twomd",
                "md,MD_M,inc,azi\n",
                " line 1: the header has 2 measured depth columns (md, MD_M): keep one",
            ),
            (
                "fields",
                "md,inc,azi\n0,0,0\n10,1\n",
                " line 3: 2 fields, the header (line 1) has 3",
            ),
            (
                "number",
                "md,inc,azi\n0,0,0\n\n10,x1,0\n",
                " line 4, column `inc`: `x1` is not a number",
            ),
        ];
        for (name, text, tail) in cases {
            let p = write_temp(name, text);
            let e = read_csv(&p).unwrap_err().to_string();
            assert_eq!(e, format!("{}{tail}", p.display()));
            std::fs::remove_file(p).unwrap();
        }
        let p = std::env::temp_dir().join(format!("drillsim-well-{}-binary", std::process::id()));
        std::fs::write(&p, b"md,inc,azi\n0,0,\xff\n").unwrap();
        let e = read_csv(&p).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: not UTF-8 text (invalid byte at offset 15)",
                p.display()
            )
        );
        std::fs::remove_file(p).unwrap();
        #[cfg(unix)]
        {
            let e = read_csv(Path::new("/dev/zero")).unwrap_err().to_string();
            assert!(e.contains("larger than 67108864 bytes"), "{e}");
        }
        let missing = std::env::temp_dir().join("drillsim-well-no-such-file.csv");
        let e = read_csv(&missing).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}: cannot read the survey: ", missing.display())),
            "{e}"
        );
    }

    fn long_build_csv() -> String {
        // 10 000 stations 1 m apart building at 0.009°/m (0.27°/30 m) to 89.991°.
        let mut text = String::from("md_m,inclination_deg,azimuth_deg\n");
        for i in 0..10_000 {
            let _ = writeln!(text, "{},{},{}", i, 0.009 * i as f64, 0.0);
        }
        text
    }

    /// 10 000 stations read and interpolated at 10 000 points: the circle is kept to
    /// micrometres over 10 km.
    #[test]
    fn ten_thousand_stations_are_read_and_interpolated() {
        let p = write_temp("long.csv", &long_build_csv());
        let stations = read_csv(&p).unwrap();
        std::fs::remove_file(p).unwrap();
        assert_eq!(stations.len(), 10_000);
        let path = WellPath::new(&stations).unwrap();
        let r = 1.0 / 0.009f64.to_radians();
        for i in 0..10_000 {
            let md = i as f64 * 0.9999 + 0.05;
            let p = path.at(md);
            let inc = md / r;
            let want = [r * (1.0 - inc.cos()), 0.0, r * inc.sin()];
            assert!(close(p.position, want, 1e-6), "{md}: {p:?}");
        }
    }

    /// Timing, not a check (run with `--ignored --nocapture`): 10 000 stations read from
    /// CSV and the path interpolated at 10 000 points, expected well under 0.1 s in a
    /// release build.
    #[test]
    #[ignore]
    fn timing_ten_thousand_stations() {
        let p = write_temp("timing.csv", &long_build_csv());
        let start = std::time::Instant::now();
        let path = WellPath::new(&read_csv(&p).unwrap()).unwrap();
        let mut sum = 0.0;
        for i in 0..10_000 {
            sum += path.at(i as f64 * 0.9999).position[2];
        }
        let elapsed = start.elapsed();
        std::fs::remove_file(p).unwrap();
        println!("10 000 stations read and interpolated at 10 000 points: {elapsed:?} ({sum})");
    }

    #[test]
    fn station_deserialises_strictly() {
        let s: Station =
            serde_json::from_str(r#"{"md_m": 10, "inclination_deg": 2, "azimuth_deg": 3}"#)
                .unwrap();
        assert_eq!(s, st(10.0, 2.0, 3.0));
        assert!(serde_json::from_str::<Station>(
            r#"{"md_m": 10, "inclination_deg": 2, "azimuth_deg": 3, "tvd": 1}"#
        )
        .is_err());
    }
}
