#!/usr/bin/env bash
# The observer's bit-speed error against the lag of the estimate (docs/observer.md, "The bit at
# lag and the bit now"): the real-time estimate of each design at lag 0, and the lagged
# reconstruction at each width of its rate filter (a wider filter: less noise, more lag).
# Writes out/observer-lag-curve/lag-curve.csv and docs/img/observer-lag-curve.svg.
# Usage: scripts/observer-lag-curve.sh [SCENARIO]   (default scenarios/fig10-observer.toml)
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/fig10-observer.toml}
out=out/observer-lag-curve
mkdir -p "$out" docs/img
[ -n "${NO_BUILD:-}" ] || cargo build --release --locked --quiet
bin=./target/release/drillsim
csv="$out/lag-curve.csv"
echo "design,estimate,rate_window_s,lag_s,bit_speed_rms_over_omega_d" > "$csv"
summary() { python3 -c "import json,sys; print(json.dumps(json.load(open(sys.argv[1]))['observer']))" "$1"; }
for design in adaptive kalman; do
  "$bin" run "$scenario" --quiet --out "$out/run-$design" --set observer.design=$design
  summary "$out/run-$design/summary.json" | python3 -c "import json,sys; o=json.load(sys.stdin); print(f\"$design,now,,0,{o['rms']['bit_speed_over_omega_d']}\")" >> "$csv"
done
for w in 0.05 0.1 0.15 0.2 0.3 0.4 0.6 0.8; do
  "$bin" run "$scenario" --quiet --out "$out/run-w$w" --set observer.lagged_rate_window_s=$w
  summary "$out/run-w$w/summary.json" | python3 -c "import json,sys; o=json.load(sys.stdin)['lagged']; print(f\"both,lagged,$w,{o['lag_s']},{o['rms']['bit_speed_over_omega_d']}\")" >> "$csv"
done
python3 - "$csv" docs/img/observer-lag-curve.svg <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
lag = [(float(r['lag_s']), float(r['bit_speed_rms_over_omega_d'])) for r in rows if r['estimate'] == 'lagged']
now = {r['design']: float(r['bit_speed_rms_over_omega_d']) for r in rows if r['estimate'] == 'now'}
W, H, L, B, T, R = 760, 440, 70, 50, 40, 20
xmax, ymax = 2.4, 1.2
X = lambda x: L + (W - L - R) * x / xmax
Y = lambda y: H - B - (H - B - T) * min(y, ymax) / ymax
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="22" text-anchor="middle" font-size="15">Bit-speed error against the estimate\'s lag (RMS / ω_d)</text>']
for i in range(0, 7):
    y = i * 0.2
    svg.append(f'<line x1="{L}" x2="{W-R}" y1="{Y(y)}" y2="{Y(y)}" stroke="#ddd"/><text x="{L-6}" y="{Y(y)+4}" text-anchor="end">{y:.1f}</text>')
for i in range(0, 13):
    x = i * 0.2
    svg.append(f'<line x1="{X(x)}" x2="{X(x)}" y1="{T}" y2="{H-B}" stroke="#eee"/><text x="{X(x)}" y="{H-B+16}" text-anchor="middle">{x:.1f}</text>')
svg.append(f'<text x="{(L+W-R)/2}" y="{H-12}" text-anchor="middle">lag of the estimate (s): it is of the bit that long ago</text>')
svg.append(f'<text transform="translate(18,{(T+H-B)/2}) rotate(-90)" text-anchor="middle">bit speed RMS error / ω_d</text>')
# The causal limit: the torsional travel time to the bit plus the channel delay.
windows = [float(r['rate_window_s']) for r in rows if r['estimate'] == 'lagged']
tau = min(l for l, _ in lag) - min(windows)
colors = {'adaptive': '#1f77b4', 'kalman': '#ff7f0e'}
for k, (d, e) in enumerate(sorted(now.items())):
    first = min(lag)
    pts = [(0, e), (first[0], e)]
    path = ' '.join(f'{X(x)},{Y(y)}' for x, y in pts)
    svg.append(f'<polyline points="{path}" fill="none" stroke="{colors.get(d, "#000")}" stroke-width="2" stroke-dasharray="6,3"/>')
    svg.append(f'<circle cx="{X(0)}" cy="{Y(e)}" r="4" fill="{colors.get(d, "#000")}"/>')
    svg.append(f'<text x="{X(0.05)}" y="{Y(e)-6}" fill="{colors.get(d, "#000")}">{d}: now {e:.2f} (held until the lagged estimate exists)</text>')
pts = sorted(lag)
svg.append('<polyline points="' + ' '.join(f'{X(x)},{Y(y)}' for x, y in pts) + '" fill="none" stroke="#2ca02c" stroke-width="2"/>')
for x, y in pts:
    svg.append(f'<circle cx="{X(x)}" cy="{Y(y)}" r="3.5" fill="#2ca02c"/>')
svg.append(f'<text x="{X(pts[-1][0])}" y="{Y(pts[-1][1])-10}" fill="#2ca02c" text-anchor="end">lagged (both designs), rate filter ±0.05 … ±0.8 s</text>')
svg.append(f'<line x1="{X(tau)}" x2="{X(tau)}" y1="{T}" y2="{H-B}" stroke="#555" stroke-dasharray="4,4"/><text x="{X(tau)-4}" y="{T+14}" text-anchor="end" fill="#555">least lag: travel time, channel delay, vote and hold, {tau:.2f} s</text>')
svg.append(f'<line x1="{L}" x2="{W-R}" y1="{Y(0.1)}" y2="{Y(0.1)}" stroke="#d62728" stroke-dasharray="3,3"/><text x="{W-R-4}" y="{Y(0.1)-4}" text-anchor="end" fill="#d62728">target at lag: 0.10</text>')
svg.append(f'<line x1="{L}" x2="{W-R}" y1="{Y(0.25)}" y2="{Y(0.25)}" stroke="#9467bd" stroke-dasharray="3,3"/><text x="{W-R-4}" y="{Y(0.25)-4}" text-anchor="end" fill="#9467bd">target now: 0.25</text>')
svg.append('</svg>')
open(sys.argv[2], 'w').write('\n'.join(svg) + '\n')
PY
cat "$csv"
echo "wrote $csv and docs/img/observer-lag-curve.svg"
