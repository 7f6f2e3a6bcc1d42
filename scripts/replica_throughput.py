#!/usr/bin/env python3
# Throughput and claim latency of N `ridgeline serve` replicas on one
# PostgreSQL database (a fresh one per N, dropped after), for docs/operations.md.
#
#   cargo build && python3 scripts/replica_throughput.py [jobs] [replica counts...]
#   e.g. python3 scripts/replica_throughput.py 60 1 2 3
#
# Every replica runs one solver thread; all of them share this machine's
# cores, so more replicas add claimers, not CPU. Throughput: `jobs` paper-
# sized jobs (paper-s1, NQSMA, population 50, 200 iterations) submitted
# round robin at once, from the first submission to the last job's end.
# Claim latency: 20 jobs submitted one at a time, started_at − created_at
# of each (the stored timestamps, ms): to idle replicas (the one asked
# claims at once), then, with 2 or more, to a replica busy with a long job
# (another claims it when the NOTIFY of the submission wakes it, or at its
# next look at the queue, every 250 ms, if its listener is down).
# RIDGELINE_BIN picks the binary; RIDGELINE_BENCH_DATABASE_URL the server
# (default postgres://postgres@127.0.0.1:5432).
import http.client, json, os, socket, statistics, subprocess, sys, tempfile, time
from datetime import datetime

BIN = os.environ.get("RIDGELINE_BIN", "target/debug/ridgeline")
SERVER = os.environ.get("RIDGELINE_BENCH_DATABASE_URL", "postgres://postgres@127.0.0.1:5432")
JOB = {"scenario": "paper-s1", "algorithm": "nqsma", "population": 50, "iterations": 200}


def free_port():
    s = socket.socket(); s.bind(("127.0.0.1", 0)); port = s.getsockname()[1]; s.close(); return port


def request(port, method, path, body=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request(method, path, json.dumps(body) if body is not None else None,
              {"content-type": "application/json"})
    r = c.getresponse(); data = r.read(); c.close()
    return r.status, json.loads(data) if data else None


def stamp(text):
    return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def run(replicas, jobs):
    db = f"ridgeline_bench_{os.getpid()}_{replicas}"
    subprocess.run(["psql", f"{SERVER}/postgres", "-qc", f"CREATE DATABASE {db}"], check=True)
    logs = tempfile.mkdtemp()
    procs, ports = [], []
    try:
        for i in range(replicas):
            port = free_port(); ports.append(port)
            procs.append(subprocess.Popen(
                [BIN, "serve", "--store", "postgres", "--database-url", f"{SERVER}/{db}",
                 "--bind", f"127.0.0.1:{port}", "--solver-threads", "1", "--queue-length", "1000",
                 "--replica-id", f"r{i}", "--max-evaluations", "100000000"],
                stderr=open(f"{logs}/r{i}.log", "w")))
        for port in ports:
            for _ in range(200):
                try:
                    if request(port, "GET", "/livez")[0] == 200: break
                except OSError: time.sleep(0.05)
        def claim_latencies(to):
            out = []
            for i in range(20):
                status, job = request(to(i), "POST", "/v1/jobs", dict(JOB, seed=1000 + i))
                assert status == 202, (status, job)
                while True:
                    _, job = request(ports[-1], "GET", f"/v1/jobs/{job['id']}")
                    if job["status"] == "succeeded": break
                    time.sleep(0.01)
                out.append((stamp(job["started_at"]) - stamp(job["created_at"])) * 1e3)
            return sorted(out)
        # Claim latency on idle replicas: the one that took the request claims.
        latencies = claim_latencies(lambda i: ports[i % replicas])
        # Claimed by another: the replica asked is busy with a long job.
        remote = None
        if replicas > 1:
            _, long_job = request(ports[0], "POST", "/v1/jobs",
                                  dict(JOB, iterations=200000, seed=99))
            while request(ports[0], "GET", f"/v1/jobs/{long_job['id']}")[1]["status"] != "running":
                time.sleep(0.01)
            remote = claim_latencies(lambda i: ports[0])
            request(ports[0], "DELETE", f"/v1/jobs/{long_job['id']}")
            while request(ports[0], "GET", f"/v1/jobs/{long_job['id']}")[1]["status"] != "cancelled":
                time.sleep(0.01)
        # Throughput.
        start = time.perf_counter()
        ids = []
        for i in range(jobs):
            status, job = request(ports[i % replicas], "POST", "/v1/jobs", dict(JOB, seed=i))
            assert status == 202, (status, job)
            ids.append(job["id"])
        pending = set(ids)
        while pending:
            for id in list(pending):
                _, job = request(ports[0], "GET", f"/v1/jobs/{id}")
                if job["status"] == "succeeded": pending.discard(id)
                else: assert job["status"] in ("queued", "running"), job
            time.sleep(0.02)
        wall = time.perf_counter() - start
        for id in ids:
            _, job = request(ports[0], "GET", f"/v1/jobs/{id}")
            assert job["attempts"] == 1, job
        line = (f"{replicas} replica(s): {jobs} jobs in {wall:.2f} s = {jobs / wall:.1f} jobs/s; "
                f"claim latency median {statistics.median(latencies):.0f} ms, "
                f"max {latencies[-1]:.0f} ms (the replica asked)")
        if remote:
            line += (f"; median {statistics.median(remote):.0f} ms, max {remote[-1]:.0f} ms "
                     f"(another replica, the one asked busy)")
        print(line)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait()
        subprocess.run(["psql", f"{SERVER}/postgres", "-qc", f"DROP DATABASE IF EXISTS {db} WITH (FORCE)"])


if __name__ == "__main__":
    jobs = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    for n in [int(a) for a in sys.argv[2:]] or [1, 2, 3]:
        run(n, jobs)
