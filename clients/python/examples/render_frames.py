"""Render a frame sequence: create a session, step it, save cartoon PNGs.

    python3 render_frames.py [--url URL] [--preset drop] [--count 10] [--step 5] [--out frames]
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from toonwater_client import Client, parse_png_size  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default=os.environ.get("TOONWATER_URL", "http://127.0.0.1:8080"))
    p.add_argument("--preset", default="drop")
    p.add_argument("--count", type=int, default=10)
    p.add_argument("--step", type=int, default=5)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--camera", default="three_quarter")
    p.add_argument("--out", default="frames")
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    saved = []
    with Client(a.url).session(preset=a.preset) as s:
        for i in range(a.count):
            if i:
                s.step(a.step)
            png = s.frame_png(a.width, a.height, a.camera)
            assert parse_png_size(png) == (a.width, a.height)
            path = os.path.join(a.out, f"frame_{s.last_status['frame']:06d}.png")
            with open(path, "wb") as f:
                f.write(png)
            print(path)
            saved.append(path)
    return saved


if __name__ == "__main__":
    main()
