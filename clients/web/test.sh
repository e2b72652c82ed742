#!/usr/bin/env bash
# CI test of the browser viewer: a server on loopback, the page driven in headless Chromium
# by test.mjs (playwright-core from .ci/package.json), screenshots in target/ci-clients-web.
# Usage: clients/web/test.sh   (needs ./target/release/toonwater, chromium and npm ci --prefix .ci)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
port=${PORT:-18093}
work=$root/target/ci-clients-web
rm -rf "$work" && mkdir -p "$work"
"$root/target/release/toonwater" serve --addr "127.0.0.1:$port" --data-dir "$work/data" \
  >"$work/server.log" 2>&1 &
server_pid=$!
trap 'kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
url=http://127.0.0.1:$port
for _ in $(seq 100); do curl -sf "$url/healthz" >/dev/null && break; sleep 0.1; done
# Into a file first: with pipefail, grep -q closing the pipe early fails curl (SIGPIPE).
curl -sf -o "$work/index.html" "$url/" || { echo "GET / failed" >&2; exit 1; }
grep -q '<canvas id="gl">' "$work/index.html" || { echo "/ does not serve the viewer" >&2; exit 1; }
timeout 180 node "$root/clients/web/test.mjs" "$url/" "$work"
[ -f "$work/ok" ]
