#!/usr/bin/env bash
# CI test of the Python client: a venv under target/ with requests and websockets, a server
# on loopback, the three examples run with small sizes and asserts on what they receive,
# then the server is stopped.
# Usage: clients/python/test.sh   (needs ./target/release/toonwater built)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
port=${PORT:-18092}
work=$root/target/ci-clients-python
venv=$root/target/ci-clients-venv
rm -rf "$work" && mkdir -p "$work"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q "requests>=2.25,<3" "websockets>=11"

"$root/target/release/toonwater" serve --addr "127.0.0.1:$port" --data-dir "$work/data" \
  >"$work/server.log" 2>&1 &
server_pid=$!
trap 'kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
url=http://127.0.0.1:$port
for _ in $(seq 100); do curl -sf "$url/healthz" >/dev/null && break; sleep 0.1; done

cd "$work"
TOONWATER_URL=$url timeout 300 "$venv/bin/python" -W error::DeprecationWarning - "$root/clients/python" <<'PY'
import os, sys
sys.path.insert(0, sys.argv[1])
sys.path.insert(0, os.path.join(sys.argv[1], "examples"))
from toonwater_client import ApiError, Client, parse_glb, parse_png_size
import render_frames, run_job, stream_meshes

url = os.environ["TOONWATER_URL"]
tw = Client(url)
assert any(p["name"] == "drop" for p in tw.presets()["presets"]), tw.presets()

# Frames: 3 PNGs of the asked size, numbered by the session's frame.
saved = render_frames.main(["--url", url, "--count", "3", "--step", "2", "--width", "120",
                            "--height", "80", "--out", "frames"])
assert [os.path.basename(p) for p in saved] == ["frame_000000.png", "frame_000002.png",
                                                "frame_000004.png"], saved
for p in saved:
    assert parse_png_size(open(p, "rb").read()) == (120, 80)

# Stream: 5 meshes from a running session, distinct frames `every` apart, valid glb.
got = stream_meshes.main(["--url", url, "--count", "5", "--every", "2", "--out", "meshes"])
assert len(got) == 5, len(got)
frames = [m.frame for m in got]
assert all(m.kind == "mesh" for m in got)
assert all(b - a >= 2 for a, b in zip(frames, frames[1:])), frames
assert all(b.time > a.time for a, b in zip(got, got[1:]))
for m in got:
    g = parse_glb(m.payload)
    assert g["asset"]["version"] == "2.0" and g["meshes"], g.keys()

# Job: done, all frames, archive with manifest.json and the pngs/glbs.
record, names = run_job.main(["--url", url, "--preset", "drop", "--frames", "6", "--every",
                              "3", "--width", "96", "--height", "64", "--out", "job"])
assert record["state"] == "done" and record["frames_done"] == 6, record
assert "manifest.json" in [os.path.basename(n) for n in names], names
pngs = [n for n in names if n.endswith(".png")]
glbs = [n for n in names if n.endswith(".glb")]
assert len(pngs) >= 2 and len(glbs) >= 2, names
for n in pngs:
    assert parse_png_size(open(os.path.join("job", n), "rb").read()) == (96, 64)

# Errors come back as ApiError with the server's code and field.
try:
    tw.session(preset="no_such_preset")
    raise SystemExit("an unknown preset was accepted")
except ApiError as e:
    assert e.status in (404, 422) and e.code and e.message, e
    print("error as expected:", e)
with tw.session(preset="drop") as s:
    try:
        s.step(0)
        raise SystemExit("frames=0 accepted")
    except ApiError as e:
        assert e.status == 422 and e.field == "frames", (e, e.field)
assert tw.sessions() == [], tw.sessions()
print("python client ok")
PY
