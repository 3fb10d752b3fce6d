//! Python bindings of drillsim: the `drillsim._drillsim` extension module. The Python package
//! `drillsim` (python/drillsim/__init__.py) wraps it: dicts, NumPy arrays, docstrings.
//! Every entry takes and returns plain data (TOML or JSON text, bytes of f64), so the
//! Python side owns the conversions and this file stays a thin layer over the library.

use drillsim::controllers::{Controller, DriveInput, Measurements};
use drillsim::model::Drillstring;
use drillsim::scenario::{validate, Scenario};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use drillsim::error_chain as chain;

fn value_error(e: &dyn std::error::Error) -> PyErr {
    PyValueError::new_err(chain(e))
}

/// A scenario: the parsed file with `--set`-style changes.
#[pyclass(name = "_Scenario", module = "drillsim._drillsim")]
#[derive(Clone)]
struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    #[staticmethod]
    fn default() -> Self {
        PyScenario {
            inner: Scenario::default(),
        }
    }
    #[staticmethod]
    fn from_file(path: &str) -> PyResult<Self> {
        Scenario::from_file(std::path::Path::new(path))
            .map(|inner| PyScenario { inner })
            .map_err(|e| value_error(&e))
    }
    #[staticmethod]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        Scenario::from_toml(text, name)
            .map(|inner| PyScenario { inner })
            .map_err(|e| value_error(&e))
    }
    /// `path=value` with a TOML value, as `--set`.
    fn set(&mut self, assignment: &str) -> PyResult<()> {
        self.inner.set(assignment).map_err(|e| value_error(&e))
    }
    fn validate(&self) -> PyResult<()> {
        validate(&self.inner).map_err(|e| value_error(&e))
    }
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    fn name(&self) -> String {
        self.inner.name.clone()
    }
}

/// A Python callable as the drive: called with the sampled measurements (a dict) and the
/// speed set point, it returns the motor voltage.
struct PyController {
    function: Py<PyAny>,
    period: f64,
}

impl Controller for PyController {
    fn period_s(&self) -> f64 {
        self.period
    }
    fn command(&mut self, m: &Measurements, input: &DriveInput) -> Result<f64, String> {
        Python::attach(|py| {
            let d = PyDict::new(py);
            for (k, v) in measurement_items(m, Some(input)) {
                d.set_item(k, v).map_err(|e| e.to_string())?;
            }
            let out = self.function.call1(py, (d,)).map_err(|e| {
                let text = e.to_string();
                // Keep the exception itself for the caller to re-raise.
                LAST_ERROR.with(|slot| *slot.borrow_mut() = Some(e));
                text
            })?;
            out.extract::<f64>(py)
                .map_err(|_| "the controller must return the motor voltage as a number".to_string())
        })
    }
}

/// A Python object as a bit–rock law (`rock.law = "user"`): its attribute `radius` and its
/// methods `sliding(wob, w) -> (friction, cutting)`, `band(wob)`, `capacity(wob, t_str)`
/// and `rop(wob, w)` (SI units), called at every evaluation of the model.
struct PyBitLaw {
    object: Py<PyAny>,
    radius: f64,
    /// The first exception's text; the run stops with it at the next step.
    failure: std::sync::Mutex<Option<String>>,
}

