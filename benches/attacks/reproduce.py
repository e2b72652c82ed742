#!/usr/bin/env python3
"""Reproductions of issue 13's resource attacks against a running server, standard library
only, loopback only. Each prints one line of figures.

  ping-flood PID URL [SECONDS] [CONNECTIONS]
      Opens a particles stream, sets a 4 KiB receive buffer, sends masked 125-byte pings
      in a loop and never reads; prints the server's VmRSS (from /proc/PID/status) over
      time and how the connection ended.
  cache PID URL
      Creates three `drop` sessions, steps each to frame 30 and asks each for meshes at
      cell sizes 0.00087 to 0.0025 m (kernel radius 16 cells); prints how many were
      served or refused and the server's VmRSS peak and idle.
  idle URL [CONNECTIONS] [SECONDS]
      Opens CONNECTIONS idle TCP connections (half of them slow-loris: a request line
      and no end of headers), waits SECONDS and prints how many the server still holds
      open, and how long `/healthz` takes meanwhile.
  gzip-healthz URL [REQUESTS]
      Runs REQUESTS parallel `mesh.glb` requests with `Accept-Encoding: gzip` against a
      fresh `drop` session while timing `/healthz`; prints its p50 and max.
"""

import http.client
import json
import os
import socket
import statistics
import sys
import threading
import time
import urllib.parse


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def request(base, method, path, body=None, headers=None):
    u = urllib.parse.urlparse(base)
    c = http.client.HTTPConnection(u.hostname, u.port, timeout=600)
    data = json.dumps(body).encode() if body is not None else None
    h = {"Content-Type": "application/json"} if data else {}
    h.update(headers or {})
    c.request(method, path, body=data, headers=h)
    r = c.getresponse()
    out = r.read()
    c.close()
    return r.status, out


def session(base, frames=30):
    status, body = request(base, "POST", "/v1/sessions", {"preset": "drop"})
    assert status == 201, body
    sid = json.loads(body)["id"]
    if frames:
        request(base, "POST", f"/v1/sessions/{sid}/step", {"frames": frames})
    return sid


def ping_frame():
    mask = os.urandom(4)
    payload = bytes(125)
    masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
    return bytes([0x89, 0x80 | 125]) + mask + masked


def flood(base, sid, stop, result, i):
    u = urllib.parse.urlparse(base)
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect((u.hostname, u.port))
    s.sendall(
        (
            f"GET /v1/sessions/{sid}/stream?kind=particles&every=1000 HTTP/1.1\r\n"
            f"Host: {u.hostname}:{u.port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    s.recv(1024)  # the 101, nothing more is ever read
    frame = ping_frame() * 32
    sent = 0
    s.settimeout(5)
    try:
        while not stop.is_set():
            s.sendall(frame)
            sent += 32
    except OSError as e:
        result[i] = f"dropped after {sent} pings ({type(e).__name__})"
    else:
        result[i] = f"open after {sent} pings"
    s.close()


def ping_flood(pid, base, seconds=60, conns=1):
    sid = session(base, frames=0)
    stop = threading.Event()
    result = {}
    threads = [
        threading.Thread(target=flood, args=(base, sid, stop, result, i)) for i in range(conns)
    ]
    start_kb = rss_kb(pid)
    peak = start_kb
    for t in threads:
        t.start()
    t0 = time.time()
    while time.time() - t0 < seconds:
        time.sleep(1)
        peak = max(peak, rss_kb(pid))
    stop.set()
    for t in threads:
        t.join()
    print(
        f"ping-flood {conns} conn {seconds} s: VmRSS {start_kb / 1024:.1f} MB -> peak "
        f"{peak / 1024:.1f} MB, end {rss_kb(pid) / 1024:.1f} MB; "
        + "; ".join(sorted(set(result.values())))
    )
    request(base, "DELETE", f"/v1/sessions/{sid}")


def gzip_healthz(base, n=50):
    sid = session(base)
    statuses = []

    def mesh():
        st, _ = request(
            base,
            "GET",
            f"/v1/sessions/{sid}/mesh.glb?cell_size=0.002",
            headers={"Accept-Encoding": "gzip"},
        )
        statuses.append(st)

    threads = [threading.Thread(target=mesh) for _ in range(n)]
    for t in threads:
        t.start()
    lat = []
    while any(t.is_alive() for t in threads):
        t0 = time.time()
        request(base, "GET", "/healthz")
        lat.append((time.time() - t0) * 1000)
        time.sleep(0.05)
    for t in threads:
        t.join()
    counts = {s: statuses.count(s) for s in sorted(set(statuses))}
    print(
        f"gzip-healthz {n} mesh requests: /healthz p50 {statistics.median(lat):.1f} ms, max "
        f"{max(lat):.0f} ms over {len(lat)} probes; mesh statuses {counts}"
    )
    request(base, "DELETE", f"/v1/sessions/{sid}")


def cache(pid, base):
    start = peak = rss_kb(pid)
    served = refused = biggest = 0
    for _ in range(3):
        sid = session(base)
        for cell in [0.00087, 0.0009, 0.0011, 0.0013, 0.0015, 0.0017, 0.002, 0.0025]:
            path = f"/v1/sessions/{sid}/mesh.glb?cell_size={cell}&kernel_radius={16 * cell}"
            status, body = request(base, "GET", path)
            if status == 200:
                served += 1
                biggest = max(biggest, len(body))
            else:
                refused += 1
            peak = max(peak, rss_kb(pid))
    time.sleep(2)
    print(
        f"cache: {served} meshes served (largest {biggest / 1e6:.1f} MB), {refused} refused; "
        f"VmRSS {start / 1024:.1f} MB -> peak {peak / 1024:.1f} MB, idle {rss_kb(pid) / 1024:.1f} MB"
    )


def idle(base, n=300, seconds=15):
    u = urllib.parse.urlparse(base)
    conns = []
    for i in range(n):
        s = socket.create_connection((u.hostname, u.port))
        if i % 2:
            s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        conns.append(s)
    time.sleep(seconds)
    t0 = time.time()
    request(base, "GET", "/healthz")
    health_ms = (time.time() - t0) * 1000
    still = 0
    for s in conns:
        s.setblocking(False)
        try:
            still += s.recv(1) != b""
        except BlockingIOError:
            still += 1
        except OSError:
            pass
        s.close()
    print(f"idle {n} connections ({n // 2} slow-loris), {seconds} s: {still} still open; "
          f"/healthz {health_ms:.1f} ms")


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "ping-flood":
        ping_flood(int(args[0]), args[1], *(int(a) for a in args[2:]))
    elif cmd == "cache":
        cache(int(args[0]), args[1])
    elif cmd == "idle":
        idle(args[0], *(int(a) for a in args[1:]))
    elif cmd == "gzip-healthz":
        gzip_healthz(args[0], *(int(a) for a in args[1:]))
    else:
        sys.exit(__doc__)
