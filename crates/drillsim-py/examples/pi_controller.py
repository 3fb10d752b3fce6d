"""Controllers written in Python as the top drive, beside the built-in drives.

1. A PI loop on the table speed, V = V_ref + P e + I ∫e (e = ω_set − ω_rt), at 100 Hz: a
   stiff speed drive. It keeps the table at the set point and leaves the stick-slip, as the
   conventional drive does.
2. The soft-speed drive written in Python: a PI whose integral acts as a virtual spring on
   the table, T_v = I (θ_ref − φ_rt) + P (ω_set − φ̇_rt) with the SoftSpeed gains, made by the
   motor through a current loop. Run at the built-in drive's rate (100 Hz), it gives the
   built-in soft-speed drive's bit speed to the last bit.

    python pi_controller.py
"""

import numpy as np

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


class SoftSpeed:
    """T_v = I (θ_ref − φ_rt) + P (ω_set − φ̇_rt); I_c = T_v / (n K_m);
    V = R_m I_c + n K_m φ̇_rt + L ω_c (I_c − I). θ_ref is the dict's reference_angle."""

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


soft = drillsim.Scenario.default().set("drive.kind", "soft-speed").set("measurement.drive_rate_hz", 100.0)
runs = {
    "conventional (built in)": drillsim.run(base),
    "speed PI (Python, 100 Hz)": drillsim.run(base, controller=SpeedPI(20.0, 20.0, 0.01), rate_hz=100.0),
    "soft-speed (built in, 100 Hz)": drillsim.run(soft),
    "soft-speed (Python, 100 Hz)": drillsim.run(soft, controller=SoftSpeed(soft), rate_hz=100.0),
}
for name, r in runs.items():
    m = r.metrics
    print(f"{name:30} stick-slip {m['stick_slip']!s:5}  SSI {m['ssi']:.2f}  bit speed {m['bit_speed_min_rad_s']:.1f}…{m['bit_speed_max_rad_s']:.1f} rad/s")
a, b = (runs[k].timeseries["bit_speed_rad_s"] for k in ("soft-speed (built in, 100 Hz)", "soft-speed (Python, 100 Hz)"))
print(f"soft-speed, Python against built in: largest bit-speed difference {np.abs(a - b).max():.1e} rad/s")
