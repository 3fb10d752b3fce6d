"""drillsim: drillstring stick-slip and bit-bounce simulator and top-drive controller design.

Python bindings of the Rust library (the same model, solver and analyses as the `drillsim`
command line). A scenario is built from the built-in default, a TOML file or TOML text and
changed field by field; `run` simulates it and returns the time series as NumPy arrays.

    import drillsim
    s = drillsim.Scenario.default()          # the paper's Fig. 10 case
    s.set("operation.wob_n", 150e3)
    r = drillsim.run(s)
    r.metrics["stick_slip"], r.timeseries["bit_speed_rad_s"]

Errors in a scenario raise ValueError naming the field, the value and the allowed range.
"""

from __future__ import annotations

import json
from typing import Any, Callable, Optional

import numpy as np

from . import _drillsim

__all__ = [
    "Scenario",
    "RunResult",
    "Stepper",
    "run",
    "register_bit_law",
    "soft_speed_gains",
    "modes",
    "stability",
    "lqr_gains",
    "threshold",
    "replay",
    "ReplayResult",
]


def _toml_literal(value: Any) -> str:
    """A Python value as a TOML value (numbers, strings, booleans, lists of them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    raise TypeError(f"cannot set a {type(value).__name__}: use a number, string, bool or list")


class Scenario:
    """A scenario: every field of the scenario file, with the built-in defaults."""

    def __init__(self, inner: "_drillsim._Scenario"):
        self._inner = inner

    @staticmethod
    def default() -> "Scenario":
        """The built-in default: the paper's Fig. 10 case (4200 m, 15 rad/s, 175 kN)."""
        return Scenario(_drillsim._Scenario.default())

    @staticmethod
    def from_file(path: str) -> "Scenario":
        """A scenario file (TOML); fields not given take the defaults."""
        return Scenario(_drillsim._Scenario.from_file(str(path)))

    @staticmethod
    def from_toml(text: str, source: str = "<text>") -> "Scenario":
        """A scenario from TOML text; `source` names it in error messages."""
        return Scenario(_drillsim._Scenario.from_toml(text, source))

    def set(self, field: str, value: Any) -> "Scenario":
        """Sets one field by its dotted path, as the CLI's --set (e.g. "operation.wob_n")."""
        self._inner.set(f"{field}={_toml_literal(value)}")
        return self

    def validate(self) -> None:
        """Raises ValueError listing every problem, or returns None."""
        self._inner.validate()

    def to_dict(self) -> dict:
        """Every field, as a nested dict."""
        return json.loads(self._inner.to_json())

    @property
    def name(self) -> str:
        return self._inner.name()

    def __repr__(self) -> str:
        return f"Scenario({self.name!r})"


class RunResult:
    """A run: `timeseries` (column name → NumPy array, the CSV's columns), `metrics`,
    `solver`, `observer` (scores, when the observer ran) and `events`."""

    def __init__(self, raw: "_drillsim._RunResult"):
        columns = list(raw.columns)
        data = np.frombuffer(raw.data(), dtype=np.float64).reshape(-1, len(columns))
        self.timeseries = {c: data[:, k].copy() for k, c in enumerate(columns)}
        self.metrics = json.loads(raw.metrics_json)
        self.solver = json.loads(raw.solver_json)
        self.observer = json.loads(raw.observer_json) if raw.observer_json else None
        self.events = [dict(time_s=t, kind=k, detail=d) for t, k, d in raw.events]

    def to_pandas(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.timeseries)


def run(
    scenario: Scenario,
    controller: Optional[Callable[[dict], float]] = None,
    rate_hz: float = 100.0,
) -> RunResult:
    """Runs the scenario. With `controller`, that function is the drive: it is called at
    `rate_hz` with the sampled measurements (a dict: t, current, voltage, table_angle,
    table_speed, surface_torque, hook_load, bit_angle, bit_speed, and the set point:
    omega_set, reference_angle = ω_set integrated by the solver from the table angle plus
    the scenario drive's steady wind-up) and returns the motor voltage (V). An exception in it stops the run and is re-raised (as the cause
    of a RuntimeError that gives the simulated time). The GIL is released while the
    simulation runs, so threads and process pools run cases in parallel."""
    return RunResult(_drillsim.run(scenario._inner, controller, rate_hz))


class ReplayResult:
    """The observer on a record: `timeseries` (column name → NumPy array, the columns of
    `drillsim replay`'s timeseries.csv), `summary` (its summary.json: sources, window,
    estimated metrics, scores against a recorded bit speed) and `events`."""

    def __init__(self, raw):
        columns, data, summary, events = raw
        data = np.frombuffer(data, dtype=np.float64).reshape(-1, len(columns))
        self.timeseries = {c: data[:, k].copy() for k, c in enumerate(columns)}
        self.summary = json.loads(summary)
        self.events = [dict(time_s=t, kind=k, detail=d) for t, k, d in events]

    def to_pandas(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.timeseries)


