"""A speed controller written in Python as the top drive, beside the built-in drives.

A PI loop on the table speed, V = V_ref + P e + I ∫e (e = ω_set − ω_rt), at 100 Hz, is a
stiff speed drive: it keeps the table at the set point and leaves the stick-slip, as the
conventional drive does. The built-in soft-speed drive (a tuned PI on the table torque
through the motor's current loop) is shown beside it.

    python pi_controller.py
"""

import drillsim

base = drillsim.Scenario.default()
v_ref = drillsim.run(base).timeseries["motor_voltage_v"][0]


class SpeedPI:
    def __init__(self, p, i, period):
        self.p, self.i, self.period, self.integral = p, i, period, 0.0

    def __call__(self, m):
        e = m["omega_set"] - m["table_speed"]
        self.integral += e * self.period
        return v_ref + self.p * e + self.i * self.integral


runs = {
    "conventional (built in)": drillsim.run(base),
    "speed PI (Python, 100 Hz)": drillsim.run(base, controller=SpeedPI(20.0, 20.0, 0.01), rate_hz=100.0),
    "soft-speed (built in)": drillsim.run(drillsim.Scenario.default().set("drive.kind", "soft-speed")),
}
for name, r in runs.items():
    m = r.metrics
    print(f"{name:28} stick-slip {m['stick_slip']!s:5}  SSI {m['ssi']:.2f}  bit speed {m['bit_speed_min_rad_s']:.1f}…{m['bit_speed_max_rad_s']:.1f} rad/s")
