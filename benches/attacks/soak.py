#!/usr/bin/env python3
"""A bounded soak run of the service on loopback (issue 13, "a soak run"), standard library
only. It starts `toonwater serve` itself on a fresh data directory and, for SECONDS:

  - keeps 32 sessions alive (recreating those a restart dropped), stepping them and asking
    for particles, meshes and frames from 8 HTTP worker threads;
  - holds 50 WebSocket particle streams open on them (reopened when they close), reading
    every message;
  - submits small render jobs and deletes some finished ones;
  - every 20 to 40 s kills the server with SIGKILL and starts it again on the same data
    directory and port.

It prints, as one JSON object: requests tried, answers by status class, 5xx, connection
errors while the server was down, unexpected server exits (crashes: an exit it did not
cause), restarts, the server's VmRSS high-water mark (from /proc, sampled every 0.2 s),
and what was lost: finished jobs (done before a kill) that are missing or changed after
it, deleted jobs that came back, and job files that fail to download.

  soak.py BINARY [SECONDS] [PORT]      (default 180 s, port 18190)
"""

import http.client
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

SESSIONS = 32
STREAMS = 50
WORKERS = 8

lock = threading.Lock()
stats = {
    "requests": 0,
    "2xx": 0,
    "4xx": 0,
    "5xx": 0,
    "refused_while_down": 0,
    "ws_opened": 0,
    "ws_messages": 0,
    "jobs_submitted": 0,
    "jobs_done_seen": 0,
    "jobs_deleted": 0,
    "restarts": 0,
    "crashes": 0,
    "rss_peak_mb": 0.0,
}
five_xx = []
by_status = {}  # 4xx and 5xx answers by status
stop = threading.Event()


def count(key, n=1):
    with lock:
        stats[key] += n


class Server:
    """The server process: started, killed with SIGKILL and restarted by the soak."""

    def __init__(self, binary, port, data_dir):
        self.binary, self.port, self.data_dir = binary, port, data_dir
        self.proc = None
        self.killing = False
        self.log = open(os.path.join(data_dir, "..", "server.log"), "ab")

    def start(self):
        env = dict(os.environ, TOONWATER_DATA_DIR=self.data_dir, RUST_LOG="warn")
        self.proc = subprocess.Popen(
            [self.binary, "serve", "--addr", f"127.0.0.1:{self.port}"],
            stdout=self.log, stderr=self.log, env=env)
        for _ in range(200):
            try:
                if request(self.port, "GET", "/healthz", count_it=False)[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise RuntimeError("the server did not start")

    def kill9(self):
        self.killing = True
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self.killing = False

    def rss_mb(self):
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1]) / 1024
        except OSError:
            pass
        return 0.0


def request(port, method, path, body=None, count_it=True, timeout=60):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    data = json.dumps(body).encode() if body is not None else None
    headers = {"Content-Type": "application/json"} if data is not None else {}
    try:
        c.request(method, path, body=data, headers=headers)
        r = c.getresponse()
        out = r.read()
    finally:
        c.close()
    if count_it:
        count("requests")
        cls = f"{r.status // 100}xx"
        if cls in stats:
            count(cls)
        if r.status >= 400:
            with lock:
                by_status[r.status] = by_status.get(r.status, 0) + 1
        if r.status >= 500:
            with lock:
                five_xx.append(f"{method} {path} -> {r.status} {out[:200]!r}")
    return r.status, out


def call(port, method, path, body=None):
    """A request that may meet a server that is down: counted, never raised."""
    try:
        return request(port, method, path, body)
    except (OSError, http.client.HTTPException):
        count("requests")
        count("refused_while_down")
        return None, b""


SCENE = {
    "domain": {"min": [0, 0, 0], "max": [0.2, 0.2, 0.2]},
    "fluid": {"particle_spacing": 0.01, "kernel_ratio": 1.7, "stiffness": 20},
    "solver": {"frame_dt": 0.01, "cfl": 0.4, "max_substeps": 64},
    "blocks": [{"min": [0, 0, 0], "max": [0.2, 0.2, 0.05]}],
}

sessions = []  # ids alive on the current server


def keep_sessions(port):
    """Recreates sessions up to SESSIONS (a restart drops them: they live in memory)."""
    alive = []
    for sid in list(sessions):
        status, _ = call(port, "GET", f"/v1/sessions/{sid}")
        if status == 200:
            alive.append(sid)
    while len(alive) < SESSIONS and not stop.is_set():
        status, body = call(port, "POST", "/v1/sessions", {"scene": SCENE})
        if status != 201:
            break
        alive.append(json.loads(body)["id"])
    with lock:
        sessions[:] = alive


def worker(port, seed):
    rng = random.Random(seed)
    while not stop.is_set():
        with lock:
            sid = rng.choice(sessions) if sessions else None
        if sid is None:
            time.sleep(0.2)
            continue
        r = rng.random()
        if r < 0.4:
            call(port, "POST", f"/v1/sessions/{sid}/step", {"frames": rng.randint(1, 3)})
        elif r < 0.6:
            call(port, "GET", f"/v1/sessions/{sid}/particles")
        elif r < 0.75:
            call(port, "GET", f"/v1/sessions/{sid}/mesh.glb")
        elif r < 0.85:
            call(port, "GET", f"/v1/sessions/{sid}/frame.png?width=160&height=90")
        elif r < 0.95:
            call(port, "GET", f"/v1/sessions/{sid}")
        else:
            call(port, "GET", "/v1/sessions/nope")


