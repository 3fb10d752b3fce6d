#!/bin/bash
# Robustness table of docs/observer.md: the Fig. 10 observer run under changed measurements
# and model errors. Needs a release build (cargo build --release) and python3.
cd "$(dirname "$0")/.."
run() { name="$1"; shift; ./target/release/drillsim run scenarios/fig10-observer.toml "$@" -q --out target/observer-robustness; python3 -c "
import json; d=json.load(open('target/observer-robustness/summary.json')); o=d['observer']; r=o['rms']; s=o['stick']
f=lambda v: '—' if v is None else '%.3f'%v
print('| $name | %.2f | %.2f | %.2f | %.0f | %s | %s | %s | %s |'%(r['bit_speed_rad_s'], r['bit_speed_over_omega_d'], r['twist_rad'], r['tob_n_m'], f(s['f1']), f(s['mean_delay_s']), f(o['bounce']['recall']), f(o['friction_mu0']['error'])))"; }
echo "| case | bit speed RMS (rad/s) | / ω_d | twist RMS (rad) | TOB RMS (N m) | stick F1 | stick delay (s) | bounce recall | μ₀ error |"
echo "|---|---|---|---|---|---|---|---|---|"
run "as scenarios/fig10-observer.toml"
run "noise off, no delay" --set measurement.table_speed.noise=0 --set measurement.current.noise=0 --set measurement.hook_load.noise=0 --set measurement.table_speed.delay_s=0 --set measurement.current.delay_s=0 --set measurement.voltage.delay_s=0 --set measurement.hook_load.delay_s=0
run "10 Hz sampling" --set measurement.table_speed.sample_rate_hz=10 --set measurement.current.sample_rate_hz=10 --set measurement.voltage.sample_rate_hz=10 --set measurement.hook_load.sample_rate_hz=10 --set observer.rate_hz=10
run "100 ms delay" --set measurement.table_speed.delay_s=0.1 --set measurement.current.delay_s=0.1 --set measurement.voltage.delay_s=0.1 --set measurement.hook_load.delay_s=0.1
run "model inertia × 0.8" --set observer.inertia_scale=0.8
run "model inertia × 1.2" --set observer.inertia_scale=1.2
run "model stiffness × 0.8" --set observer.stiffness_scale=0.8
run "model stiffness × 1.2" --set observer.stiffness_scale=1.2
run "noise ×3" --set measurement.table_speed.noise=0.45 --set measurement.current.noise=23.25 --set measurement.hook_load.noise=6810
run "surface torque read too" --set 'observer.inputs=["table_speed","current","hook_load","surface_torque"]' --set measurement.surface_torque.sample_rate_hz=100 --set measurement.surface_torque.noise=100 --set measurement.surface_torque.delay_s=0.02
run "observer model 1/10/10 (as the plant)" --set observer.pipe_segments=10 --set observer.collar_segments=10
