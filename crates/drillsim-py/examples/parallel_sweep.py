"""A WOB sweep run in parallel threads: drillsim releases the GIL while it simulates, so a
thread pool uses every core.

    python parallel_sweep.py
"""

import concurrent.futures
import os
import time

import drillsim


def case(wob):
    s = drillsim.Scenario.default().set("operation.wob_n", wob)
    s.set("simulation.duration_s", 60.0).set("simulation.metrics_window_s", 20.0)
    m = drillsim.run(s).metrics
    return wob, m["stick_slip"], m["ssi"]


wobs = [50e3, 75e3, 100e3, 125e3, 150e3, 175e3, 200e3, 250e3]
t = time.perf_counter()
with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count()) as pool:
    for wob, stick, ssi in pool.map(case, wobs):
        print(f"WOB {wob / 1e3:5.0f} kN: stick-slip {stick!s:5}  SSI {ssi:.2f}")
print(f"{len(wobs)} runs in {time.perf_counter() - t:.1f} s on {os.cpu_count()} cores")
