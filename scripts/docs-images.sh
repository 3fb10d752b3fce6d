#!/usr/bin/env bash
# Regenerates the pictures in docs/img/ that the CLI draws (runs, comparisons, analyses), so
# that every picture in the docs comes from a command anyone can run. About a minute.
# The sweep, solver-scaling, observer-suite, threshold and bond-graph pictures come from
# their own commands, named in the docs beside each.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -q
bin=target/release/drillsim
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in fig10 fig11 fig12 fig13; do
  $bin run "scenarios/$s.toml" -q --out "$tmp/$s"
  cp "$tmp/$s/overview.png" "docs/img/$s-overview.png"
done
$bin run scenarios/fig10-observer.toml -q --out "$tmp/obs"
cp "$tmp/obs/overview.png" docs/img/fig10-observer-overview.png
for s in mitigate-rpm mitigate-wob stand stall; do
  $bin run "scenarios/$s.toml" -q --out "$tmp/$s"
  cp "$tmp/$s/overview.png" "docs/img/operations-$s.png"
done
$bin compare fig10 fig11 fig12 fig13 --out "$tmp/compare" >/dev/null
cp "$tmp/compare/compare.png" docs/img/compare-fig10-13.png
$bin stability --out "$tmp/stability" >/dev/null
cp "$tmp/stability/unstable_modes.png" docs/img/fig10-unstable-mode.png
$bin lqr --depths 1000:6000:250 --out "$tmp/lqr" >/dev/null
cp "$tmp/lqr/lqr_gains.png" docs/img/fig7-lqr-gains.png
$bin modes scenarios/table-c1.toml --preset paper-frequencies --out "$tmp/modes" >/dev/null
cp "$tmp/modes/torsional.png" docs/img/table-c1-torsional-modes.png
echo "docs/img: pictures regenerated"