impl PyBitLaw {
    /// Calls `method` and reads `n` numbers from its result (a number, or a tuple of `n`); on
    /// an exception or a result of the wrong form records the failure and returns zeros.
    fn call<const N: usize>(&self, method: &str, args: &[f64]) -> [f64; N] {
        let result = Python::attach(|py| -> Result<[f64; N], String> {
            let tuple = pyo3::types::PyTuple::new(py, args).map_err(|e| e.to_string())?;
            let out = self.object.call_method1(py, method, tuple).map_err(|e| {
                let text = format!("{method}{args:?} raised {e}");
                LAST_ERROR.with(|slot| *slot.borrow_mut() = Some(e));
                text
            })?;
            let values: Vec<f64> = if N == 1 {
                out.extract::<f64>(py).map(|v| vec![v])
            } else {
                out.extract::<Vec<f64>>(py)
            }
            .map_err(|_| format!("{method} must return {N} number(s)"))?;
            let values: [f64; N] = values
                .try_into()
                .map_err(|_| format!("{method} must return {N} number(s)"))?;
            if values.iter().all(|v| v.is_finite()) {
                Ok(values)
            } else {
                Err(format!(
                    "{method}{args:?} returned {values:?}: must be finite"
                ))
            }
        });
        result.unwrap_or_else(|message| {
            let mut slot = self.failure.lock().unwrap_or_else(|e| e.into_inner());
            slot.get_or_insert(message);
            [0.0; N]
        })
    }
}

