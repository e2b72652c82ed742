"""Run a render job with a progress bar, then download and unpack its archive.

    python3 run_job.py [--url URL] [--preset dam_break] [--frames 100] [--every 5] [--out job]
"""
import argparse
import io
import os
import sys
import tarfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from toonwater_client import Client  # noqa: E402


def bar(record, width=30):
    done, total = record["frames_done"], max(record["frames_total"], 1)
    n = width * done // total
    eta = record.get("eta_s")
    eta = f"eta {eta:.0f} s" if eta is not None else ""
    sys.stderr.write(f"\r[{'#' * n}{'.' * (width - n)}] {done}/{total} {record['state']:<8} {eta:<12}")
    sys.stderr.flush()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default=os.environ.get("TOONWATER_URL", "http://127.0.0.1:8080"))
    p.add_argument("--preset", default="dam_break")
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--every", type=int, default=5)
    p.add_argument("--outputs", default="glb,png")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--out", default="job")
    a = p.parse_args(argv)
    job = Client(a.url).submit_job(a.frames, preset=a.preset, every=a.every,
                                   outputs=a.outputs.split(","), width=a.width,
                                   height=a.height)
    record = job.wait(poll=0.2, progress=bar)
    sys.stderr.write("\n")
    os.makedirs(a.out, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(job.archive())) as tar:
        names = tar.getnames()
        # The "data" filter refuses paths outside a.out (Python >= 3.12; backported to 3.9+).
        safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
        tar.extractall(a.out, **safe)
    print(f"job {job.id}: {len(names)} files in {a.out}/")
    return record, names


if __name__ == "__main__":
    main()
