#!/usr/bin/env python3
"""Registration on Slurm against the local executor (issue 16), measured on a one-node cluster
(scripts/slurm-local.sh) on this machine, through the real service on loopback:

  1. the same whole hand (the phantom's 19 bones, N postures) registered by a server with the
     local executor and by one with --executor slurm: wall time of each job, and whether the
     pose documents are identical (they must be: same seed);
  2. the overhead of one array task, submit to result ingested: a one-posture registration
     with 1 repeat on Slurm against the same locally;
  3. the ingest rate: a server killed while its tasks wait, the tasks run to the end, a new
     server re-attaches and takes every result in; results per second from its re-attachment
     to the job's end;
  4. the bytes of the shared folder and the database per hand, and from them a 100-hand study
     (50 postures each) on paper.

Usage: tests/bench/slurm_bench.py --handkin build/server/handkin [--postures 12] [--voxel 0.5]
Prints one table. Needs root (the cluster runs as root) and Debian's slurmctld, slurmd,
slurm-client and munge (scripts/install-deps.sh).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Server:
    def __init__(self, handkin, data, log, extra=()):
        self.log = open(log, "a")
        self.proc = subprocess.Popen([handkin, "serve", "--listen", "127.0.0.1:0", "--data", data,
                                      "--lease-seconds", "2", *extra],
                                     stdout=subprocess.PIPE, stderr=self.log, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)", line)
        if not m:
            sys.exit(f"server did not start: {line}")
        self.port = int(m.group(1))

    def request(self, method, path, token, body=None, data=None):
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}{path}", method=method,
                                     headers={"Authorization": f"Bearer {token}"})
        if body is not None:
            req.data = json.dumps(body).encode()
            req.add_header("Content-Type", "application/json")
        if data is not None:
            req.data = data
        with urllib.request.urlopen(req) as r:
            return json.loads(r.read() or b"null")

    def kill(self):
        self.proc.kill()
        self.proc.wait()

    def stop(self):
        self.proc.terminate()
        self.proc.wait()


def user(handkin, data):
    return subprocess.run([handkin, "user", "add", "bench", "--data", data], check=True,
                          capture_output=True, text=True).stdout.strip()


def hand(server, token, phantom, postures):
    h = server.request("POST", "/v1/hands", token, {"name": "bench", "reference_posture": "p00"})
    for p in postures:
        for kind in ("labels", "image"):
            with open(f"{phantom}/{p}_{kind}.nii.gz", "rb") as f:
                server.request("PUT", f"/v1/hands/{h['id']}/postures/{p}/{kind}", token, data=f.read())
    return h["id"]


def ingested(server, token, h):
    """Waits until every posture's points are extracted (its ingest job done)."""
    while True:
        ps = server.request("GET", f"/v1/hands/{h}/postures?limit=1000", token)["postures"]
        if all(p.get("ingest", {}).get("ingested_at") for p in ps):
            return
        time.sleep(0.2)


def wait(server, token, job, seconds=1800):
    end = time.time() + seconds
    while time.time() < end:
        j = server.request("GET", f"/v1/jobs/{job}", token)
        if j["state"] in ("succeeded", "failed", "cancelled"):
            return j
        time.sleep(0.1)
    sys.exit(f"job {job} did not end")


def register(server, token, h, repeats=100):
    job = server.request("POST", f"/v1/hands/{h}/registrations", token, {"repeats": repeats, "seed": 3})
    return job["id"]


def timed_registration(server, token, h, repeats=100):
    start = time.time()
    job = register(server, token, h, repeats)
    j = wait(server, token, job)
    assert j["state"] == "succeeded", j
    return time.time() - start, j


def poses(server, token, h):
    return [json.dumps(p, sort_keys=True) for p in
            server.request("GET", f"/v1/hands/{h}/poses?limit=1000", token)["poses"]]