impl drillsim::bitlaws::UserBitLaw for PyBitLaw {
    fn radius(&self) -> f64 {
        self.radius
    }
    fn sliding(&self, wob: f64, w: f64) -> drillsim::bitlaws::Tob {
        let [friction, cutting] = self.call::<2>("sliding", &[wob, w]);
        drillsim::bitlaws::Tob {
            total: friction + cutting,
            friction,
            cutting,
        }
    }
    fn band(&self, wob: f64) -> f64 {
        self.call::<1>("band", &[wob])[0]
    }
    fn capacity(&self, wob: f64, t_str: f64) -> f64 {
        self.call::<1>("capacity", &[wob, t_str])[0]
    }
    fn rop(&self, wob: f64, w: f64) -> f64 {
        self.call::<1>("rop", &[wob, w])[0]
    }
    fn failure(&self) -> Option<String> {
        self.failure
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
    fn reset(&self) {
        *self.failure.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

/// Registers a Python object as a bit–rock law under `name` (see `PyBitLaw`).
#[pyfunction]
fn register_bit_law(py: Python<'_>, name: &str, law: Py<PyAny>) -> PyResult<()> {
    let obj = law.bind(py);
    for method in ["sliding", "band", "capacity", "rop"] {
        if !obj.hasattr(method)? {
            return Err(PyValueError::new_err(format!(
                "bit law '{name}': the object has no method {method}; a law needs radius, sliding(wob, w), band(wob), capacity(wob, t_str) and rop(wob, w)"
            )));
        }
    }
    let radius: f64 = obj
        .getattr("radius")
        .and_then(|r| r.extract())
        .map_err(|_| {
            PyValueError::new_err(format!(
                "bit law '{name}': radius must be a number (the bit radius, m)"
            ))
        })?;
    if !(radius.is_finite() && radius > 0.0) {
        return Err(PyValueError::new_err(format!(
            "bit law '{name}': radius = {radius}: must be a finite number > 0 (m)"
        )));
    }
    drillsim::bitlaws::user::register(
        name,
        Box::new(PyBitLaw {
            object: law,
            radius,
            failure: std::sync::Mutex::new(None),
        }),
    )
    .map_err(PyValueError::new_err)
}

thread_local! {
    /// The Python exception a controller raised, to re-raise it from `run`.
    static LAST_ERROR: std::cell::RefCell<Option<PyErr>> = const { std::cell::RefCell::new(None) };
}

/// What `run` returns to the Python wrapper.
#[pyclass(name = "_RunResult", module = "drillsim._drillsim")]
struct PyRunResult {
    #[pyo3(get)]
    columns: Vec<String>,
    data: Vec<f64>,
    #[pyo3(get)]
    metrics_json: String,
    #[pyo3(get)]
    solver_json: String,
    #[pyo3(get)]
    observer_json: Option<String>,
    #[pyo3(get)]
    events: Vec<(f64, String, String)>,
}

#[pymethods]
impl PyRunResult {
    /// The time series, row-major f64 (native byte order), len(columns) per row.
    fn data<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes: Vec<u8> = self.data.iter().flat_map(|v| v.to_ne_bytes()).collect();
        PyBytes::new(py, &bytes)
    }
}

/// A simulation error as a Python exception: a controller's own exception is re-raised as
/// the cause, with the simulated time.
fn sim_error(py: Python<'_>, e: drillsim::sim::SimError) -> PyErr {
    if let Some(err) = LAST_ERROR.with(|slot| slot.borrow_mut().take()) {
        use drillsim::solver::SolveError;
        let (who, t) = match &e {
            drillsim::sim::SimError::Solve(SolveError::ControllerFailed { t, .. }) => {
                ("the controller".to_string(), *t)
            }
            drillsim::sim::SimError::Solve(SolveError::BitLawFailed { t, law, .. }) => {
                (format!("the bit law '{law}'"), *t)
            }
            _ => ("the controller".to_string(), f64::NAN),
        };
        let wrapped = PyRuntimeError::new_err(format!("{who} raised at t = {t:.6} s: {err}"));
        wrapped.set_cause(py, Some(err));
        return wrapped;
    }
    PyRuntimeError::new_err(chain(&e))
}

fn rate_period(rate_hz: f64) -> PyResult<f64> {
    let max = (1.0 / drillsim::sim::MIN_CONTROLLER_PERIOD_S).round();
    if !(rate_hz.is_finite()
        && rate_hz > 0.0
        && 1.0 / rate_hz >= drillsim::sim::MIN_CONTROLLER_PERIOD_S)
    {
        return Err(PyValueError::new_err(format!(
            "rate_hz = {rate_hz}: must lie in (0, {max}] Hz (each update is a step of the integrator)"
        )));
    }
    Ok(1.0 / rate_hz)
}

impl From<drillsim::sim::RunResult> for PyRunResult {
    fn from(r: drillsim::sim::RunResult) -> Self {
        let ncol = if r.observer.is_some() {
            drillsim::sim::NCOL
        } else {
            drillsim::sim::NCOL_WITHOUT_OBSERVER
        };
        let json = |v: &dyn erased::Json| v.json();
        PyRunResult {
            columns: drillsim::sim::COLUMNS[..ncol]
                .iter()
                .map(|c| c.to_string())
                .collect(),
            data: r
                .rows
                .iter()
                .flat_map(|row| row[..ncol].iter().copied())
                .collect(),
            metrics_json: json(&r.metrics),
            solver_json: json(&r.solver),
            observer_json: r.observer.as_ref().map(|o| json(o)),
            events: r
                .events
                .iter()
                .map(|e| (e.time_s, e.kind.to_string(), e.detail.clone()))
                .collect(),
        }
    }
}

/// Runs the scenario; with `controller`, that callable is the drive at `rate_hz`. The GIL
/// is released while the simulation runs (a Python controller takes it at each update).
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, rate_hz=100.0))]
fn run(
    py: Python<'_>,
    scenario: &PyScenario,
    controller: Option<Py<PyAny>>,
    rate_hz: f64,
) -> PyResult<PyRunResult> {
    let s = scenario.inner.clone();
    let model = Drillstring::new(&s).map_err(|e| value_error(&e))?;
    let period = rate_period(rate_hz)?;
    let result = py.detach(
        || -> Result<drillsim::sim::RunResult, drillsim::sim::SimError> {
            let mut stepper = drillsim::sim::Stepper::new(&model)?;
            if let Some(f) = controller {
                stepper.set_controller(Box::new(PyController {
                    function: f,
                    period,
                }))?;
            }
            stepper.advance_to(s.simulation.duration_s, |_| {})?;
            Ok(stepper.finish())
        },
    );
    result.map(PyRunResult::from).map_err(|e| sim_error(py, e))
}

/// A run in steps (`drillsim::sim::Stepper`): advance, read, change, continue, finish.
#[pyclass(name = "_Stepper", module = "drillsim._drillsim")]
struct PyStepper {
    /// None once finished. Python objects may be shared between threads, so the run sits
    /// behind a lock (uncontended: each call takes it once).
    inner: std::sync::Mutex<Option<drillsim::sim::Stepper>>,
    model: Drillstring,
}

