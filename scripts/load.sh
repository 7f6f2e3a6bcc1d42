#!/usr/bin/env bash
# Load figures for docs/development.md: status reads per second (wrk) on an idle and
# on a saturated solver pool, and paper-sized jobs per second.
#
#   cargo build --release && scripts/load.sh [jobs] [seconds]
#
# Needs wrk (Debian: apt-get install wrk) and curl. Starts its own server
# on a free loopback port with the in-memory store and the default solver
# threads (one per core).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${1:-40}
seconds=${2:-10}
bin=target/release/ridgeline
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
base=http://127.0.0.1:$port
store_flag=()
if "$bin" serve --help | grep -q -- '--store'; then store_flag=(--store memory); fi
"$bin" serve --bind "127.0.0.1:$port" --queue-length 1000 "${store_flag[@]}" >target/load-server.log 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do curl -sf "$base/livez" >/dev/null && break; sleep 0.1; done

# A paper-sized job: paper-s1, NQSMA, population 50, 200 iterations.
job='{"scenario": "paper-s1", "algorithm": "nqsma", "population": 50, "iterations": 200, "seed": 1}'
submit() { curl -sf -H 'Content-Type: application/json' -d "$job" "$base/v1/jobs" >/dev/null; }
# Jobs with status $1, over every page of the listing.
count() {
  python3 - "$base" "$1" <<'PY'
import json, sys, urllib.request
base, status, cursor, n = sys.argv[1], sys.argv[2], None, 0
while True:
    url = f"{base}/v1/jobs?status={status}&limit=100" + (f"&cursor={cursor}" if cursor else "")
    page = json.load(urllib.request.urlopen(url))
    n += len(page["items"])
    cursor = page.get("next_cursor")
    if not cursor or not page["items"]:
        break
print(n)
PY
}

submit
until [ "$(count succeeded)" = 1 ]; do sleep 0.2; done
echo "== status reads, idle pool: wrk -t2 -c16 -d${seconds}s $base/v1/jobs/job-1"
wrk -t2 -c16 -d"${seconds}s" "$base/v1/jobs/job-1" | grep -E 'Requests/sec|Latency|requests in'

echo "== $jobs paper-sized jobs (paper-s1, nqsma, population 50, 200 iterations)"
start=$(date +%s.%N)
for _ in $(seq 1 "$jobs"); do submit; done
echo "== status reads while they run: wrk -t2 -c16 -d${seconds}s $base/v1/jobs/job-1"
wrk -t2 -c16 -d"${seconds}s" "$base/v1/jobs/job-1" | grep -E 'Requests/sec|Latency|requests in'
until [ "$(count succeeded)" = "$((jobs + 1))" ]; do sleep 0.2; done
end=$(date +%s.%N)
python3 -c "import sys; n=$jobs; t=$end-$start; print(f'{n} jobs in {t:.1f} s: {n/t:.2f} jobs/s')"
