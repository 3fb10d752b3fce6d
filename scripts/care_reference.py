#!/usr/bin/env python3
"""Reference CARE solutions from SciPy (an independent solver) for crates/drillsim/tests/lqr.rs.

Writes crates/drillsim/tests/data/care_reference.json: random stabilisable systems, and the paper's reduced
LQR model (Eqs. 11-20) at 2200 m and 4200 m with its parameters derived here from the
Table C1 data a second time, independently of the Rust code.

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install numpy scipy
    /tmp/venv/bin/python scripts/care_reference.py
"""
import json
import math
import pathlib

import numpy as np
import scipy
from scipy.linalg import solve_continuous_are


def reduced_model(depth):
    rho, G = 7800.0, 80e9
    rw = 0.1
    mu_e = 0.03
    sections = [  # length, OD, ID
        (15.0, 0.379, 0.0825),
        (depth - 200.0, 0.101, 0.0848),
        (200.0, 0.171, 0.0571),
    ]
    jp = [math.pi / 32 * (od**4 - idd**4) for _, od, idd in sections]
    inertia = [rho * j * length for j, (length, _, _) in zip(jp, sections)]
    kt = 1.0 / sum(length / (G * j) for j, (length, _, _) in zip(jp, sections))
    j_top = inertia[0] + 930.0 + 7.2**2 * 23.0
    j_bit = 0.5 * 65.0 * 0.1**2
    j_bottom = inertia[2] + j_bit + inertia[1] / 3.0
    cv = sum(2 * math.pi * mu_e * (od / 2) ** 3 / (rw - od / 2) * length for length, od, _ in sections[1:])
    L, R, nK, Crt = 0.005, 0.01, 7.2 * 6.0, 425.0
    A = np.array([
        [-R / L, 0, -nK / L, 0, 0],
        [0, 0, 1, 0, 0],
        [nK / j_top, 0, -Crt / j_top, -kt / j_top, 0],
        [0, 0, 1, 0, -1],
        [0, 0, 0, kt / j_bottom, -cv / j_bottom],
    ])
    B = np.array([[1 / L], [0], [0], [0], [0]])
    Q = np.diag([1.0, 20000.0, 1.0, 80000.0, 950000.0])
    Rm = np.array([[950.0]])
    return A, B, Q, Rm


def case(name, A, B, Q, R):
    X = solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ X)
    return {"name": name, "a": A.tolist(), "b": B.tolist(), "q": Q.tolist(), "r": R.tolist(), "x": X.tolist(), "k": K.tolist()}


def main():
    rng = np.random.default_rng(20261213)
    cases = []
    for depth in (2200.0, 4200.0):
        cases.append(case(f"reduced drillstring model, {depth:.0f} m", *reduced_model(depth)))
    for i, (n, m) in enumerate([(2, 1), (4, 1), (6, 2), (8, 3), (10, 2)]):
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, m))
        C = rng.normal(size=(n, n))
        Q = C @ C.T + 0.1 * np.eye(n)
        D = rng.normal(size=(m, m))
        R = D @ D.T + 0.5 * np.eye(m)
        cases.append(case(f"random {i}: n = {n}, m = {m}", A, B, Q, R))
    out = {"generator": f"scripts/care_reference.py, scipy {scipy.__version__}", "cases": cases}
    path = pathlib.Path(__file__).resolve().parent.parent / "crates" / "drillsim" / "tests" / "data" / "care_reference.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
