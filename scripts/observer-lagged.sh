#!/usr/bin/env bash
# The observer issue's targets on the Fig. 10 case (docs/observer.md, "The bit at lag and the
# bit now"): scenarios/fig10-observer.toml as it is and with one change a row, each scored over
# the metrics window (80–100 s of lagged time). Prints the Markdown table the docs quote.
# Usage: scripts/observer-lagged.sh [--quick]   (--quick: without the 1/100/100 plant)
set -euo pipefail
cd "$(dirname "$0")/.."
[ -n "${NO_BUILD:-}" ] || cargo build --release --locked --quiet
bin=./target/release/drillsim
scenario=scenarios/fig10-observer.toml
out=out/observer-lagged
mkdir -p "$out"
all_at() {
  local hz=$1
  echo "--set observer.rate_hz=$hz --set observer.measurement.table_speed.sample_rate_hz=$hz --set observer.measurement.current.sample_rate_hz=$hz --set observer.measurement.voltage.sample_rate_hz=$hz --set observer.measurement.hook_load.sample_rate_hz=$hz"
}
noise_off="--set observer.measurement.table_speed.noise=0 --set observer.measurement.current.noise=0 --set observer.measurement.hook_load.noise=0"
torque_sub="--set 'observer.inputs=[\"table_speed\",\"current\",\"surface_torque\",\"hook_load\"]' --set observer.measurement.surface_torque.noise=100 --set observer.measurement.surface_torque.sample_rate_hz=100 --set observer.measurement.surface_torque.delay_s=0.02"
cases=(
  "as the file|"
  "torque sub read (σ 100 N m, 100 Hz, 20 ms)|$torque_sub"
  "noise off|$noise_off"
  "plant 1/20/20 (observer's model unchanged)|--set string.pipe.segments=20 --set string.collar.segments=20"
  "all channels at 500 Hz|$(all_at 500)"
  "all channels at 10 Hz|$(all_at 10)"
  "observer.design = kalman|--set observer.design=kalman"
)
[ "${1:-}" = "--quick" ] || cases+=("plant 1/100/100|--set string.pipe.segments=100 --set string.collar.segments=100")
echo "| case | lag (s) | lagged bit speed RMS / ω_d | slip peak error | stick starts: mean, max error (s) | stick ends: mean, max error (s) | lagged stick F1 | lagged TOB RMS (N m) | lagged WOB min–max (kN) | bounce at lag: recall (true episodes) | now: bit speed RMS / ω_d | now: stick F1 | μ₀ error | α error |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
k=0
for c in "${cases[@]}"; do
  name=${c%%|*}; args=${c#*|}
  k=$((k + 1))
  # shellcheck disable=SC2086
  eval "$bin" run "$scenario" --quiet --out "$out/case-$k" $args
  python3 - "$out/case-$k" "$name" <<'PY'
import csv, json, sys
d = json.load(open(sys.argv[1] + '/summary.json'))
o = d['observer']; l = o['lagged']
g = lambda v, f='{:.2f}': '—' if v is None else f.format(v)
edge = lambda e: f"{g(e['mean_error_s'], '{:+.2f}')}, {g(e['max_abs_error_s'])}" + (f" ({e['missed']} of {e['count']} missed)" if e['missed'] else '')
win = float(l['axial_lag_s'])
w = [float(r['wob_lagged_n']) for r in csv.DictReader(open(sys.argv[1] + '/timeseries.csv'))
     if float(r['time_s']) - float(r['axial_lag_s']) >= o['window_start_s']]
pk = l['slip_peaks']
print(f"| {sys.argv[2]} | {l['lag_s']:.3f} | {l['rms']['bit_speed_over_omega_d']:.3f} | "
      f"{g(pk['max_relative_error'] and 100 * pk['max_relative_error'], '{:.1f} %')} ({pk['count']}) | "
      f"{edge(l['stick_starts'])} | {edge(l['stick_ends'])} | {g(l['stick']['f1'], '{:.3f}')} | {l['rms']['tob_n_m']:.0f} | "
      f"{min(w) / 1e3:.0f}–{max(w) / 1e3:.0f} | {g(l['bounce']['recall'])} ({l['bounce']['true_count']}) | "
      f"{o['rms']['bit_speed_over_omega_d']:.3f} | {g(o['stick']['f1'], '{:.3f}')} | {o['friction_mu0']['error']:+.2f} | {o['friction_alpha']['error']:+.2f} |")
PY
done
