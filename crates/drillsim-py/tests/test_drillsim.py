"""The Python package against the library and the CLI (run by scripts/python-tests.sh)."""

import json
import pathlib
import subprocess
import threading

import numpy as np
import pytest

import drillsim

ROOT = pathlib.Path(__file__).resolve().parents[3]
CLI = ROOT / "target" / "release" / "drillsim"


def test_default_run_matches_the_cli_bit_for_bit(tmp_path):
    r = drillsim.run(drillsim.Scenario.default())
    subprocess.run([str(CLI), "run", "--quiet", "--out", str(tmp_path)], check=True)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert r.metrics == summary["metrics"]
    assert r.metrics["stick_slip"] and r.metrics["bit_bounce"]
    # The time series are the CSV's columns.
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert list(r.timeseries) == header
    assert len(r.timeseries["time_s"]) == r.timeseries["bit_speed_rad_s"].shape[0] == 10001


def test_a_bad_field_or_value_raises_naming_it():
    with pytest.raises(ValueError, match="wobb"):
        drillsim.Scenario.default().set("operation.wobb", 1.0)
    s = drillsim.Scenario.default().set("operation.wob_n", -5.0)
    with pytest.raises(ValueError, match=r"operation.wob_n = -5: must be a finite number > 0"):
        drillsim.run(s)
    with pytest.raises(ValueError, match="2 problems"):
        s.set("string.collar.segments", 0).validate()


def test_scenarios_from_toml_and_files_and_to_dict():
    s = drillsim.Scenario.from_toml('name = "fast"\n[operation]\nrotary_speed_rad_s = 24.0\n')
    assert s.name == "fast" and s.to_dict()["operation"]["rotary_speed_rad_s"] == 24.0
    f = drillsim.Scenario.from_file(str(ROOT / "scenarios" / "fig11.toml"))
    assert f.to_dict()["drive"]["kind"] == "lqr"
    with pytest.raises(ValueError, match="notes.toml"):
        drillsim.Scenario.from_toml("[operation]\nwob = 1\n", "notes.toml")


def test_a_python_controller_reproduces_the_built_in_drive_it_copies():
    # The conventional drive sampled at 100 Hz, and a Python function returning the same
    # V_ref at 100 Hz: the same bit speed to 1e-9.
    s = drillsim.Scenario.default().set("measurement.drive_rate_hz", 100.0)
    s.set("simulation.duration_s", 20.0).set("simulation.metrics_window_s", 5.0)
    builtin = drillsim.run(s)
    v_ref = builtin.timeseries["motor_voltage_v"][0]
    calls = []

    def constant(m):
        calls.append(m["t"])
        return v_ref

    custom = drillsim.run(s, controller=constant, rate_hz=100.0)
    assert len(calls) >= 2000
    diff = np.abs(builtin.timeseries["bit_speed_rad_s"] - custom.timeseries["bit_speed_rad_s"])
    assert diff.max() <= 1e-9


class SoftSpeedPI:
    """The soft-speed drive written in Python: a PI on the table speed whose integral acts
    as a virtual spring, T_v = I (θ_ref − φ_rt) + P (ω_set − φ̇_rt), made by the motor
    through a current loop, V = R_m I_c + n K_m φ̇_rt + L ω_c (I_c − I) with I_c = T_v/(n K_m).
    θ_ref is the dict's `reference_angle`: ω_set integrated by the solver, from the table
    angle plus the steady wind-up of the scenario's drive (here soft-speed's)."""

    def __init__(self, scenario):
        d = scenario.to_dict()
        mo = d["motor"]
        self.p, self.i = drillsim.soft_speed_gains(scenario)
        self.n_km = mo["gear_ratio"] * mo["torque_constant_n_m_a"]
        self.r, self.l = mo["resistance_ohm"], mo["inductance_h"]
        self.wc = d["drive"]["current_loop_rad_s"]

    def __call__(self, m):
        torque = self.i * (m["reference_angle"] - m["table_angle"]) + self.p * (m["omega_set"] - m["table_speed"])
        i_cmd = torque / self.n_km
        return self.r * i_cmd + self.n_km * m["table_speed"] + self.l * self.wc * (i_cmd - m["current"])


