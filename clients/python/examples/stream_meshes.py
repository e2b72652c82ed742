"""Stream meshes over the WebSocket while the session runs; save each .glb.

    python3 stream_meshes.py [--url URL] [--preset drop] [--count 10] [--every 2] [--out meshes]
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from toonwater_client import Client, parse_glb  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default=os.environ.get("TOONWATER_URL", "http://127.0.0.1:8080"))
    p.add_argument("--preset", default="drop")
    p.add_argument("--count", type=int, default=10)
    p.add_argument("--every", type=int, default=2)
    p.add_argument("--mode", default="fast", choices=["fast", "realtime"])
    p.add_argument("--out", default="meshes")
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    got = []
    with Client(a.url).session(preset=a.preset) as s:
        s.run(a.mode)
        try:
            for m in s.stream(kind="mesh", every=a.every, count=a.count):
                gltf = parse_glb(m.payload)
                path = os.path.join(a.out, f"frame_{m.frame:06d}.glb")
                with open(path, "wb") as f:
                    f.write(m.payload)
                print(f"{path}  t={m.time:.3f} s  {len(m.payload)} bytes  "
                      f"{len(gltf.get('meshes', []))} mesh(es)")
                got.append(m)
        finally:
            s.pause()
    return got


if __name__ == "__main__":
    main()
