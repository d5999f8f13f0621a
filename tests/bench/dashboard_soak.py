#!/usr/bin/python3
"""Memory of twinguard serve over a long use: its resident set size (VmRSS) at the start and the
end, and once a minute, while a client keeps it busy the way a user would.

  python3 tests/bench/dashboard_soak.py BINARY [--minutes 10] [--scene SCENE] [--set NAME=VALUE ...]

The client, all the time: polls /api/status and /api/series, fetches every new cell image and a
camera's depth image, opens Server-Sent Event streams and drops them after a few events, moves
kp_a (a live change) every 2 s, resets the episode every 30 s, changes a layout parameter (a
reload) every 3 minutes, runs a small sweep every 4 minutes and lists the run folders. It prints
one line per minute and a summary with the start (after the first minute, once the scene and
renderer are up) and end RSS, the reached speed and the cell images per second.
"""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request


def rss_mb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--scene", default=None)
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="tg_soak_")
    cmd = [args.binary, "serve"] + ([args.scene] if args.scene else []) + ["--port", "0", "--runs", os.path.join(work, "runs")]
    for s in args.set:
        cmd += ["--set", s]
    log = open(os.path.join(work, "serve.log"), "w+")
    server = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    port = None
    for _ in range(1200):
        log.flush()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", open(log.name).read())
        if m:
            port = int(m.group(1))
            break
        if server.poll() is not None:
            print(open(log.name).read())
            return 1
        time.sleep(0.1)
    base = "http://127.0.0.1:%d" % port

    def call(path, body=None, raw=False):
        req = urllib.request.Request(base + path, data=None if body is None else json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                data = r.read()
                return data if raw else json.loads(data)
        except urllib.error.HTTPError as e:
            return None

    def stream_once():
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(b"GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n")
        got = b""
        while got.count(b"event: update") < 3:
            chunk = s.recv(65536)
            if not chunk:
                break
            got += chunk
        s.close()

    start = time.time()
    end = start + 60.0 * args.minutes
    since, frame_seq, frames, requests = 0, -1, 0, 0
    next_live, next_reset, next_reload, next_sweep, next_stream, next_minute = start, start + 30, start + 180, start + 240, start, start + 60
    kp = 0.1
    layout_flip = False
    lines = []
    first_rss = None
    while time.time() < end:
        now = time.time()
        st = call("/api/status")
        requests += 1
        if st is None:
            continue
        s = call("/api/series?since=%d" % since)
        if s:
            since = s["newest"]
        if st["frame_seq"] != frame_seq:
            if call("/api/frame.png", raw=True):
                frames += 1
            frame_seq = st["frame_seq"]
        if st.get("cameras", 0) > 0:
            call("/api/camera.png?camera=0", raw=True)
        if now >= next_stream:
            stream_once()
            next_stream = now + 5
        if now >= next_live:
            kp = 0.1 if kp > 0.3 else kp + 0.05
            call("/api/params", {"kp_a": kp})
            next_live = now + 2
        if now >= next_reset:
            call("/api/control", {"action": "reset"})
            next_reset = now + 30
        if now >= next_reload:
            layout_flip = not layout_flip
            call("/api/params", {"log_every" if args.scene is None else "record_every": 20 if layout_flip else 10})
            next_reload = now + 180
        if now >= next_sweep:
            call("/api/sweep", {"params": [{"name": "kp_a", "lo": 0.05, "hi": 0.3, "n": 2}], "threads": 1})
            call("/api/runs")
            next_sweep = now + 240
        if now >= next_minute:
            rss = rss_mb(server.pid)
            if first_rss is None:
                first_rss = rss
            line = "%5.1f min  RSS %7.1f MB  state %-8s episode %3d  reached %.3f x  cell images %.1f/s  page got %d" % (
                (now - start) / 60, rss, st["state"], st["episode"], st.get("achieved_speed", 0), st.get("view_fps", 0), frames)
            print(line, flush=True)
            lines.append(line)
            next_minute = now + 60
        time.sleep(0.05)
    last_rss = rss_mb(server.pid)
    st = call("/api/status")
    server.send_signal(signal.SIGINT)
    code = server.wait(timeout=120)
    print("summary: RSS %.1f MB after the first minute, %.1f MB at %.1f min; %d requests; serve exit %d" % (
        first_rss, last_rss, (time.time() - start) / 60, requests, code))
    print("last status: reached %.3f x, cell images %.1f/s; slowest live change to a running controller %.2f ms, "
          "to one being set up %.1f ms" % (st.get("achieved_speed", 0), st.get("view_fps", 0), st.get("live_latency_max_ms", 0),
                                           st.get("setup_wait_max_ms", 0)))
    shutil.rmtree(work, ignore_errors=True)
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
