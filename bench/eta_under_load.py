#!/usr/bin/env python3
"""How well herdlab's times follow the wall time the pool gets: the same experiments on an
idle machine and on one loaded by another process (a `herdlab simulate` on both cores).

For each condition it starts `herdlab serve` (a fresh database, calibrated on the idle
machine first), submits four experiments that run at once and a fifth that waits behind
them, and reads GET /experiments/{id} every second. It prints, per condition:

- estimate: the fifth experiment's own estimate (wall seconds on the whole pool);
- queued ETA: the fifth's ETA read 6 s after submission, when it waits and the pace is
  known, as a time from submission, against when it actually ended;
- own-estimate ETA: what the ETA was before (the fifth's own estimate alone);
- pace: the pool's pace the server reported (1 as calibrated);
- a running experiment's ETA at a quarter of its trials against when it ended.

  python3 bench/eta_under_load.py [HERDLAB_BIN]      (about 3 minutes on 2 cores)
Talks only to 127.0.0.1.
"""
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

BIN = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/herdlab")
# four that each take a while (about 25 s of CPU), and a smaller one behind them
RUNNING = {"kind": "evaluation", "params": {"trials": 600, "duration": 1500}}
QUEUED = {"kind": "evaluation", "params": {"trials": 150, "duration": 1500}}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def call(port, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read() or b"null")


def condition(loaded, db_template):
    work = tempfile.mkdtemp(prefix="herdlab-eta-")
    db = os.path.join(work, "h.db")
    shutil.copy(db_template, db)
    port = free_port()
    server = subprocess.Popen([BIN, "serve", "--db", db, "--port", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    hog = None
    try:
        for _ in range(100):
            try:
                call(port, "GET", "/health")
                break
            except Exception:
                time.sleep(0.1)
        if loaded:
            hog = subprocess.Popen([BIN, "simulate", "--trials", "100000", "--threads", "2", "--duration", "1500"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(1)
        t0 = time.time()
        ids = [call(port, "POST", "/experiments", dict(RUNNING, name=f"running {i}"))["id"] for i in range(4)]
        last = call(port, "POST", "/experiments", dict(QUEUED, name="queued"))
        queued_id = last["id"]
        own_estimate = last["estimate"]["wall_seconds"]
        queued_eta = pace = None
        quarter_eta = None
        ended = {}
        while len(ended) < 5:
            now = time.time() - t0
            for i in ids + [queued_id]:
                if i in ended:
                    continue
                e = call(port, "GET", f"/experiments/{i}")
                if e["status"] in ("done", "failed", "cancelled"):
                    ended[i] = now
                    continue
                if i == queued_id and queued_eta is None and now >= 6 and e["status"] == "queued":
                    queued_eta = now + e["progress"]["eta_seconds"]
                    pace = e["pool"]["pace"]
                if i == ids[0] and quarter_eta is None and e["progress"]["done"] >= e["progress"]["total"] / 4:
                    quarter_eta = now + e["progress"]["eta_seconds"]
            time.sleep(1)
        return {"estimate": own_estimate, "queued_eta": queued_eta, "queued_actual": ended[queued_id],
                "pace": pace, "running_eta": quarter_eta, "running_actual": ended[ids[0]]}
    finally:
        if hog:
            hog.kill()
        server.terminate()
        server.wait()
        shutil.rmtree(work, ignore_errors=True)


def main():
    template = os.path.join(tempfile.mkdtemp(prefix="herdlab-eta-"), "calibrated.db")
    subprocess.run([BIN, "calibrate", "--db", template], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = {c: condition(c == "loaded", template) for c in ("idle", "loaded")}
    print("| machine | own estimate (s) | queued: own-estimate ETA | queued: ETA at 6 s | queued: actual end | pace reported | running: ETA at 1/4 | running: actual end |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        def f(x):
            return "–" if x is None else f"{x:.1f}"
        print(f"| {name} | {f(r['estimate'])} | {f(r['estimate'])} | {f(r['queued_eta'])} | {f(r['queued_actual'])} | "
              f"{f(r['pace'])} | {f(r['running_eta'])} | {f(r['running_actual'])} |")


if __name__ == "__main__":
    main()