impl PyStepper {
    /// Runs `f` on the live run, or says that it is finished.
    fn with<R>(&self, f: impl FnOnce(&mut drillsim::sim::Stepper) -> PyResult<R>) -> PyResult<R> {
        let mut guard = self.inner.try_lock().map_err(|_| {
            PyRuntimeError::new_err(
                "the run is busy: a Stepper cannot be called from its own controller or from two threads at once",
            )
        })?;
        match guard.as_mut() {
            Some(s) => f(s),
            None => Err(PyRuntimeError::new_err(
                "the run is finished; start a new Stepper",
            )),
        }
    }
}

#[pymethods]
impl PyStepper {
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        let model = Drillstring::new(&scenario.inner).map_err(|e| value_error(&e))?;
        let inner = drillsim::sim::Stepper::new(&model).map_err(|e| value_error(&e))?;
        Ok(PyStepper {
            inner: std::sync::Mutex::new(Some(inner)),
            model,
        })
    }
    fn time(&self) -> PyResult<f64> {
        self.with(|s| Ok(s.time()))
    }
    fn duration(&self) -> f64 {
        self.model.params().simulation().duration_s
    }
    fn state(&self) -> PyResult<Vec<f64>> {
        self.with(|s| Ok(s.state().to_vec()))
    }
    fn state_names(&self) -> Vec<String> {
        let plan = self.model.plan();
        (0..plan.n_states())
            .map(|i| plan.state_name(i).to_string())
            .collect()
    }
    fn measurements(&self) -> PyResult<Vec<(String, f64)>> {
        let m = self.with(|s| Ok(s.measurements()))?;
        Ok(measurement_items(&m, None)
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect())
    }
    fn advance_to(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!(
                "t = {t}: must be a finite time (s)"
            )));
        }
        self.with(|s| {
            py.detach(|| s.advance_to(t, |_| {}))
                .map_err(|e| sim_error(py, e))
        })
    }
    fn set_rotary_speed(&self, omega: f64) -> PyResult<()> {
        if !((0.0..=200.0).contains(&omega)) {
            return Err(PyValueError::new_err(format!(
                "rotary speed = {omega}: must lie in [0, 200] rad/s"
            )));
        }
        self.with(|s| {
            s.set_rotary_speed(omega);
            Ok(())
        })
    }
    fn set_controller(&self, controller: Py<PyAny>, rate_hz: f64) -> PyResult<()> {
        let period = rate_period(rate_hz)?;
        self.with(|s| {
            s.set_controller(Box::new(PyController {
                function: controller,
                period,
            }))
            .map_err(|e| value_error(&e))
        })
    }
    fn finish(&self) -> PyResult<PyRunResult> {
        let stepper = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the run is busy"))?
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("the run is already finished"))?;
        Ok(stepper.finish().into())
    }
}

/// The measurements as (name, value) pairs, and with the set point `input` the dict a
/// controller receives.
fn measurement_items(m: &Measurements, input: Option<&DriveInput>) -> Vec<(&'static str, f64)> {
    let mut items = vec![
        ("t", m.t),
        ("current", m.current),
        ("voltage", m.voltage),
        ("table_angle", m.table_angle),
        ("table_speed", m.table_speed),
        ("surface_torque", m.surface_torque),
        ("hook_load", m.hook_load),
        ("bit_angle", m.bit_angle),
        ("bit_speed", m.bit_speed),
    ];
    if let Some(i) = input {
        items.push(("omega_set", i.omega_set));
        items.push(("reference_angle", i.reference_angle));
    }
    items
}

mod erased {
    /// Anything serde serialises, as JSON text.
    pub trait Json {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> String {
            serde_json::to_string(self).unwrap_or_else(|e| format!("\"{e}\""))
        }
    }
}

