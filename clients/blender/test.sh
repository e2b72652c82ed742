#!/usr/bin/env bash
# CI test of the Blender add-on with Debian's blender in background mode: builds the CLI,
# starts a server on loopback, runs a short job (drop preset, 3 .glb frames) with the curl
# client and saves its archive, opens a paused session and saves its mesh.glb, writes two
# speed-less meshes with `toonwater mesh`, then has test_import.py import all three through
# the add-on, assert on what Blender holds and render one frame to
# target/ci-clients-blender/frame.png. Stops the server.
# Debian's blender does not depend on numpy, which its glTF importer needs: install
# python3-numpy with it. Debian 12's numpy is 1.24, without numpy.bool, which Blender 3.4's
# importer uses; the add-on aliases it to bool (test_import.py prints the numpy it ran with).
# Usage: clients/blender/test.sh   (from anywhere; needs cargo, curl, blender, python3-numpy)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
here=$root/clients/blender
port=${PORT:-18093}
work=$root/target/ci-clients-blender
bin=${CARGO_TARGET_DIR:-$root/target}/release/toonwater
rm -rf "$work" && mkdir -p "$work/plain"
# The install test writes the add-on here, not into the user's Blender configuration.
export BLENDER_USER_SCRIPTS=$work/user-scripts

(cd "$root" && cargo build --release --quiet --bin toonwater)
blender --version | head -1
blender -b --factory-startup --python-expr 'import numpy' >/dev/null 2>&1 ||
  { echo "Blender's Python has no numpy (Debian: apt-get install python3-numpy)" >&2; exit 1; }

echo "--- a job through the server"
"$bin" serve --addr "127.0.0.1:$port" --data-dir "$work/data" >"$work/server.log" 2>&1 &
server_pid=$!
trap 'kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
export TOONWATER_URL=http://127.0.0.1:$port
for _ in $(seq 100); do curl -sf "$TOONWATER_URL/healthz" >/dev/null && break; sleep 0.1; done
curl -sf "$TOONWATER_URL/healthz" >/dev/null || { echo "server did not start" >&2; cat "$work/server.log"; exit 1; }
FRAMES=30 EVERY=10 OUTPUTS='["glb"]' POLL=0.2 OUT="$work/job.tar" "$root/clients/curl/job.sh" drop

echo "--- a paused live session"
curl -sf -D "$work/session.headers" -o /dev/null -H 'content-type: application/json' \
  --data '{"preset": "drop"}' "$TOONWATER_URL/v1/sessions"
session=$(sed -n 's/^[Ll]ocation: *\/v1\/sessions\/\([^[:space:]]*\).*/\1/p' "$work/session.headers" | tr -d '\r')
[ -n "$session" ] || { echo "no session id" >&2; exit 1; }
curl -sf -o "$work/live.glb" "$TOONWATER_URL/v1/sessions/$session/mesh.glb"

echo "--- meshes from the CLI, without speeds"
for frame in 0 1; do
  "$bin" mesh drop --frame "$frame" --no-speed --out "$work/plain/mesh_$(printf %05d "$frame").glb" >/dev/null
done

# run_blender LOG ARGS...: Blender's own output goes to LOG; the test's lines are shown.
run_blender() {
  local log=$1
  shift
  blender -b --factory-startup "$@" >"$log" 2>&1 || true
  grep -E '^(ok|---|Traceback|  File|[A-Za-z]*Error|toonwater:|blender add-on ok)' "$log" || true
  grep -q '^blender add-on ok$' "$log" || { echo "blender test failed; see $log" >&2; exit 1; }
}

echo "--- blender: the add-on's operator and Python API"
run_blender "$work/blender.log" --python "$here/test_import.py" -- \
  "$work/job.tar" "$TOONWATER_URL" "$session" "$work/live.glb" "$work/plain" "$work"

echo "--- blender: the add-on's command line writes a .blend that plays without the add-on"
blender -b --factory-startup --python "$here/toonwater_import.py" -- "$work/job.tar" \
  --server "$TOONWATER_URL" --save "$work/job.blend" >"$work/blender-cli.log" 2>&1
grep '^toonwater:' "$work/blender-cli.log" || { cat "$work/blender-cli.log"; exit 1; }
run_blender "$work/blender-saved.log" "$work/job.blend" --python "$here/test_import.py" -- \
  --saved "$work/job.tar"
echo "blender clients ok"