def du(path):
    total = 0
    for d, _, files in os.walk(path):
        for f in files:
            total += os.path.getsize(os.path.join(d, f))
    return total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--handkin", default=f"{ROOT}/build/server/handkin")
    ap.add_argument("--postures", type=int, default=12)
    ap.add_argument("--voxel", default="0.5")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="handkin-slurm-bench-")
    cluster = f"{work}/cluster"
    out = subprocess.run([f"{ROOT}/scripts/slurm-local.sh", "start", cluster], capture_output=True,
                         text=True)
    if out.returncode != 0:
        sys.exit(out.stderr)
    os.environ["SLURM_CONF"] = f"{cluster}/slurm.conf"
    rows = []
    try:
        names = [f"p{i:02d}" for i in range(args.postures + 1)]
        subprocess.run([args.handkin, "phantom", "--quiet", "--postures", str(args.postures),
                        "--voxel", args.voxel, "--seed", "1", "--out", f"{work}/phantom"], check=True)
        shared = f"{work}/shared"
        os.makedirs(shared)
        cpus = os.cpu_count()
        slurm_flags = ["--executor", "slurm", "--slurm-partition", "debug", "--shared-dir", shared,
                       "--slurm-cpus-per-task", "1"]

        # 1. The whole hand, locally and on Slurm.
        local_data, slurm_data = f"{work}/local", f"{work}/slurm"
        lt, st = user(args.handkin, local_data), user(args.handkin, slurm_data)
        local = Server(args.handkin, local_data, f"{work}/local.log")
        slurm = Server(args.handkin, slurm_data, f"{work}/slurm.log", slurm_flags)
        lh, sh = hand(local, lt, f"{work}/phantom", names), hand(slurm, st, f"{work}/phantom", names)
        ingested(local, lt, lh)
        ingested(slurm, st, sh)
        local_s, _ = timed_registration(local, lt, lh)
        db_before = os.path.getsize(f"{slurm_data}/handkin.db")
        slurm_s, _ = timed_registration(slurm, st, sh)
        same = poses(local, lt, lh) == poses(slurm, st, sh)
        n = args.postures
        rows += [(f"whole hand, {n} postures x 19 bones: local executor ({cpus} threads)", f"{local_s:.1f} s"),
                 (f"the same on Slurm ({n} tasks, 1 CPU each, {cpus} at a time)", f"{slurm_s:.1f} s"),
                 ("pose documents identical (same seed)", "yes" if same else "NO")]

        # 2. One array task, submit to ingested, against the same work locally.
        # The task gets every core, as the local job's threads do: the difference is overhead.
        one = ["p00", "p01"]
        wide_data = f"{work}/wide"
        wt = user(args.handkin, wide_data)
        wide = Server(args.handkin, wide_data, f"{work}/wide.log",
                      slurm_flags[:-1] + [str(cpus)])
        lh1, wh1 = hand(local, lt, f"{work}/phantom", one), hand(wide, wt, f"{work}/phantom", one)
        ingested(local, lt, lh1)
        ingested(wide, wt, wh1)
        lone = timed_registration(local, lt, lh1)[0]
        sone = timed_registration(wide, wt, wh1)[0]
        wide.stop()
        rows += [(f"one posture (19 bones): local, {cpus} threads", f"{lone:.2f} s"),
                 (f"one posture: one Slurm task of {cpus} CPUs (poll every 2 s)", f"{sone:.2f} s"),
                 ("overhead of one array task (submit to ingested)", f"{sone - lone:.2f} s")]

        # 3. Ingest rate: the tasks finish while no server runs; the next takes all in.
        hold = subprocess.run(["sbatch", "--parsable", f"--cpus-per-task={cpus}", "--output=/dev/null",
                               "--wrap", "sleep 600"], capture_output=True, text=True).stdout.strip()
        time.sleep(1)
        sh2 = hand(slurm, st, f"{work}/phantom", names)
        ingested(slurm, st, sh2)
        job = register(slurm, st, sh2)
        while "array job" not in slurm.request("GET", f"/v1/jobs/{job}", st)["progress"]["message"]:
            time.sleep(0.1)
        slurm.kill()
        subprocess.run(["scancel", hold])
        while subprocess.run(["squeue", "--noheader", f"--name=handkin-{job}"], capture_output=True,
                             text=True).stdout.strip():
            time.sleep(0.5)
        result_bytes = du(f"{shared}/handkin-{job}/results")
        input_bytes = du(shared) - result_bytes
        # The killed server's lease (2 s) ran out while the tasks ran: the new server claims the
        # job at once (its first idle poll), so its start is the re-attachment.
        started = time.time()
        slurm = Server(args.handkin, slurm_data, f"{work}/slurm.log", slurm_flags)
        j = wait(slurm, st, job)
        ingest_s = j["finished_at"] - started
        rows += [(f"ingest after re-attaching: {n} results", f"{ingest_s:.2f} s"),
                 ("ingest rate", f"{n / ingest_s:.0f} results/s"),
                 ("shared folder per posture: inputs (points)", f"{input_bytes / n / 1024:.0f} KiB"),
                 ("shared folder per posture: result (pose JSON)", f"{result_bytes / n / 1024:.0f} KiB")]
        slurm.stop()
        local.stop()
        # Registered since db_before: the first hand and the re-attached one, n postures each,
        # with their uploads' rows.
        per_posture_db = (os.path.getsize(f"{slurm_data}/handkin.db") - db_before) / (2 * n)
        # 4. On paper: 100 hands x 50 postures.
        tasks = 100 * 50
        rows += [("database growth per registered posture (19 poses, 1 task, its upload)",
                  f"{per_posture_db / 1024:.1f} KiB"),
                 ("100 hands x 50 postures: array tasks", f"{tasks}"),
                 ("  shared folder at most (all jobs at once; removed per job)",
                  f"{tasks * (input_bytes + result_bytes) / n / 2**30:.2f} GiB"),
                 ("  database rows (poses + executor tasks)", f"{tasks * 19} + {tasks}"),
                 ("  database growth", f"{tasks * per_posture_db / 2**20:.0f} MiB"),
                 ("  ingest of every result", f"{tasks / (n / ingest_s) / 60:.1f} min of server time")]
    finally:
        subprocess.run([f"{ROOT}/scripts/slurm-local.sh", "stop", cluster])
        shutil.rmtree(work, ignore_errors=True)
    for name, value in rows:
        print(f"{name:<70} {value:>14}")
    model = open("/proc/cpuinfo").read().split("model name")[1].split(":")[1].split("\n")[0].strip()
    print(f"machine: {os.cpu_count()} cores, {model}")


if __name__ == "__main__":
    main()
