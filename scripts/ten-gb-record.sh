#!/usr/bin/env bash
# A 10 GB rig log streamed through the live twin, as docs/recorded-data.md quotes it:
#
#   scripts/ten-gb-record.sh [DIR]       (default: a temporary folder; needs 10 GB free)
#
# Writes a 40-column CSV at 100 Hz (the observer's three channels and 36 others a rig logs
# beside them, steady drilling's values) until it is 10 GB, pipes it into `drillsim replay -
# --follow --scenario fig10-observer`, keeps the last JSON line, and prints the wall and CPU
# time and the peak resident memory from GNU time. The file is removed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v /usr/bin/time >/dev/null || { echo "needs GNU time (/usr/bin/time; Debian package 'time')" >&2; exit 1; }
cargo build --release --locked -q
bin=$PWD/target/release/drillsim
dir=${1:-$(mktemp -d)}
mkdir -p "$dir"
log=$dir/rig-10gb.csv
trap 'rm -f "$log"' EXIT
python3 - "$log" <<'PY'
import sys
cols = ["TIME", "TopRPM", "TDI", "HKLD"] + [f"CH{k:02d}" for k in range(36)]
filler = "," + ",".join(f"{1000 + k}.{k:03d}25" for k in range(36))
rpm = 15.0 * 30.0 / 3.141592653589793
rows = written = 0
with open(sys.argv[1], "w", buffering=1 << 24) as f:
    f.write(",".join(cols) + "\n")
    while written < 10 * 10**9:
        block = "".join(f"{(rows + i) / 100:.2f},{rpm:.4f},249.2998,958.3281{filler}\n" for i in range(10000))
        rows += 10000
        f.write(block)
        written += len(block)
print(f"{sys.argv[1]}: {rows} rows, {written} bytes")
PY
/usr/bin/time -f "wall %e s, CPU %U + %S s, peak memory %M kB" "$bin" replay - --follow \
  --scenario fig10-observer --map time=TIME:s --map table_speed=TopRPM:rpm \
  --map current=TDI:A --map hook_load=HKLD:kN < "$log" | tail -n 1 | cut -c1-120