def test_a_python_pi_reproduces_the_built_in_soft_speed_drive():
    # The same gains and the same 100 Hz rate: the same bit speed to 1e-9 rad/s.
    s = drillsim.Scenario.default().set("drive.kind", "soft-speed")
    s.set("measurement.drive_rate_hz", 100.0)
    s.set("simulation.duration_s", 20.0).set("simulation.metrics_window_s", 5.0)
    builtin = drillsim.run(s)
    custom = drillsim.run(s, controller=SoftSpeedPI(s), rate_hz=100.0)
    diff = np.abs(builtin.timeseries["bit_speed_rad_s"] - custom.timeseries["bit_speed_rad_s"])
    assert diff.max() <= 1e-9, diff.max()
    # Not a trivial agreement: the bit speed moves by rad/s over the run.
    assert np.ptp(builtin.timeseries["bit_speed_rad_s"]) > 1.0


def test_the_stepper_runs_in_steps_and_changes_set_points_and_drives():
    s = drillsim.Scenario.default().set("simulation.duration_s", 6.0)
    s.set("simulation.metrics_window_s", 2.0)
    # In steps without changes: the same metrics as one run (within the restart's rounding).
    st = drillsim.Stepper(s)
    assert st.time == 0.0 and st.duration == 6.0
    assert len(st.state) == len(st.state_names)
    for t in (1.5, 3.0, 6.0):
        st.advance_to(t)
        assert st.time == t
    stepped = st.finish()
    whole = drillsim.run(s)
    assert abs(stepped.metrics["bit_speed_mean_rad_s"] - whole.metrics["bit_speed_mean_rad_s"]) < 1e-3
    with pytest.raises(RuntimeError, match="finished"):
        st.advance_to(7.0)
    # A new set point mid-run: the table follows it.
    st = drillsim.Stepper(s)
    st.advance_to(2.0)
    assert abs(st.measurements()["table_speed"] - 15.0) < 0.5
    st.set_rotary_speed(20.0)
    st.advance_to(6.0)
    assert abs(st.measurements()["table_speed"] - 20.0) < 0.5
    # A Python drive from 2 s on: a constant voltage at the first update's value.
    st = drillsim.Stepper(s)
    st.advance_to(2.0)
    held = []

    def hold(m):
        if not held:
            held.append(m["voltage"])
        return held[0]

    st.set_controller(hold, rate_hz=50.0)
    st.advance_to(6.0)
    r = st.finish()
    after = r.timeseries["time_s"] > 2.1
    assert np.allclose(r.timeseries["motor_voltage_v"][after], held[0])
    with pytest.raises(ValueError, match="rotary speed = -1"):
        drillsim.Stepper(s).set_rotary_speed(-1.0)


def test_an_exception_in_a_controller_propagates_with_the_time():
    def failing(m):
        if m["t"] >= 2.0:
            raise KeyError("sensor lost")
        return 650.0

    with pytest.raises(RuntimeError, match=r"t = 2\.0") as info:
        drillsim.run(drillsim.Scenario.default(), controller=failing)
    assert isinstance(info.value.__cause__, KeyError)


def test_runs_that_could_not_finish_are_refused_at_once():
    s = drillsim.Scenario.default().set("simulation.duration_s", 2.0).set(
        "simulation.metrics_window_s", 1.0
    )
    with pytest.raises(ValueError, match=r"rate_hz = 1000000000.*100000"):
        drillsim.run(s, controller=lambda m: 650.0, rate_hz=1e9)
    st = drillsim.Stepper(s)
    with pytest.raises(RuntimeError, match=r"beyond simulation.duration_s = 2"):
        st.advance_to(1e9)
    st.advance_to(1.0)
    assert abs(st.time - 1.0) < 1e-12