def ws_client(port, seed):
    """One stream, reopened whenever it closes, every message read."""
    rng = random.Random(seed)
    while not stop.is_set():
        with lock:
            sid = rng.choice(sessions) if sessions else None
        if sid is None:
            time.sleep(0.2)
            continue
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=10)
            s.sendall((
                f"GET /v1/sessions/{sid}/stream?kind=particles HTTP/1.1\r\n"
                f"Host: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
            ).encode())
            head = s.recv(4096)
            if not head.startswith(b"HTTP/1.1 101"):
                s.close()
                time.sleep(0.5)
                continue
            count("ws_opened")
            s.settimeout(30)
            while not stop.is_set():
                chunk = s.recv(65536)
                if not chunk:
                    break
                count("ws_messages")  # chunks, a lower bound on messages
            s.close()
        except OSError:
            time.sleep(0.2)


jobs_done = {}  # id -> sorted file list, of jobs seen done
jobs_deleted = set()
maybe_deleted = set()  # a DELETE sent, its answer lost to a kill
lost = []
# Held by the jobs loop for each round and by a check, so a check's listing and the
# deletions it compares with are of one moment.
jobs_lock = threading.Lock()


def jobs_loop(port, seed):
    rng = random.Random(seed)
    while not stop.is_set():
        with jobs_lock:
            jobs_round(port, rng)
        time.sleep(1.0)


def jobs_round(port, rng):
    status, body = call(port, "POST", "/v1/jobs", {"scene": SCENE, "frames": 4, "every": 2})
    if status == 202:
        count("jobs_submitted")
    status, body = call(port, "GET", "/v1/jobs")
    if status == 200:
        for j in json.loads(body)["jobs"]:
            if j["state"] == "done" and j["id"] not in jobs_done:
                jobs_done[j["id"]] = sorted(j["files"])
                count("jobs_done_seen")
    done = [j for j in jobs_done if j not in jobs_deleted]
    if len(done) > 6:
        victim = rng.choice(done)
        status, _ = call(port, "DELETE", f"/v1/jobs/{victim}")
        if status is None:
            # The server was killed while deleting: the job may be gone, rightly.
            maybe_deleted.add(victim)
        if status == 204:
            jobs_deleted.add(victim)
            del jobs_done[victim]
            count("jobs_deleted")


def check_jobs(port):
    """After a restart: every job seen done is still done with its files; none deleted
    is back; one file of each downloads."""
    with jobs_lock:
        check_jobs_now(port)


def check_jobs_now(port):
    status, body = call(port, "GET", "/v1/jobs")
    if status != 200:
        return
    listed = {j["id"]: j for j in json.loads(body)["jobs"]}
    for jid, files in list(jobs_done.items()):
        j = listed.get(jid)
        if j is None and jid in maybe_deleted:
            del jobs_done[jid]
            continue
        if j is None or j["state"] != "done" or sorted(j["files"]) != files:
            lost.append(f"job {jid} was done with {files}, now {j and j['state']}")
            continue
        if files:
            st, _ = call(port, "GET", f"/v1/jobs/{jid}/files/{files[0]}")
            if st != 200:
                lost.append(f"job {jid} file {files[0]}: {st}")
    for jid in jobs_deleted:
        if jid in listed:
            lost.append(f"deleted job {jid} is listed again")


def main():
    binary = os.path.abspath(sys.argv[1])
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 180
    port = int(sys.argv[3]) if len(sys.argv) > 3 else 18190
    root = tempfile.mkdtemp(prefix="toonwater-soak-")
    data = os.path.join(root, "data")
    os.makedirs(data)
    server = Server(binary, port, data)
    server.start()
    keep_sessions(port)
    threads = [threading.Thread(target=worker, args=(port, i), daemon=True)
               for i in range(WORKERS)]
    threads += [threading.Thread(target=ws_client, args=(port, 100 + i), daemon=True)
                for i in range(STREAMS)]
    threads.append(threading.Thread(target=jobs_loop, args=(port, 7), daemon=True))
    for t in threads:
        t.start()
    rng = random.Random(1)
    t0 = time.time()
    next_kill = t0 + rng.uniform(20, 40)
    next_keep = t0 + 5
    while time.time() - t0 < seconds:
        time.sleep(0.2)
        with lock:
            stats["rss_peak_mb"] = max(stats["rss_peak_mb"], server.rss_mb())
        if server.proc.poll() is not None and not server.killing:
            count("crashes")
            server.start()
        if time.time() >= next_kill:
            server.kill9()
            count("restarts")
            server.start()
            check_jobs(port)
            next_kill = time.time() + rng.uniform(20, 40)
        if time.time() >= next_keep:
            keep_sessions(port)
            next_keep = time.time() + 5
    stop.set()
    check_jobs(port)
    server.proc.send_signal(signal.SIGTERM)
    try:
        exit_code = server.proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        server.proc.kill()
        exit_code = "killed after 30 s"
    for t in threads:
        t.join(timeout=5)
    report = dict(stats)
    report.update({
        "deletes_cut_by_a_kill": len(maybe_deleted),
        "seconds": seconds,
        "sessions": SESSIONS,
        "streams": STREAMS,
        "rss_peak_mb": round(stats["rss_peak_mb"], 1),
        "lost": lost,
        "errors_by_status": {str(k): v for k, v in sorted(by_status.items())},
        "five_xx_samples": five_xx[:10],
        "final_sigterm_exit": exit_code,
    })
    if lost:
        report["kept_for_inspection"] = root
    print(json.dumps(report, indent=1))
    if not lost:
        shutil.rmtree(root, ignore_errors=True)
    return 1 if (stats["5xx"] or stats["crashes"] or lost) else 0


if __name__ == "__main__":
    sys.exit(main())
