#!/usr/bin/env python3
"""Records the OpenAPI response examples (src/api/examples.json) from a
live server: `scripts/record-examples.py http://127.0.0.1:PORT >
src/api/examples.json` against a fresh
`ridgeline serve --solver-threads 1 --queue-length 2`. Long arrays are cut to a few items."""
import json
import os
import sys
import time
import urllib.error
import urllib.request

base = sys.argv[1].rstrip("/")


def call(method, path, body=None, content_type="application/json"):
    data = None
    if body is not None:
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", content_type)
    try:
        with urllib.request.urlopen(req) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def short(value, depth=0):
    """Cuts arrays of more than 4 items to 3 so examples stay readable;
    paths (lists of [x, y, z]) are kept whole."""
    if isinstance(value, list):
        is_path = all(isinstance(v, list) for v in value)
        keep = value if len(value) <= 4 or is_path else value[:3]
        return [short(v, depth + 1) for v in keep]
    if isinstance(value, dict):
        return {k: short(v, depth + 1) for k, v in value.items()}
    return value


responses, problems = {}, {}


def record(key, method, path, body=None, content_type="application/json", problem=False):
    status, raw = call(method, path, body, content_type)
    value = json.loads(raw) if raw else None
    full = f"{key} {status}"
    if problem:
        problems.setdefault(str(status), value)
    if value is not None:
        responses[full] = short(value)
    return status, value


def wait(path):
    while True:
        _, v = call("GET", path)
        v = json.loads(v)
        if v["status"] in ("succeeded", "failed", "cancelled"):
            return
        time.sleep(0.2)


job = {"scenario": "paper-s1", "algorithm": {"name": "nqsma"}, "population": 30, "iterations": 40, "seed": 7, "label": "survey leg 3"}
_, created = record("POST /v1/jobs", "POST", "/v1/jobs", job)
jid = created["id"]
wait(f"/v1/jobs/{jid}")
record("GET /v1/jobs/{id}", "GET", f"/v1/jobs/{jid}")
record("GET /v1/jobs/{id}/path", "GET", f"/v1/jobs/{jid}/path")
record("GET /v1/jobs/{id}/convergence", "GET", f"/v1/jobs/{jid}/convergence")
record("GET /v1/jobs", "GET", "/v1/jobs?limit=1")
long = dict(job, population=200, iterations=9000, seed=8)
_, running = call("POST", "/v1/jobs", long)
rid = json.loads(running)["id"]
time.sleep(0.5)
record("DELETE /v1/jobs/{id}", "DELETE", f"/v1/jobs/{rid}")
wait(f"/v1/jobs/{rid}")
# The events of a job followed from its start (the stream ends with its
# final status): the first status, the first progress, the final status.
_, raw = call("POST", "/v1/jobs", dict(job, seed=9))
_, raw = call("GET", f"/v1/jobs/{json.loads(raw)['id']}/events")
events = [block for block in raw.decode().strip().split("\n\n") if block]
progress = [e for e in events if e.startswith("event: progress")]
responses["GET /v1/jobs/{id}/events 200"] = "\n\n".join(events[:1] + progress[:1] + events[-1:]) + "\n\n"

study = {"scenario": "paper-s1", "algorithms": ["nqsma", "gwo"], "runs": 3, "population": 20, "iterations": 20, "seed": 1, "reference": "nqsma"}
_, s = record("POST /v1/studies", "POST", "/v1/studies", study)
wait(f"/v1/studies/{s['id']}")
record("GET /v1/studies/{id}", "GET", f"/v1/studies/{s['id']}")
record("GET /v1/studies", "GET", "/v1/studies?limit=1")
# The events of a study followed from its submission: its first status,
# its first progress, its last progress and its final status.
_, raw = call("POST", "/v1/studies", dict(study, iterations=400, seed=4))
_, raw = call("GET", f"/v1/studies/{json.loads(raw)['id']}/events")
events = [block for block in raw.decode().strip().split("\n\n") if block]
progress = [e for e in events if e.startswith("event: progress")]
responses["GET /v1/studies/{id}/events 200"] = "\n\n".join(events[:1] + progress[:1] + progress[-1:] + events[-1:]) + "\n\n"
long_study = dict(study, algorithms=["gwo"], reference="gwo", runs=1, population=200, iterations=9000, seed=2)
_, running_study = call("POST", "/v1/studies", long_study)
lsid = json.loads(running_study)["id"]
time.sleep(0.5)
record("DELETE /v1/studies/{id}", "DELETE", f"/v1/studies/{lsid}")
wait(f"/v1/studies/{lsid}")

