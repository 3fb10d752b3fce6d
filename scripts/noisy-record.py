#!/usr/bin/env python3
"""Makes a rig-like record from a run's timeseries.csv: keeps the time and the named
columns, adds seeded Gaussian noise of the given standard deviation (SI units) to each,
and delays it (holding the first value), e.g.

    scripts/noisy-record.py out/j-well/timeseries.csv record.csv \\
        table_speed_rad_s=0.15 surface_torque_n_m=144 hook_load_n=2270 --delay 0.02 --seed 1

A column given without =NOISE is copied as it is (a memory tool's bit speed, say). No
dependencies beyond the standard library."""
import argparse
import bisect
import csv
import random
import sys


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("timeseries")
    p.add_argument("record")
    p.add_argument("columns", nargs="+", help="COLUMN[=NOISE] (noise: one standard deviation, SI)")
    p.add_argument("--delay", type=float, default=0.0, help="transport delay (s) of the noisy columns")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    rng = random.Random(a.seed)
    with open(a.timeseries, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    if "time_s" not in header:
        print(f"{a.timeseries}: no time_s column", file=sys.stderr)
        return 1
    kt = header.index("time_s")
    t = [float(r[kt]) for r in data]
    wanted = []
    for c in a.columns:
        name, _, noise = c.partition("=")
        if name not in header:
            print(f"{a.timeseries}: no column {name!r}", file=sys.stderr)
            return 1
        wanted.append((name, header.index(name), float(noise) if noise else None))
    with open(a.record, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s"] + [n for n, _, _ in wanted])
        for i, ti in enumerate(t):
            out = [repr(ti)]
            for _, k, noise in wanted:
                if noise is None:
                    out.append(data[i][k])
                    continue
                j = max(0, bisect.bisect_right(t, ti - a.delay + 1e-12) - 1)
                out.append(repr(float(data[j][k]) + rng.gauss(0.0, noise)))
            w.writerow(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
