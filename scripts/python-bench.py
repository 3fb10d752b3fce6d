"""Python benchmarks (after scripts/python-tests.sh, with its venv):
target/python/venv/bin/python scripts/python-bench.py

1. The Fig. 10 run from Python against the CLI's simulation wall time (summary.json's
   solver.wall_s: the same run, without the file writing).
2. A Python controller at 100 Hz (the constant V_ref) against the built-in conventional
   drive sampled at 100 Hz."""

import json
import pathlib
import subprocess
import tempfile
import time

import drillsim

ROOT = pathlib.Path(__file__).resolve().parents[1]


def best(f, n=5):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


s = drillsim.Scenario.default()
py = best(lambda: drillsim.run(s))
overhead = []
for _ in range(3):
    t = time.perf_counter()
    r = drillsim.run(s)
    overhead.append((time.perf_counter() - t) / r.solver["wall_s"] - 1)
cli = []
for _ in range(3):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([str(ROOT / "target/release/drillsim"), "run", "-q", "--out", d], check=True)
        cli.append(json.loads((pathlib.Path(d) / "summary.json").read_text())["solver"]["wall_s"])
print(f"Fig. 10 from Python: {py:.3f} s; the CLI's simulation: {min(cli):.3f} s; ratio {py / min(cli):.3f}")
print(f"  Python's own cost beyond the simulation (model build, arrays): {100 * min(overhead):.1f} %")

sampled = drillsim.Scenario.default().set("measurement.drive_rate_hz", 100.0)
builtin = best(lambda: drillsim.run(sampled))
v_ref = drillsim.run(sampled).timeseries["motor_voltage_v"][0]
custom = best(lambda: drillsim.run(sampled, controller=lambda m: v_ref, rate_hz=100.0))
print(f"built-in drive at 100 Hz: {builtin:.3f} s; Python controller at 100 Hz: {custom:.3f} s; +{100 * (custom / builtin - 1):.1f} %")