def _example(name):
    import importlib.util

    path = ROOT / "crates" / "drillsim-py" / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_python_bit_law_reproduces_the_built_in_law_it_copies():
    # The example's PaperLaw (examples/user_bit_law.py) on 6 s of Fig. 10.
    law = _example("user_bit_law").PaperLaw
    base = drillsim.Scenario.default().set("simulation.duration_s", 6.0).set(
        "simulation.metrics_window_s", 3.0
    )
    d = base.to_dict()
    drillsim.register_bit_law("paper-test", law(d["rock"], d["bit"]))
    built_in = drillsim.run(base)
    mine = drillsim.run(base.set("rock.law", "user").set("rock.user_law", "paper-test"))
    a, b = built_in.timeseries["bit_speed_rad_s"], mine.timeseries["bit_speed_rad_s"]
    assert a.shape == b.shape
    # Agreement to the integrator's tolerance (the laws multiply in another order).
    assert np.max(np.abs(a - b)) < 1e-3


def test_an_exception_in_a_bit_law_stops_the_run_naming_the_law():
    class Broken:
        radius = 0.1

        def sliding(self, wob, w):
            raise ZeroDivisionError("bad rock")

        def band(self, wob):
            return 0.05

        def capacity(self, wob, t_str):
            return 1e4

        def rop(self, wob, w):
            return 0.0

    drillsim.register_bit_law("broken", Broken())
    s = drillsim.Scenario.default().set("rock.law", "user").set("rock.user_law", "broken")
    with pytest.raises(RuntimeError, match="bit law 'broken'") as info:
        drillsim.run(s)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    with pytest.raises(ValueError, match="no method rop"):
        drillsim.register_bit_law("half", type("Half", (), {"radius": 0.1, "sliding": None,
                                                            "band": None, "capacity": None})())
    with pytest.raises(ValueError, match="rock.user_law"):
        drillsim.run(drillsim.Scenario.default().set("rock.law", "user").set("rock.user_law", "nobody"))


def test_a_bit_law_returning_nonsense_or_badly_made_is_refused():
    class Law:
        radius = 0.1

        def __init__(self, rop):
            self._rop = rop

        def sliding(self, wob, w):
            return (0.01 * wob * self.radius, 0.0)

        def band(self, wob):
            return 0.05

        def capacity(self, wob, t_str):
            return 0.01 * wob * self.radius

        def rop(self, wob, w):
            return self._rop

    short = drillsim.Scenario.default().set("simulation.duration_s", 2.0).set(
        "simulation.metrics_window_s", 1.0
    )
    for name, value, message in [
        ("nan-rop", float("nan"), "must be finite"),
        ("text-rop", "fast", "must return 1 number"),
        ("list-rop", [1.0, 2.0], "must return 1 number"),
    ]:
        drillsim.register_bit_law(name, Law(value))
        s = short.set("rock.law", "user").set("rock.user_law", name)
        with pytest.raises(RuntimeError, match=message):
            drillsim.run(s)
    for radius, message in [(-1.0, "must be a finite number > 0"), ("big", "must be a number")]:
        law = Law(0.0)
        law.radius = radius
        with pytest.raises(ValueError, match=message):
            drillsim.register_bit_law("bad-radius", law)
    with pytest.raises(ValueError, match="letters, digits"):
        drillsim.register_bit_law("two words", Law(0.0))


def test_the_gil_is_released_while_a_run_goes_on():
    # A Python thread counts while the main thread is inside run(): it can only count if
    # the run let go of the GIL.
    count = [0]
    stop = threading.Event()
    started = threading.Event()

    def counter():
        started.set()
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    started.wait()
    before = count[0]
    drillsim.run(drillsim.Scenario.default().set("simulation.duration_s", 30.0).set("simulation.metrics_window_s", 5.0))
    during = count[0] - before
    stop.set()
    t.join()
    assert during > 100_000, during