/// The analyses, as JSON text with the CLI's meanings.
#[pyfunction]
fn modes(scenario: &PyScenario) -> PyResult<String> {
    let r = drillsim::analysis::modes::modes(&scenario.inner).map_err(|e| value_error(&e))?;
    Ok(erased::Json::json(&r))
}

#[pyfunction]
fn stability(scenario: &PyScenario) -> PyResult<String> {
    let r =
        drillsim::analysis::stability::stability(&scenario.inner).map_err(|e| value_error(&e))?;
    Ok(erased::Json::json(&r))
}

#[pyfunction]
fn lqr_gains(scenario: &PyScenario) -> PyResult<String> {
    let p = drillsim::model::Params::new(scenario.inner.clone()).map_err(|e| value_error(&e))?;
    let r =
        drillsim::controllers::lqr::design(&p, &Default::default()).map_err(|e| value_error(&e))?;
    Ok(erased::Json::json(&r))
}

#[pyfunction]
#[pyo3(signature = (scenario, field, lo, hi, tolerance=0.1, simulated=false))]
fn threshold(
    py: Python<'_>,
    scenario: &PyScenario,
    field: &str,
    lo: f64,
    hi: f64,
    tolerance: f64,
    simulated: bool,
) -> PyResult<String> {
    use drillsim::analysis::threshold::Criterion;
    if !(tolerance > 0.0 && tolerance.is_finite() && lo < hi) {
        return Err(PyValueError::new_err(format!(
            "threshold: need lo < hi and tolerance > 0 (got {lo}, {hi}, {tolerance})"
        )));
    }
    let c = if simulated {
        Criterion::Simulated
    } else {
        Criterion::Linear
    };
    let s = scenario.inner.clone();
    let r = py
        .detach(|| drillsim::analysis::threshold::threshold(&s, field, lo, hi, 24, tolerance, c))
        .map_err(|e| value_error(&e))?;
    Ok(erased::Json::json(&r))
}

/// The SoftSpeed tuning of the scenario's string: (P in N m s/rad, I in N m/rad).
#[pyfunction]
fn soft_speed_gains(scenario: &PyScenario) -> PyResult<(f64, f64)> {
    let p = drillsim::model::Params::new(scenario.inner.clone()).map_err(|e| value_error(&e))?;
    Ok(drillsim::sim::soft_speed_gains(&p))
}

/// What `replay` returns: the rows (`drillsim::replay::COLUMNS`), the summary as JSON and
/// the events.
type ReplayOut = (Vec<String>, Py<PyBytes>, String, Vec<(f64, String, String)>);

/// Replays the samples `next` yields through the scenario's observer.
fn replay_samples(
    py: Python<'_>,
    scenario: &PyScenario,
    mapping: &drillsim::record::Mapping,
    window: Option<(f64, f64)>,
    mut next: impl FnMut(&mut drillsim::record::Sample) -> Result<bool, String>,
) -> PyResult<ReplayOut> {
    use drillsim::replay::{Replay, Window, COLUMNS};
    let model = Drillstring::new(&scenario.inner).map_err(|e| value_error(&e))?;
    let window = window.map_or_else(Window::default, |(a, b)| Window {
        start_s: a,
        end_s: b,
    });
    let mut replay = Replay::new(model.params(), mapping, window).map_err(|e| value_error(&e))?;
    let mut data: Vec<f64> = vec![];
    let mut events = vec![];
    let mut sample = drillsim::record::Sample::empty(0.0);
    while next(&mut sample).map_err(PyValueError::new_err)? {
        replay
            .push(&sample, &mut |row, evs| {
                data.extend_from_slice(&row.values);
                events.extend(
                    evs.iter()
                        .map(|e| (e.time_s, e.kind.to_string(), e.detail.clone())),
                );
            })
            .map_err(|e| value_error(&e))?;
    }
    let summary = replay.finish().map_err(|e| value_error(&e))?;
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_ne_bytes()).collect();
    Ok((
        COLUMNS.iter().map(|c| c.to_string()).collect(),
        PyBytes::new(py, &bytes).unbind(),
        erased::Json::json(&summary),
        events,
    ))
}

