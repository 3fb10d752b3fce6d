#!/bin/bash
# Robustness table of docs/observer.md: the Fig. 10 observer run under changed measurements
# (the observer's own [observer.measurement] channels) and model errors, for both designs
# (adaptive, kalman). Needs a release build (cargo build --release) and python3.
cd "$(dirname "$0")/.."
m=observer.measurement
run() { name="$1"; shift; for design in adaptive kalman; do ./target/release/drillsim run scenarios/fig10-observer.toml --set observer.design=$design "$@" -q --out target/observer-robustness; python3 -c "
import json; d=json.load(open('target/observer-robustness/summary.json')); o=d['observer']; r=o['rms']; s=o['stick']
f=lambda v: '—' if v is None else '%.3f'%v
print('| $name | $design | %.2f | %.2f | %.2f | %.0f | %s | %s | %s | %s | %s |'%(r['bit_speed_rad_s'], r['bit_speed_over_omega_d'], r['twist_rad'], r['tob_n_m'], f(s['f1']), f(s['mean_delay_s']), f(o['bounce']['recall']), f(o['friction_mu0']['error']), f(o['friction_alpha']['error'])))"; done; }
echo "| case | design | bit speed RMS (rad/s) | / ω_d | twist RMS (rad) | TOB RMS (N m) | stick F1 | stick delay (s) | bounce recall | μ₀ error | α error |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
run "as scenarios/fig10-observer.toml"
run "noise off, no delay" --set $m.table_speed.noise=0 --set $m.current.noise=0 --set $m.hook_load.noise=0 --set $m.table_speed.delay_s=0 --set $m.current.delay_s=0 --set $m.voltage.delay_s=0 --set $m.hook_load.delay_s=0
run "10 Hz sampling" --set $m.table_speed.sample_rate_hz=10 --set $m.current.sample_rate_hz=10 --set $m.voltage.sample_rate_hz=10 --set $m.hook_load.sample_rate_hz=10 --set observer.rate_hz=10
run "100 ms delay" --set $m.table_speed.delay_s=0.1 --set $m.current.delay_s=0.1 --set $m.voltage.delay_s=0.1 --set $m.hook_load.delay_s=0.1
run "model inertia × 0.8" --set observer.inertia_scale=0.8
run "model inertia × 1.2" --set observer.inertia_scale=1.2
run "model stiffness × 0.8" --set observer.stiffness_scale=0.8
run "model stiffness × 1.2" --set observer.stiffness_scale=1.2
run "noise ×3" --set $m.table_speed.noise=0.45 --set $m.current.noise=23.25 --set $m.hook_load.noise=6810
run "surface torque read too" --set 'observer.inputs=["table_speed","current","hook_load","surface_torque"]' --set $m.surface_torque.sample_rate_hz=100 --set $m.surface_torque.noise=100 --set $m.surface_torque.delay_s=0.02
run "observer model 1/10/10 (as the plant)" --set observer.pipe_segments=10 --set observer.collar_segments=10
