//! Sweeps: many runs of one base scenario, each with its own field values — grids over
//! any field, zipped axes and Monte Carlo samples (docs/sweeps.md).
//!
//! A sweep file names the base scenario and its axes; [`Sweep::expand`] turns it into an
//! ordered list of [`Case`]s (deterministic for a file and a seed), [`Sweep::validate`]
//! checks every case before anything runs, and [`run_case`] runs one. [`Prepared`] is a
//! sweep file read, expanded and validated, with the fingerprint of its results: what every
//! command on a sweep starts from. Parallelism, resumption, result files, shards and maps
//! belong to the front end (the CLI's `sweep` and `merge`).

pub(crate) mod sample;

pub use sample::{latin_hypercube, normal_quantile, SplitMix64};

use crate::model::{Drillstring, Params};
use crate::scenario::{Scenario, ScenarioError};
use serde::{Deserialize, Serialize};

/// Errors of a sweep file and of its expansion.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep text is not valid TOML or does not fit the sweep's fields.
    #[error("sweep file '{path}' is not valid: {message}")]
    Parse {
        /// The file's path (or the text's origin).
        path: String,
        /// What is wrong, and where.
        message: String,
    },
    /// An axis or a random field is malformed.
    #[error("{at}: {message}")]
    Axis {
        /// Which axis or field (`axis[1]`, `random.field[0]`).
        at: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The base scenario cannot be loaded or changed.
    #[error("base scenario")]
    Base(#[source] ScenarioError),
    /// The sweep file cannot be read.
    #[error("cannot read sweep file '{path}'")]
    Read {
        /// The file's path.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The sweep file is too large, or not text.
    #[error("sweep file '{path}' is {message}")]
    NotText {
        /// The file's path.
        path: String,
        /// What it is instead.
        message: String,
    },
    /// The sweep cannot be written out as its canonical text (for the fingerprint).
    #[error("sweep file")]
    Canonical(#[source] toml::ser::Error),
    /// A case's values make an invalid scenario.
    #[error("case {case} ({overrides})")]
    Case {
        /// The case's index.
        case: usize,
        /// Its field values, as `field=value, …`.
        overrides: String,
        /// Why it is invalid.
        #[source]
        source: ScenarioError,
    },
}

/// A sweep file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// The sweep's name: the default output folder `out/sweeps/<name>`.
    #[serde(default = "default_name")]
    pub name: String,
    /// What the sweep shows.
    #[serde(default)]
    pub description: String,
    /// The base scenario every case starts from.
    #[serde(default)]
    pub base: Base,
    /// Grid axes, outermost first; axes with the same `zip` label advance together.
    #[serde(default)]
    pub axis: Vec<Axis>,
    /// Monte Carlo samples, crossed with the grid (each grid point gets every sample).
    #[serde(default)]
    pub random: Option<Random>,
    /// What each case computes: "simulated" (default: a run, its metrics), "linear" (the
    /// stability of steady drilling at the case's operating point, `drillsim stability`)
    /// or "both".
    #[serde(default)]
    pub criterion: SweepCriterion,
}

/// What a sweep's case computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepCriterion {
    /// A simulation from the scenario's initial state: the metrics.
    #[default]
    Simulated,
    /// The linearisation of steady drilling: the largest growth rate and stability.
    Linear,
    /// Both.
    Both,
}

fn default_name() -> String {
    "sweep".into()
}

/// The base scenario: a scenario file (relative to the sweep file) or the built-in Fig. 10
/// case, and `--set`-style overrides.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// A scenario file; empty = the built-in default (the paper's Fig. 10 case).
    #[serde(default)]
    pub scenario: String,
    /// A named preset applied on top (`paper-text`, `paper-frequencies`).
    #[serde(default)]
    pub preset: String,
    /// Overrides, each `path.to.field=value` as `--set` takes them.
    #[serde(default)]
    pub set: Vec<String>,
}

