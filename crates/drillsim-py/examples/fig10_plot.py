"""The paper's Fig. 10 case from Python, bit and table speed plotted (matplotlib, optional).

    python fig10_plot.py            # writes fig10.png beside it
"""

import pathlib

import drillsim

r = drillsim.run(drillsim.Scenario.default())
m = r.metrics
print(f"stick-slip {m['stick_slip']}, SSI {m['ssi']:.2f}, bit-bounce {m['bit_bounce']} ({m['lift_offs']} lift-offs)")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    raise SystemExit("matplotlib is not installed: pip install matplotlib to get the picture")
ts = r.timeseries
fig, ax = plt.subplots(figsize=(9, 4))
ax.plot(ts["time_s"], ts["bit_speed_rad_s"], label="bit")
ax.plot(ts["time_s"], ts["table_speed_rad_s"], label="rotary table")
ax.set_xlabel("time (s)")
ax.set_ylabel("speed (rad/s)")
ax.legend()
out = pathlib.Path(__file__).with_name("fig10.png")
fig.savefig(out, dpi=120)
print(f"wrote {out}")
