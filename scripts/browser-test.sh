#!/usr/bin/env bash
# The console's browser test: headless Chromium (Debian's chromium and chromium-driver,
# installed here when missing) drives `drillsim serve`'s page through the Fig. 10 case
# (tests/browser/console.mjs) and writes docs/img/serve.png (SHOT=path to change it).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${DRILLSIM:-target/release/drillsim}
test -x "$bin" || { echo "build first: cargo build --release ($bin missing)" >&2; exit 1; }
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq chromium chromium-driver >/dev/null
fi
command -v node >/dev/null 2>&1 || { echo "node not found: the browser test needs Node.js >= 18" >&2; exit 1; }
(cd tests/browser && npm ci --no-audit --no-fund --silent)
log=$(mktemp)
"$bin" serve --port 0 >"$log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 50); do grep -q '^drillsim serve: http' "$log" && break; sleep 0.1; done
address=$(sed -n 's/^drillsim serve: \(http[^ ]*\).*/\1/p' "$log")
test -n "$address" || { cat "$log" >&2; echo "the server did not start" >&2; exit 1; }
node tests/browser/console.mjs "$address" "$(realpath "$bin")" "${SHOT:-docs/img/serve.png}"
