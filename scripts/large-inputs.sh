#!/usr/bin/env bash
# Time and memory of `run`, `modes` and `stability` on the Fig. 10 string cut into more and
# more segments (kelly/pipe/collar = 1/N/N), as docs/hostile-input.md quotes them:
#
#   scripts/large-inputs.sh [N ...]        (default: 100 200 500 1000 2000; 2000 is the most
#                                          segments a section takes)
#
# `run` simulates 20 s (the metrics over the last 10 s) with the default solver (`auto`:
# ROS34PW2 above 120 states). Prints one Markdown row per command and segment count: wall
# and CPU seconds (user + system) and the peak resident memory, read from GNU time.
set -euo pipefail
cd "$(dirname "$0")/.."
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(100 200 500 1000 2000)
command -v /usr/bin/time >/dev/null || { echo "needs GNU time (/usr/bin/time; Debian package 'time')" >&2; exit 1; }
cargo build --release --locked -q
bin=target/release/drillsim
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "| segments | states | command | wall (s) | CPU (s) | peak memory (MB) |"
echo "|---|---|---|---|---|---|"
for n in "${counts[@]}"; do
  sets=(--set string.kelly.segments=1 --set "string.pipe.segments=$n" --set "string.collar.segments=$n")
  for cmd in run modes stability; do
    case $cmd in
      run) args=(run -q --out "$tmp/run-$n" "${sets[@]}" --set simulation.duration_s=20 --set simulation.metrics_window_s=10) ;;
      modes) args=(modes --json "${sets[@]}") ;;
      stability) args=(stability --json "${sets[@]}") ;;
    esac
    /usr/bin/time -f "%e %U %S %M" -o "$tmp/time" "$bin" "${args[@]}" > "$tmp/stdout"
    read -r wall user sys rss < "$tmp/time"
    # The state count and the method, from the run's summary.
    states=$(grep -o '"states": [0-9]*' "$tmp/run-$n/summary.json" | grep -o '[0-9]*$')
    method=$(grep -o '"method": "[a-z0-9]* (' "$tmp/run-$n/summary.json" | cut -d'"' -f4 | cut -d' ' -f1)
    what=$cmd
    [ "$cmd" = run ] && what="run, 20 s ($method)"
    awk -v n="$n" -v st="$states" -v c="$what" -v w="$wall" -v u="$user" -v s="$sys" -v m="$rss" \
      'BEGIN { printf "| 1/%s/%s | %s | %s | %.1f | %.1f | %.0f |\n", n, n, st, c, w, u + s, m / 1024 }'
  done
done