/// One grid axis: a field and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// The scenario field, as `--set` names it (`operation.wob_n`).
    pub field: String,
    /// Explicit values (numbers, strings or booleans).
    #[serde(default)]
    pub values: Vec<toml::Value>,
    /// `start:stop:step` (stop included when on the grid).
    #[serde(default)]
    pub range: String,
    /// With `from` and `to`: this many values, evenly spaced.
    #[serde(default)]
    pub count: Option<usize>,
    /// First value of a counted axis.
    #[serde(default)]
    pub from: Option<f64>,
    /// Last value of a counted axis.
    #[serde(default)]
    pub to: Option<f64>,
    /// "linear" (default) or "log" spacing of a counted axis.
    #[serde(default)]
    pub scale: Scale,
    /// Axes with the same label are zipped: their k-th values go together.
    #[serde(default)]
    pub zip: String,
}

/// Spacing of a counted axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced logarithms (from, to > 0).
    Log,
}

/// Monte Carlo sampling of some fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Random {
    /// Number of samples.
    pub samples: usize,
    /// "latin-hypercube" (default: one sample per stratum of each field) or "independent".
    #[serde(default)]
    pub method: Method,
    /// Seed: the same seed gives the same samples.
    #[serde(default)]
    pub seed: u64,
    /// The sampled fields.
    pub field: Vec<RandomField>,
}

/// How the samples are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// One sample in each of `samples` equal-probability strata per field, randomly paired.
    #[default]
    LatinHypercube,
    /// Independent draws.
    Independent,
}

/// A sampled field and its distribution: `uniform = [lo, hi]` or `normal = [mean, sd]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomField {
    /// The scenario field.
    pub field: String,
    /// Uniform on [lo, hi].
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    /// Normal with this mean and standard deviation.
    #[serde(default)]
    pub normal: Option<[f64; 2]>,
}

/// One case: its index in the expansion and its field values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Case {
    /// Position in the expansion (0-based): the case's identity across runs and shards.
    pub index: usize,
    /// (field, value) in the order of the sweep file's axes, then the random fields.
    pub values: Vec<(String, toml::Value)>,
}

