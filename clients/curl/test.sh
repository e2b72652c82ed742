#!/usr/bin/env bash
# CI test of the curl clients: starts a server on loopback, runs render-frames.sh, meshes.sh
# and job.sh with small sizes, checks that every PNG and .glb they saved is valid, checks
# that a server error is shown and fails the script, and stops the server.
# Usage: clients/curl/test.sh   (from anywhere; needs ./target/release/toonwater built)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
here=$root/clients/curl
port=${PORT:-18091}
work=$root/target/ci-clients-curl
rm -rf "$work" && mkdir -p "$work"

"$root/target/release/toonwater" serve --addr "127.0.0.1:$port" --data-dir "$work/data" \
  >"$work/server.log" 2>&1 &
server_pid=$!
trap 'kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
export TOONWATER_URL=http://127.0.0.1:$port
for _ in $(seq 100); do curl -sf "$TOONWATER_URL/healthz" >/dev/null && break; sleep 0.1; done
curl -sf "$TOONWATER_URL/healthz" >/dev/null || { echo "server did not start" >&2; cat "$work/server.log"; exit 1; }

# check.py KIND FILE...: PNG signature and IHDR size, or glTF binary header and length.
check() {
  python3 - "$@" <<'PY'
import struct, sys
kind, want_w, want_h, files = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
assert files, "no files"
for f in files:
    data = open(f, "rb").read()
    if kind == "png":
        assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{f}: not a PNG"
        assert data[12:16] == b"IHDR", f"{f}: no IHDR"
        w, h = struct.unpack(">II", data[16:24])
        assert (w, h) == (want_w, want_h), f"{f}: {w}x{h}, want {want_w}x{want_h}"
        assert data[-8:-4] == b"IEND", f"{f}: truncated"
    else:
        magic, version, length = struct.unpack("<4sII", data[:12])
        assert magic == b"glTF" and version == 2, f"{f}: not glTF 2 binary"
        assert length == len(data), f"{f}: header length {length} != {len(data)} bytes"
        clen, ctype = struct.unpack("<I4s", data[12:20])
        assert ctype == b"JSON", f"{f}: first chunk is not JSON"
print(f"{len(files)} {kind} files ok")
PY
}

echo "--- render-frames.sh"
FRAMES=3 STEP=2 WIDTH=160 HEIGHT=90 CAMERA=front OUT="$work/frames" "$here/render-frames.sh" drop
n=$(find "$work/frames" -name 'frame_*.png' | wc -l)
[ "$n" -eq 3 ] || { echo "want 3 PNGs, got $n" >&2; exit 1; }
check png 160 90 "$work"/frames/*.png
[ -f "$work/frames/frame_000004.png" ] || { echo "frame numbers wrong" >&2; ls "$work/frames"; exit 1; }

echo "--- render-frames.sh with a scene file"
cat >"$work/scene.json" <<'JSON'
{ "domain": { "min": [0, 0, 0], "max": [0.2, 0.2, 0.2] },
  "fluid": { "particle_spacing": 0.01, "kernel_ratio": 1.7, "stiffness": 20 },
  "blocks": [{ "min": [0, 0, 0], "max": [0.1, 0.1, 0.1] }] }
JSON
FRAMES=2 STEP=1 WIDTH=64 HEIGHT=48 OUT="$work/scene-frames" "$here/render-frames.sh" "$work/scene.json"
check png 64 48 "$work"/scene-frames/*.png

echo "--- meshes.sh"
COUNT=3 STEP=2 OUT="$work/meshes" "$here/meshes.sh" drop
n=$(find "$work/meshes" -name 'frame_*.glb' | wc -l)
[ "$n" -eq 3 ] || { echo "want 3 meshes, got $n" >&2; exit 1; }
check glb 0 0 "$work"/meshes/*.glb

echo "--- job.sh"
FRAMES=6 EVERY=3 WIDTH=96 HEIGHT=64 POLL=0.2 OUT="$work/job.tar" "$here/job.sh" drop
mkdir -p "$work/job" && tar -xf "$work/job.tar" -C "$work/job"
ls "$work/job"
[ -f "$work/job/manifest.json" ] || { echo "no manifest.json in the archive" >&2; exit 1; }
check png 96 64 "$work"/job/*.png
check glb 0 0 "$work"/job/*.glb

echo "--- errors: an unknown preset fails with the server's message"
if PRESET=no_such_preset OUT="$work/bad" "$here/render-frames.sh" 2>"$work/err.txt"; then
  echo "render-frames.sh succeeded on an unknown preset" >&2; exit 1
fi
cat "$work/err.txt"
grep -q '"error"' "$work/err.txt" || { echo "the server's JSON error was not shown" >&2; exit 1; }
if FRAMES=0 OUT="$work/bad.tar" "$here/job.sh" drop 2>"$work/err2.txt"; then
  echo "job.sh succeeded with frames=0" >&2; exit 1
fi
grep -q '"error"' "$work/err2.txt" || { echo "job.sh did not show the server's error" >&2; exit 1; }

echo "--- sessions were cleaned up"
sessions=$(curl -sf "$TOONWATER_URL/v1/sessions")
[ "$sessions" = '{"sessions":[]}' ] || { echo "sessions left behind: $sessions" >&2; exit 1; }
echo "curl clients ok"