hills = {"name": "hills-7", "synthetic": {"width": 1000, "height": 1000, "cell_size": 10, "peaks": 8, "max_height": 300, "seed": 7}}
_, t = record("POST /v1/terrains", "POST", "/v1/terrains", hills)
record("GET /v1/terrains/{id}", "GET", f"/v1/terrains/{t['id']}")
record("GET /v1/terrains", "GET", "/v1/terrains?limit=1")
record("GET /v1/terrains/{id}/elevation", "GET", f"/v1/terrains/{t['id']}/elevation?points=100,500;250,250")

# The path's file formats, each its own example: a job on the
# geo-referenced Christmas Island DEM (../shared/data), one waypoint so
# the files stay short.
here = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(here, "..", "..", "shared", "data", "ChrismasTerrain.tif"), "rb") as f:
    _, raw = call("POST", "/v1/terrains?name=christmas", f.read(), "image/tiff")
with open(os.path.join(here, "..", "examples", "christmas-lonlat.job.json")) as f:
    geo_job = json.loads(f.read().replace("TERRAIN_ID", json.loads(raw)["id"]))
geo_job["scenario"]["waypoints"] = 1
_, raw = call("POST", "/v1/jobs", geo_job)
gid = json.loads(raw)["id"]
wait(f"/v1/jobs/{gid}")
for name, media_type in [("geojson", "application/geo+json"), ("kml", "application/vnd.google-earth.kml+xml"), ("csv", "text/csv")]:
    _, raw = call("GET", f"/v1/jobs/{gid}/path?format={name}")
    text = raw.decode()
    responses[f"GET /v1/jobs/{{id}}/path 200 {media_type}"] = json.loads(text) if name == "geojson" else text
record("POST /v1/evaluations", "POST", "/v1/evaluations", {"scenario": "paper-s1", "path": [[100, 500, 100], [300, 520, 220], [500, 100, 300]]})
record("GET /v1/algorithms", "GET", "/v1/algorithms")
record("GET /v1/scenarios", "GET", "/v1/scenarios")
record("GET /livez", "GET", "/livez")
_, ready = record("GET /readyz", "GET", "/readyz")
# Not reproducible on demand: what /readyz says when the pool is gone.
responses["GET /readyz 503"] = dict(ready, status="unavailable")

# Problems, one of each status.
record("GET /v1/jobs/{id}", "GET", "/v1/jobs/job-0193d5e2-0000-7000-8000-000000000999", problem=True)
record("POST /v1/jobs", "POST", "/v1/jobs", b'{"scenario": "paper-s1",', problem=True)
record("POST /v1/jobs", "POST", "/v1/jobs", {"scenario": "paper-s1", "population": 100000, "iterations": 100000}, problem=True)
record("POST /v1/jobs", "POST", "/v1/jobs", b"scenario=paper-s1", "application/x-www-form-urlencoded", problem=True)
record("DELETE /v1/terrains/{id}", "DELETE", "/v1/terrains/builtin:paper", problem=True)
record("GET /v1/jobs/{id}/path", "GET", f"/v1/jobs/{rid}/path")
record("POST /v1/terrains", "POST", "/v1/terrains", {"synthetic": {"width": 1e6, "height": 1e6, "cell_size": 1, "peaks": 1, "max_height": 1, "seed": 1}}, problem=True)
# A full queue (run the server with --solver-threads 1 --queue-length 2).
flood = []
for i in range(5):
    status, raw = call("POST", "/v1/jobs", dict(long, seed=100 + i))
    if status == 503:
        problems.setdefault("503", json.loads(raw))
    else:
        flood.append(json.loads(raw)["id"])
for fid in flood:
    call("DELETE", f"/v1/jobs/{fid}")
# What a server with API keys answers without one (src/api/auth.rs).
problems.setdefault("401", {"type": "urn:ridgeline:problem:unauthorized", "title": "Unauthorized", "status": 401,
                            "detail": "this route needs an API key: send `Authorization: Bearer <key>`"})
problems.setdefault("500", {"type": "urn:ridgeline:problem:internal", "title": "Internal server error", "status": 500,
                            "detail": "the request could not be handled"})
# The problem examples per status are the generic ones; keep per-operation
# success examples only.
responses = {k: v for k, v in responses.items() if int(k.split(" ")[2]) < 400 or k.startswith("GET /readyz")}
json.dump({"responses": responses, "problems": problems}, sys.stdout, indent=1, ensure_ascii=False)
print()