/// `drillsim calibrate` on a CSV record: the calibration's result as JSON text and the
/// calibrated scenario (the given one with the fitted values).
#[pyfunction]
#[pyo3(signature = (scenario, path, fit, matches, mapping, window, drive_from, smoothing, features, global_evaluations, stages, iterations, starts, seed, jobs, checkpoint, wob_from=None, walks=3))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    scenario: &PyScenario,
    path: &str,
    fit: Vec<(String, f64, f64)>,
    matches: Vec<(String, f64)>,
    mapping: Vec<String>,
    window: Option<(f64, f64)>,
    drive_from: &str,
    smoothing: f64,
    features: bool,
    global_evaluations: usize,
    stages: usize,
    iterations: usize,
    starts: usize,
    seed: u64,
    jobs: Option<usize>,
    checkpoint: Option<String>,
    wob_from: Option<&str>,
    walks: usize,
) -> PyResult<(String, PyScenario)> {
    use drillsim::calibrate::{FitField, Match, Options, Problem, Setup};
    let Some(drive_from) = drillsim::drives::recorded::Imposes::from_name(drive_from) else {
        return Err(PyValueError::new_err(format!(
            "drive_from = {drive_from:?}: the channel that drives the model is \"table_speed\", \"voltage\" or \"surface_torque\""
        )));
    };
    let wob_from = match wob_from {
        None => None,
        Some(name) => Some(drillsim::scenario::WobChannel::from_name(name).ok_or_else(|| {
            PyValueError::new_err(format!(
                "wob_from = {name:?}: the channel that sets the WOB is \"wob\" or \"hook_load\" (None: the scenario's operation)"
            ))
        })?),
    };
    let fit = fit
        .into_iter()
        .map(|(field, lo, hi)| FitField::parse(&format!("{field}:{lo}:{hi}")))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| value_error(&e))?;
    let matches = matches
        .into_iter()
        .map(|(c, w)| Match::parse(&format!("{c}:{w}")))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| value_error(&e))?;
    let record = std::path::absolute(path).unwrap_or_else(|_| path.into());
    // No mapping given: the scenario's `[record] map`.
    let mapping = if mapping.is_empty() {
        scenario.inner.record.map.clone()
    } else {
        mapping
    };
    let window = match window {
        Some(w) => w,
        None => drillsim::calibrate::record_span(&record, &mapping).map_err(|e| value_error(&e))?,
    };
    let setup = Setup {
        scenario: scenario.inner.clone(),
        record,
        map: mapping,
        fit,
        matches,
        window,
        drive_from,
        wob_from,
        smoothing_s: smoothing,
        features,
    };
    let options = Options {
        jobs: jobs.unwrap_or_else(|| Options::default().jobs).max(1),
        global_evaluations,
        stages,
        max_iterations: iterations,
        starts,
        walks,
        seed,
        checkpoint: checkpoint.map(std::path::PathBuf::from),
    };
    options.check().map_err(|e| value_error(&e))?;
    let result = py.detach(|| {
        let problem = Problem::new(&setup)?;
        drillsim::calibrate::calibrate(&problem, &options, &mut |_| true)
    });
    let c = result.map_err(|e| value_error(&e))?;
    let calibrated = c.apply(&scenario.inner).map_err(|e| value_error(&e))?;
    Ok((erased::Json::json(&c), PyScenario { inner: calibrated }))
}