def test_the_analyses_have_the_cli_meanings():
    s = drillsim.Scenario.default()
    st = drillsim.stability(s)
    assert st["stable"] is False and st["max_growth_rate"] > 0
    k = drillsim.lqr_gains(s)["gains"]
    assert len(k) == 5 and abs(k[3] - 22.591) < 1e-3
    m = drillsim.modes(s)
    assert m["torsional"]["omega_rad_s"][0] > 0
    th = drillsim.threshold(s)
    assert 40.0 < th["threshold"] < 50.0


def test_replay_a_record_from_a_file_and_from_columns_like_the_cli(tmp_path):
    run = tmp_path / "run"
    subprocess.run(
        [str(CLI), "run", "fig10-observer", "--set", "simulation.duration_s=8",
         "--set", "simulation.metrics_window_s=4", "--quiet", "--out", str(run)],
        check=True,
    )
    record = run / "record.csv"
    subprocess.run(
        [str(CLI), "replay", str(record), "--scenario", "fig10-observer", "-q",
         "--out", str(tmp_path / "cli")],
        check=True,
    )
    s = drillsim.Scenario.from_file(str(ROOT / "scenarios" / "fig10-observer.toml"))
    from_file = drillsim.replay(record, s)
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert from_file.summary["estimates"] == cli["estimates"]
    assert from_file.summary["score"] == cli["score"]
    # Columns in memory (a DataFrame's), mapped by a dict, give the same estimates.
    import csv

    with open(record) as f:
        rows = list(csv.reader(f))
    columns = {name: np.array([float(r[k]) for r in rows[1:]]) for k, name in enumerate(rows[0])}
    rpm = columns["table_speed_rad_s"] * 30 / np.pi
    data = {"TIME": columns["time_s"], "RPM": rpm, "I": columns["current_a"],
            "V": columns["voltage_v"], "HKLD": columns["hook_load_n"] / 1e3,
            "VB": columns["block_speed_m_s"]}
    mapping = {"time": "TIME:s", "table_speed": "RPM:rpm", "current": "I:A", "voltage": "V:V",
               "hook_load": "HKLD:kN", "block_speed": "VB:m/s"}
    data["WELL"] = np.array(["A-1"] * len(rpm))  # a text column, not mapped: left out
    mapping["hook_load"] = "HKLD:kN:linear"
    mem = drillsim.replay(data, s, mapping)
    a = from_file.timeseries["bit_speed_est_rad_s"]
    b = mem.timeseries["bit_speed_est_rad_s"]
    assert a.shape == b.shape and np.max(np.abs(a - b)) < 1e-6
    assert "score" in mem.summary and mem.summary["score"] is None
    with pytest.raises(ValueError, match="hook load"):
        drillsim.replay({"TIME": [0.0, 0.01], "RPM": [1.0, 1.0], "I": [1.0, 1.0]}, s,
                        {"time": "TIME:s", "table_speed": "RPM:rpm", "current": "I:A"})
    # The scenario's [record] names the file and the mapping: the same estimates.
    rig = tmp_path / "rig.csv"
    header = list(data)[:-1]
    rig.write_text(",".join(header) + "\n" + "\n".join(
        ",".join(repr(float(data[h][k])) for h in header) for k in range(len(rpm))) + "\n")
    named = drillsim.Scenario.from_file(str(ROOT / "scenarios" / "fig10-observer.toml"))
    named.set("record.file", str(rig))
    named.set("record.map", [f"{k}={v}" for k, v in mapping.items()])
    by_table = drillsim.replay(None, named)
    c = by_table.timeseries["bit_speed_est_rad_s"]
    assert c.shape == b.shape and np.max(np.abs(c - b)) < 1e-6
    with pytest.raises(ValueError, match="no record"):
        drillsim.replay(None, s)