def _mapping_entries(mapping: Any) -> list:
    """A mapping as the CLI's `CHANNEL=COLUMN:UNIT` strings: from None (drillsim's own
    columns), a dict of channel → "COLUMN:UNIT[:FILL]" or a list of such strings."""
    if mapping is None:
        return []
    if isinstance(mapping, dict):
        return [f"{k}={v}" for k, v in mapping.items()]
    return list(mapping)


def _record_of(record: Any, scenario: Scenario) -> Any:
    """The record given, or (None) the scenario's `[record] file`."""
    if record is not None:
        return record
    file = scenario.to_dict().get("record", {}).get("file") or ""
    if not file:
        raise ValueError("no record: give one, or name it in the scenario's [record] table (file = \"log.csv\")")
    return file


def replay(record: Any, scenario: Scenario, mapping: Any = None, window: Optional[tuple] = None) -> ReplayResult:
    """Runs the scenario's observer on a recorded log (docs/recorded-data.md), as
    `drillsim replay` does. `record` is a CSV file's path, a pandas DataFrame or a dict of
    column name → array (None: the scenario's `[record] file`); `mapping` is a dict of channel → "COLUMN:UNIT[:FILL]" (e.g.
    {"table_speed": "TopRPM:rpm", "hook_load": "HKLD:klbf", "time": "TIME:s"}) or a list of
    "CHANNEL=COLUMN:UNIT" strings; None takes the scenario's `[record] map`, and without
    one reads drillsim's own record columns (a run's record.csv). `window` = (start_s,
    end_s) for the metrics and scores."""
    record = _record_of(record, scenario)
    if mapping is None:
        mapping = scenario.to_dict().get("record", {}).get("map") or None
    entries = _mapping_entries(mapping)
    win = None if window is None else (float(window[0]), float(window[1]))
    if isinstance(record, (str, bytes)) or hasattr(record, "__fspath__"):
        import os

        return ReplayResult(_drillsim.replay_file(scenario._inner, os.fspath(record), entries, win))
    # Only the mapped columns (and the time) are converted: a log's text columns stay out.
    def column_of(entry: str) -> str:
        rest = entry.split("=", 1)[-1]
        parts = rest.rsplit(":", 2)
        if len(parts) == 3 and parts[2] in ("hold", "linear"):
            return parts[0]
        return rest.rsplit(":", 1)[0] if ":" in rest else rest

    wanted = [column_of(e) for e in entries]
    keys = [str(c) for c in record.keys()]
    if not entries:
        wanted = keys
    elif not any(e.startswith("time=") for e in entries):
        wanted += [c for c in ("time", "TIME", "time_s", "Time") if c in keys][:1]
    names, columns = [], []
    for c in record.keys():
        if str(c) not in wanted:
            continue
        a = np.asarray(record[c])
        if a.dtype.kind == "M":
            # Timestamps: seconds from the first (as integers first, so no precision is lost).
            ns = a.astype("datetime64[ns]").astype(np.int64)
            a = (ns - ns[0]).astype(np.float64) * 1e-9 if len(ns) else ns.astype(np.float64)
        elif a.dtype.kind not in "iuf":
            raise ValueError(f"column {c!r} holds {a.dtype}, not numbers or timestamps")
        a = a.astype(np.float64)
        if np.isinf(a).any():
            raise ValueError(f"column {c!r} holds an infinite value")
        names.append(str(c))
        columns.append(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return ReplayResult(_drillsim.replay_columns(scenario._inner, names, columns, entries, win))


def calibrate(
    scenario: Scenario,
    record: Any,
    fit: dict,
    match: Any,
    mapping: Any = None,
    window: Optional[tuple] = None,
    drive_from: str = "table_speed",
    smoothing: float = 1.0,
    features: bool = True,
    global_evaluations: int = 48,
    stages: int = 4,
    iterations: int = 16,
    starts: int = 3,
    seed: int = 1,
    jobs: Optional[int] = None,
    checkpoint: Any = None,
    wob_from: Optional[str] = None,
    walks: int = 3,
) -> dict:
    """Fits scenario fields to a recorded log, as `drillsim calibrate` does
    (docs/recorded-data.md). `record` is a CSV file's path (None: the scenario's `[record]
    file`); `drive_from` the recorded channel that drives the model ("table_speed",
    "voltage" or "surface_torque"); `wob_from` the one that sets the WOB ("wob" or
    "hook_load"; None: the scenario's operation); `fit` maps each field to its
    bounds, {"rock.friction_mu0": (0.02, 0.2)} (the scenario's value is the start);
    `match` is a list of channels or a dict of channel → weight; `mapping` as in
    `replay`; `window` = (start_s, end_s) of the record [default: all of it]; `walks` as
    `--walks` (refinements continued along a flat valley the probe finds). Returns a
    dict: the calibration (fields with value, std and note; correlation; misfits;
    refinements) and "scenario", the given scenario with the fitted values."""
    import json
    import os

    record = _record_of(record, scenario)
    entries = _mapping_entries(mapping)
    matches = list(match.items()) if isinstance(match, dict) else [(m, 1.0) for m in match]
    fits = [(str(k), float(lo), float(hi)) for k, (lo, hi) in fit.items()]
    path = os.fspath(record)
    win = None if window is None else (float(window[0]), float(window[1]))
    text, calibrated = _drillsim.calibrate(
        scenario._inner, path, fits, [(str(c), float(w)) for c, w in matches], entries, win,
        drive_from, float(smoothing), bool(features), int(global_evaluations), int(stages),
        int(iterations), int(starts), int(seed), jobs,
        None if checkpoint is None else os.fspath(checkpoint), wob_from, int(walks),
    )
    out = json.loads(text)
    out["scenario"] = Scenario(calibrated)
    return out


class Stepper:
    """A run in steps, for co-simulation: `advance_to(t)`, read `time`, `state` and
    `measurements()`, change the set point or the drive, continue, then `finish()` for the
    same result as `run`. Each advance releases the GIL.

    >>> st = Stepper(Scenario.default().set("simulation.duration_s", 4).set("simulation.metrics_window_s", 2))
    >>> st.advance_to(2.0); st.set_rotary_speed(20.0); st.advance_to(4.0)
    >>> r = st.finish()
    """

    def __init__(self, scenario: Scenario):
        self._inner = _drillsim._Stepper(scenario._inner)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._inner.time()

    @property
    def duration(self) -> float:
        """The scenario's `simulation.duration_s` (s)."""
        return self._inner.duration()

    @property
    def state(self) -> np.ndarray:
        """The state vector; `state_names` names its entries."""
        return np.asarray(self._inner.state())

    @property
    def state_names(self) -> list:
        """The name of each state (element of the bond graph)."""
        return list(self._inner.state_names())

    def measurements(self) -> dict:
        """The live surface and downhole measurements at the current state (noise-free)."""
        return dict(self._inner.measurements())

    def advance_to(self, t: float) -> None:
        """Advances the run to time `t` (s); a time at or before the current one does
        nothing. A simulation error, or a `t` beyond the scenario's duration, raises
        RuntimeError."""
        self._inner.advance_to(float(t))

    def set_rotary_speed(self, omega: float) -> None:
        """Steps the rotary speed set point to `omega` (rad/s) from now on."""
        self._inner.set_rotary_speed(float(omega))

    def set_controller(self, controller: Callable[[dict], float], rate_hz: float = 100.0) -> None:
        """Makes `controller` the drive from now on (as `run(..., controller=...)`)."""
        self._inner.set_controller(controller, float(rate_hz))

    def finish(self) -> RunResult:
        """Ends the run: its time series, metrics over the scenario's window and events."""
        return RunResult(self._inner.finish())


def register_bit_law(name: str, law: Any) -> None:
    """Registers a bit–rock law of your own under `name`; a scenario runs it with
    `rock.law = "user"` and `rock.user_law = name` (the stick state, events and outputs are
    the library's). `law` has the attribute `radius` (the bit radius, m) and the methods

    - `sliding(wob, w)` -> (friction, cutting): the torque on bit (N m) while the bit slips
      at speed w (rad/s, w != 0) under the WOB wob (N, >= 0);
    - `band(wob)`: the half-width of the stick band (rad/s);
    - `capacity(wob, t_str)`: the torque a stuck bit holds against the string torque's
      direction (N m);
    - `rop(wob, w)`: the rate of penetration (m/s, >= 0).

    They are called at every evaluation of the model (a few per integration step); an
    exception, or a result that is not finite, stops the run with a RuntimeError naming the
    law and the time, the exception as its cause. Registering a name again replaces the law.
    """
    _drillsim.register_bit_law(name, law)


def soft_speed_gains(scenario: Scenario) -> tuple:
    """The SoftSpeed tuning the built-in `soft-speed` drive uses on this string:
    (P in N m s/rad, I in N m/rad)."""
    return tuple(_drillsim.soft_speed_gains(scenario._inner))


def modes(scenario: Scenario) -> dict:
    """Natural frequencies and mode shapes (as `drillsim modes --json`)."""
    return json.loads(_drillsim.modes(scenario._inner))


def stability(scenario: Scenario) -> dict:
    """Linear stability of steady drilling (as `drillsim stability --json`)."""
    return json.loads(_drillsim.stability(scenario._inner))


def lqr_gains(scenario: Scenario) -> dict:
    """The LQR design at the scenario's depth (as `drillsim lqr`)."""
    return json.loads(_drillsim.lqr_gains(scenario._inner))


def threshold(
    scenario: Scenario,
    field: str = "operation.rotary_speed_rad_s",
    lo: float = 1.0,
    hi: float = 80.0,
    tolerance: float = 0.1,
    simulated: bool = False,
) -> dict:
    """The threshold of `field` at the scenario's WOB (as `drillsim threshold`)."""
    return json.loads(
        _drillsim.threshold(scenario._inner, field, lo, hi, tolerance, simulated)
    )