/// The observer on a CSV record file (`drillsim replay`).
#[pyfunction]
#[pyo3(signature = (scenario, path, mapping, window=None))]
fn replay_file(
    py: Python<'_>,
    scenario: &PyScenario,
    path: &str,
    mapping: Vec<String>,
    window: Option<(f64, f64)>,
) -> PyResult<ReplayOut> {
    let entries = if mapping.is_empty() {
        &scenario.inner.record.map
    } else {
        &mapping
    };
    let m = drillsim::record::Mapping::parse(entries).map_err(|e| value_error(&e))?;
    let mut reader = drillsim::record::reader::open(std::path::Path::new(path), &m, None)
        .map_err(|e| value_error(&e))?;
    let m = reader.mapping().clone();
    replay_samples(py, scenario, &m, window, |s| {
        reader.next_sample(s).map_err(|e| e.to_string())
    })
}

/// The observer on columns in memory (a DataFrame's): names and equal-length arrays, each
/// as the bytes of native-endian f64 (8 bytes a value, not a Python float each).
#[pyfunction]
#[pyo3(signature = (scenario, names, columns, mapping, window=None))]
fn replay_columns(
    py: Python<'_>,
    scenario: &PyScenario,
    names: Vec<String>,
    columns: Vec<Vec<u8>>,
    mapping: Vec<String>,
    window: Option<(f64, f64)>,
) -> PyResult<ReplayOut> {
    use drillsim::record::{own_column, Mapping, RecordChannel, DEFAULT_TIME_COLUMNS};
    let m = Mapping::parse(&mapping).map_err(|e| value_error(&e))?;
    let find = |n: &str| names.iter().position(|x| x == n);
    let found = names.join(", ");
    let m = if m.channels.is_empty() && m.time.column.is_none() {
        let own: Vec<RecordChannel> = RecordChannel::ALL
            .into_iter()
            .filter(|&c| find(&own_column(c)).is_some())
            .collect();
        Mapping::own(&own)
    } else {
        m
    };
    let time = match &m.time.column {
        Some(c) => find(c),
        None => DEFAULT_TIME_COLUMNS.iter().find_map(|c| find(c)),
    }
    .ok_or_else(|| {
        PyValueError::new_err(format!(
            "no time column (columns: {found}); map it with time=COLUMN:UNIT"
        ))
    })?;
    let mut cols = vec![];
    for c in &m.channels {
        let k = find(&c.column).ok_or_else(|| {
            PyValueError::new_err(format!(
                "no column `{}` for {} (columns: {found})",
                c.column,
                c.channel.name()
            ))
        })?;
        cols.push((k, c.channel.index(), c.unit.factor));
    }
    let columns: Vec<Vec<f64>> = columns
        .iter()
        .map(|b| {
            b.chunks_exact(8)
                .map(|c| f64::from_ne_bytes(c.try_into().expect("8 bytes")))
                .collect()
        })
        .collect();
    let n = columns.first().map_or(0, Vec::len);
    if columns.iter().any(|c| c.len() != n) || columns.len() != names.len() {
        return Err(PyValueError::new_err("columns of unequal length"));
    }
    let factor = m.time.unit.factor;
    let mut row = 0;
    let mut last = f64::NEG_INFINITY;
    replay_samples(py, scenario, &m, window, |s| {
        if row >= n {
            return Ok(false);
        }
        let t = columns[time][row] * factor;
        if !(t.is_finite() && t > last) {
            return Err(format!(
                "row {row}: time {t} s does not increase from the row before's ({last} s)"
            ));
        }
        last = t;
        s.t = t;
        s.values = [f64::NAN; drillsim::record::CHANNELS];
        for &(k, ch, f) in &cols {
            let v = columns[k][row];
            if v.is_finite() {
                s.values[ch] = v * f;
            }
        }
        row += 1;
        Ok(true)
    })
}

#[pymodule]
fn _drillsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyStepper>()?;
    m.add_function(wrap_pyfunction!(soft_speed_gains, m)?)?;
    m.add_class::<PyRunResult>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(register_bit_law, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(lqr_gains, m)?)?;
    m.add_function(wrap_pyfunction!(threshold, m)?)?;
    m.add_function(wrap_pyfunction!(replay_file, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(replay_columns, m)?)?;
    Ok(())
}