def test_replay_refuses_hostile_columns_by_name():
    s = drillsim.Scenario.from_file(str(ROOT / "scenarios" / "fig10-observer.toml"))
    base = {"TIME": [0.0, 0.01, 0.02], "RPM": [150.0] * 3, "I": [250.0] * 3, "H": [900.0] * 3}
    mapping = {"time": "TIME:s", "table_speed": "RPM:rpm", "current": "I:A", "hook_load": "H:kN"}
    with pytest.raises(ValueError, match="does not increase"):
        drillsim.replay({**base, "TIME": [0.0, 0.01, 0.01]}, s, mapping)
    with pytest.raises(ValueError, match="'H'"):
        drillsim.replay({**base, "H": ["a", "b", "c"]}, s, mapping)
    with pytest.raises(ValueError, match="infinite"):
        drillsim.replay({**base, "H": [900.0, float("inf"), 900.0]}, s, mapping)
    with pytest.raises(ValueError, match="unknown unit"):
        drillsim.replay(base, s, {**mapping, "hook_load": "H:stone"})
    with pytest.raises(ValueError, match="no column"):
        drillsim.replay(base, s, {**mapping, "hook_load": "HKLD:kN"})


def test_calibrate_recovers_a_friction_and_matches_the_cli(tmp_path):
    run = tmp_path / "run"
    subprocess.run(
        [str(CLI), "run", "fig10-observer", "--quiet", "--out", str(run),
         "--set", "simulation.duration_s=8", "--set", "simulation.metrics_window_s=8"],
        check=True,
    )
    s = drillsim.Scenario.default().set("rock.friction_mu0", 0.08)
    out = drillsim.calibrate(
        s, run / "record.csv", fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"],
        window=(0.0, 7.9), global_evaluations=6, stages=2,
    )
    field = out["fields"][0]
    assert field["field"] == "rock.friction_mu0"
    assert abs(field["value"] - 0.06) < 0.003
    assert out["misfit_final"] < out["misfit_start"]
    assert out["scenario"].to_dict()["rock"]["friction_mu0"] == field["best_fit"]
    cli = tmp_path / "cli"
    subprocess.run(
        [str(CLI), "calibrate", "--quiet", "--record", str(run / "record.csv"),
         "--set", "rock.friction_mu0=0.08", "--fit", "rock.friction_mu0:0.02:0.2",
         "--match", "surface_torque", "--window", "0:7.9", "--global", "6", "--stages", "2",
         "--out", str(cli)],
        check=True,
    )
    report = json.loads((cli / "report.json").read_text())
    assert report["calibration"]["values"] == out["values"]


def test_calibrate_refuses_bad_arguments_by_name(tmp_path):
    record = tmp_path / "r.csv"
    record.write_text("time_s,table_speed_rad_s,surface_torque_n_m\n0,15,4000\n0.01,15,4001\n0.02,15,4002\n")
    s = drillsim.Scenario.default()
    with pytest.raises(ValueError, match="--fit"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.2, 0.02)}, match=["surface_torque"])
    with pytest.raises(ValueError, match="drives the model"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["table_speed"])
    with pytest.raises(ValueError, match="--global 1000000000: must lie in"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"], global_evaluations=10**9)
    with pytest.raises(ValueError, match="fewer than two samples"):
        short = tmp_path / "short.csv"
        short.write_text("time_s,table_speed_rad_s,surface_torque_n_m\n0,15,4000\n")
        drillsim.calibrate(s, short, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"])
    with pytest.raises(ValueError, match="drive_from"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"], drive_from="torque")
    with pytest.raises(ValueError, match="wob_from"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"], wob_from="torque")
    # The record sets the WOB: it must have the channel, and it cannot also be matched.
    with pytest.raises(ValueError, match="not `wob_n`"):
        drillsim.calibrate(s, record, fit={"rock.friction_mu0": (0.02, 0.2)}, match=["surface_torque"], wob_from="wob")