impl Case {
    /// The values as `field=value, …`.
    pub fn describe(&self) -> String {
        self.values
            .iter()
            .map(|(f, v)| format!("{f}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Most cases a sweep may expand to: beyond it a sweep file is almost surely a mistake
/// (a step too small), and the case list alone would take gigabytes.
pub const MAX_CASES: usize = 10_000_000;

impl Sweep {
    /// Parses a sweep file's text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, SweepError> {
        crate::scenario::parse_toml(text).map_err(|message| SweepError::Parse {
            path: origin.into(),
            message,
        })
    }

    /// The base scenario: read from `dir` (the sweep file's folder) when it names a file,
    /// with the preset and the overrides applied.
    pub fn base_scenario(&self, dir: &std::path::Path) -> Result<Scenario, SweepError> {
        let mut s = if self.base.scenario.is_empty() {
            Scenario::default()
        } else {
            Scenario::from_file(&dir.join(&self.base.scenario)).map_err(SweepError::Base)?
        };
        if !self.base.preset.is_empty() {
            s.apply_preset(&self.base.preset)
                .map_err(SweepError::Base)?;
        }
        for a in &self.base.set {
            s.set(a).map_err(SweepError::Base)?;
        }
        Ok(s)
    }

    /// Every case in order: the grid row-major (the first axis, or zip group, outermost),
    /// each grid point crossed with every random sample (the sample innermost).
    pub fn expand(&self) -> Result<Vec<Case>, SweepError> {
        // Zip groups: axes with the same non-empty label form one dimension, placed where
        // its first axis is.
        let mut dims: Vec<Vec<(String, Vec<toml::Value>)>> = vec![];
        let mut labels: Vec<String> = vec![];
        for (k, a) in self.axis.iter().enumerate() {
            let values = axis_values(a).map_err(|message| SweepError::Axis {
                at: format!("axis[{k}] ({})", a.field),
                message,
            })?;
            match labels.iter().position(|l| !a.zip.is_empty() && *l == a.zip) {
                Some(d) => {
                    let len = dims[d][0].1.len();
                    if values.len() != len {
                        return Err(SweepError::Axis {
                            at: format!("axis[{k}] ({})", a.field),
                            message: format!(
                                "has {} values but the axes zipped with it (zip = \"{}\") have {len}",
                                values.len(),
                                a.zip
                            ),
                        });
                    }
                    dims[d].push((a.field.clone(), values));
                }
                None => {
                    labels.push(a.zip.clone());
                    dims.push(vec![(a.field.clone(), values)]);
                }
            }
        }
        let samples = match &self.random {
            Some(r) => random_samples(r)?,
            None => vec![vec![]],
        };
        let grid: usize = dims
            .iter()
            .map(|d| d[0].1.len())
            .try_fold(1usize, |acc, n| acc.checked_mul(n))
            .unwrap_or(usize::MAX);
        let total = grid.saturating_mul(samples.len());
        if total == 0 {
            return Err(SweepError::Axis {
                at: "sweep".into(),
                message: "expands to no case".into(),
            });
        }
        if total > MAX_CASES {
            return Err(SweepError::Axis {
                at: "sweep".into(),
                message: format!("expands to {total} cases; at most {MAX_CASES} are allowed"),
            });
        }
        let mut cases = Vec::with_capacity(total);
        let mut digits = vec![0usize; dims.len()];
        for _ in 0..grid {
            let mut point = vec![];
            for (d, &i) in dims.iter().zip(&digits) {
                for (field, values) in d {
                    point.push((field.clone(), values[i].clone()));
                }
            }
            for sample in &samples {
                let mut values = point.clone();
                values.extend(sample.iter().cloned());
                cases.push(Case {
                    index: cases.len(),
                    values,
                });
            }
            // Advance the mixed-radix counter, the last dimension fastest.
            for d in (0..dims.len()).rev() {
                digits[d] += 1;
                if digits[d] < dims[d][0].1.len() {
                    break;
                }
                digits[d] = 0;
            }
        }
        Ok(cases)
    }

    /// Every case's scenario is valid: all cases are checked, and the first invalid one is
    /// reported with its field values (nothing runs before this passes).
    pub fn validate(&self, base: &Scenario, cases: &[Case]) -> Result<(), SweepError> {
        for c in cases {
            case_params(base, c)?;
        }
        Ok(())
    }
}

/// The base scenario with the case's values, validated.
pub fn case_params(base: &Scenario, case: &Case) -> Result<Params, SweepError> {
    let wrap = |source| SweepError::Case {
        case: case.index,
        overrides: case.describe(),
        source,
    };
    let mut s = base.clone();
    s.set_values(&case.values).map_err(wrap)?;
    Params::new(s).map_err(wrap)
}

fn axis_values(a: &Axis) -> Result<Vec<toml::Value>, String> {
    let ways = [!a.values.is_empty(), !a.range.is_empty(), a.count.is_some()];
    if ways.iter().filter(|w| **w).count() != 1 {
        return Err(
            "give exactly one of values = [...], range = \"start:stop:step\" or count = N with from and to"
                .into(),
        );
    }
    if !a.values.is_empty() {
        return Ok(a.values.clone());
    }
    if !a.range.is_empty() {
        let parts: Vec<f64> = a
            .range
            .split(':')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("range = \"{}\": expected start:stop:step", a.range))?;
        let [start, stop, step] = parts[..] else {
            return Err(format!("range = \"{}\": expected start:stop:step", a.range));
        };
        if !(start.is_finite() && stop.is_finite() && step.is_finite() && step > 0.0) {
            return Err(format!(
                "range = \"{}\": start and stop must be finite and step a finite number > 0",
                a.range
            ));
        }
        if stop < start {
            return Err(format!("range = \"{}\": stop is below start", a.range));
        }
        // The stop is included when it lies on the grid (to a rounding of 1e-9 steps).
        let n = ((stop - start) / step + 1e-9).floor();
        if n >= MAX_CASES as f64 {
            return Err(format!(
                "range = \"{}\" has more than {MAX_CASES} values",
                a.range
            ));
        }
        return Ok((0..=n as usize)
            .map(|k| toml::Value::Float(start + k as f64 * step))
            .collect());
    }
    let n = a.count.unwrap_or(0);
    let (Some(from), Some(to)) = (a.from, a.to) else {
        return Err("count = N needs from and to".into());
    };
    if n == 0 || n > MAX_CASES {
        return Err(format!("count = {n}: must lie in [1, {MAX_CASES}]"));
    }
    if !(from.is_finite() && to.is_finite()) {
        return Err("from and to must be finite".into());
    }
    let at = |k: usize| {
        if n == 1 {
            return from;
        }
        let f = k as f64 / (n - 1) as f64;
        match a.scale {
            Scale::Linear => from + f * (to - from),
            Scale::Log => (from.ln() + f * (to.ln() - from.ln())).exp(),
        }
    };
    if a.scale == Scale::Log && !(from > 0.0 && to > 0.0) {
        return Err(format!(
            "scale = \"log\" needs from and to > 0 (got {from}, {to})"
        ));
    }
    Ok((0..n).map(|k| toml::Value::Float(at(k))).collect())
}

/// The samples of a `[random]` section: `samples` rows of (field, value).
fn random_samples(r: &Random) -> Result<Vec<Vec<(String, toml::Value)>>, SweepError> {
    let at = |k: usize| format!("random.field[{k}]");
    if r.samples == 0 || r.samples > MAX_CASES {
        return Err(SweepError::Axis {
            at: "random".into(),
            message: format!("samples = {}: must lie in [1, {MAX_CASES}]", r.samples),
        });
    }
    if r.field.is_empty() {
        return Err(SweepError::Axis {
            at: "random".into(),
            message: "needs at least one [[random.field]]".into(),
        });
    }
    let mut rng = SplitMix64::new(r.seed);
    let mut columns = vec![];
    for (k, f) in r.field.iter().enumerate() {
        let u: Vec<f64> = match r.method {
            Method::LatinHypercube => latin_hypercube(r.samples, &mut rng),
            Method::Independent => (0..r.samples).map(|_| rng.uniform()).collect(),
        };
        let values: Vec<f64> = match (f.uniform, f.normal) {
            (Some([lo, hi]), None) if lo.is_finite() && hi.is_finite() && lo <= hi => {
                u.iter().map(|u| lo + u * (hi - lo)).collect()
            }
            (None, Some([mean, sd])) if mean.is_finite() && sd.is_finite() && sd >= 0.0 => u
                .iter()
                // u = 0 has probability 2⁻⁵³; keep the quantile finite.
                .map(|u| mean + sd * normal_quantile(u.max(1e-300)))
                .collect(),
            _ => {
                return Err(SweepError::Axis {
                    at: format!("{} ({})", at(k), f.field),
                    message: "give one of uniform = [lo, hi] (finite, lo ≤ hi) or normal = [mean, sd] (finite, sd ≥ 0)".into(),
                })
            }
        };
        columns.push((f.field.clone(), values));
    }
    Ok((0..r.samples)
        .map(|i| {
            columns
                .iter()
                .map(|(f, v)| (f.clone(), toml::Value::Float(v[i])))
                .collect()
        })
        .collect())
}

/// Larger sweep files are not sweep files.
pub const MAX_SWEEP_FILE_BYTES: u64 = 1 << 20;

/// A sweep file read, expanded and validated: what every command on a sweep needs.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The sweep as parsed.
    pub sweep: Sweep,
    /// Its base scenario.
    pub base: Scenario,
    /// Every case, in order.
    pub cases: Vec<Case>,
    /// What identifies the sweep's results: its canonical text and the base scenario's.
    pub fingerprint: String,
}

impl Prepared {
    /// Reads, expands and validates a sweep file: one bad case value fails here, before any
    /// case runs, naming the case and the field.
    pub fn load(file: &std::path::Path) -> Result<Self, SweepError> {
        use std::io::Read;
        let path = file.display().to_string();
        // Read through a cap, not by the size the file claims: /dev/zero claims 0 bytes.
        let mut bytes = vec![];
        std::fs::File::open(file)
            .and_then(|f| f.take(MAX_SWEEP_FILE_BYTES + 1).read_to_end(&mut bytes))
            .map_err(|source| SweepError::Read {
                path: path.clone(),
                source,
            })?;
        if bytes.len() as u64 > MAX_SWEEP_FILE_BYTES {
            return Err(SweepError::NotText {
                path,
                message: format!(
                    "larger than {MAX_SWEEP_FILE_BYTES} bytes; a sweep file is a short TOML file"
                ),
            });
        }
        let text = String::from_utf8(bytes).map_err(|e| SweepError::NotText {
            path: path.clone(),
            message: format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        })?;
        let sweep = Sweep::from_toml(&text, &path)?;
        sweep.prepare(file.parent().unwrap_or(std::path::Path::new(".")))
    }
}

impl Sweep {
    /// Expands and validates the sweep, its base scenario paths relative to `dir`.
    pub fn prepare(self, dir: &std::path::Path) -> Result<Prepared, SweepError> {
        let base = self.base_scenario(dir)?;
        let cases = self.expand()?;
        self.validate(&base, &cases)?;
        let canonical = toml::to_string(&self).map_err(SweepError::Canonical)?;
        let fingerprint = format!(
            "{:016x}",
            fnv1a(format!("{canonical}\n--\n{}", base.to_toml()).as_bytes())
        );
        Ok(Prepared {
            sweep: self,
            base,
            cases,
            fingerprint,
        })
    }
}

/// FNV-1a, 64 bits: a fingerprint of a text (not a security hash; it tells two sweep files,
/// or two sets of changes, apart).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Whether case `index` belongs to shard `k` of `n` (1-based `k`): round robin, so each
/// shard gets every n-th case of every region of the grid and the shards' costs balance.
pub fn in_shard(index: usize, k: usize, n: usize) -> bool {
    index % n == k - 1
}

/// What one case gave.
#[derive(Clone, Debug, Serialize)]
pub struct CaseOutcome {
    /// The case's index.
    pub case: usize,
    /// "ok" or "failed".
    pub status: &'static str,
    /// Why it failed (the whole error chain).
    pub error: Option<String>,
    /// The metrics over the metrics window (SPEC §8), when it ran.
    pub metrics: Option<crate::sim::metrics::Metrics>,
    /// The solver's work: accepted and rejected steps, RHS evaluations, events.
    pub steps: Option<u64>,
    /// Rejected steps.
    pub rejected_steps: Option<u64>,
    /// Right-hand-side evaluations.
    pub rhs_evals: Option<u64>,
    /// Located events.
    pub events: Option<u64>,
    /// Linear criterion: the largest growth rate of steady drilling (1/s).
    pub max_growth_rate_1_s: Option<f64>,
    /// Linear criterion: steady drilling is stable.
    pub linear_stable: Option<bool>,
}

/// Runs one case of `base`; a failure is an outcome, not an error, so that a sweep goes on.
/// `keep_rows` returns the time series too (simulated criterion).
pub fn run_case(
    base: &Scenario,
    case: &Case,
    criterion: SweepCriterion,
    keep_rows: bool,
) -> (CaseOutcome, Option<crate::sim::RunResult>) {
    let mut o = CaseOutcome {
        case: case.index,
        status: "ok",
        error: None,
        metrics: None,
        steps: None,
        rejected_steps: None,
        rhs_evals: None,
        events: None,
        max_growth_rate_1_s: None,
        linear_stable: None,
    };
    let chain = |e: &dyn std::error::Error| crate::error_chain(e);
    let params = match case_params(base, case) {
        Ok(p) => p,
        Err(e) => {
            o.status = "failed";
            o.error = Some(chain(&e));
            return (o, None);
        }
    };
    let mut failures = vec![];
    if criterion != SweepCriterion::Simulated {
        match crate::analysis::stability::stability_of(
            &params,
            crate::analysis::stability::SpectrumPath::Auto,
        ) {
            Ok(r) => {
                o.max_growth_rate_1_s = Some(r.max_growth_rate);
                o.linear_stable = Some(r.stable && r.sampled.as_ref().is_none_or(|l| l.stable));
            }
            Err(e) => failures.push(format!("linear: {}", chain(&e))),
        }
    }
    let mut rows = None;
    if criterion != SweepCriterion::Linear {
        let run = Drillstring::from_params(params)
            .map_err(|e| chain(&e))
            .and_then(|m| crate::sim::run(&m, |_| {}).map_err(|e| chain(&e)));
        match run {
            Ok(r) => {
                o.metrics = Some(r.metrics.clone());
                o.steps = Some(r.solver.steps);
                o.rejected_steps = Some(r.solver.rejected_steps);
                o.rhs_evals = Some(r.solver.rhs_evals);
                o.events = Some(r.solver.events);
                rows = keep_rows.then_some(r);
            }
            Err(e) => failures.push(e),
        }
    }
    if !failures.is_empty() {
        o.status = "failed";
        o.error = Some(failures.join("; "));
    }
    (o, rows)
}
