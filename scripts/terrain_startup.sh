#!/usr/bin/env bash
# Start-up time and RSS over a SQLite store of many large terrains, for the
# docs/operations.md: terrains are uploaded through the API, the
# service is stopped (SIGTERM) and started again, and the second start is
# timed until /livez answers; RSS and the decoded-terrain counter are read
# then, and again after one terrain's heights are asked for.
#
#   cargo build --release && scripts/terrain_startup.sh [terrains] [cells-per-side]
#
# Defaults: 100 terrains of 2000 × 2000 = 4 M cells (16 MB of heights each,
# a 1.6 GB database in a temp directory, removed at the end). Needs curl
# and python3.
set -euo pipefail
cd "$(dirname "$0")/.."
terrains=${1:-100}
side=${2:-2000}
bin=${BIN:-target/release/ridgeline}
dir=$(mktemp -d)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
base=http://127.0.0.1:$port
flags=(--bind "127.0.0.1:$port" --database "$dir/r.db" --solver-threads 2
       --max-terrains "$terrains" --max-terrain-bytes $((terrains * side * side * 4)))
server=
trap 'kill $server 2>/dev/null || true; rm -rf "$dir"' EXIT

up() {
  "$bin" serve "${flags[@]}" >>"$dir/server.log" 2>&1 &
  server=$!
  for _ in $(seq 1 6000); do curl -sf "$base/livez" >/dev/null && return; sleep 0.01; done
  echo "the service did not come up" >&2; exit 1
}
down() { kill -TERM "$server"; wait "$server" || true; }
rss_mib() { awk '/^VmRSS/ { printf "%.1f", $2 / 1024 }' "/proc/$server/status"; }
decoded() { curl -sf "$base/metrics" | awk '$1 == "ridgeline_terrains_decoded_total" { print $2 }'; }

up
width=$((side - 1))
for i in $(seq 1 "$terrains"); do
  curl -sf -o /dev/null "$base/v1/terrains" -H 'Content-Type: application/json' \
    -d "{\"synthetic\": {\"width\": $width, \"height\": $width, \"cell_size\": 1, \"peaks\": 8, \"max_height\": 300, \"seed\": $i}}"
done
echo "uploaded: $terrains terrains of $side x $side cells, RSS $(rss_mib) MiB, database $(du -m "$dir/r.db" | cut -f1) MB"
down

start=$(date +%s.%N)
up
ready=$(date +%s.%N)
echo "restart: /livez after $(python3 -c "print(f'{$ready - $start:.2f}')") s, RSS $(rss_mib) MiB, terrains decoded $(decoded)"
curl -sf -o /dev/null "$base/v1/terrains?limit=100"
echo "after listing them: RSS $(rss_mib) MiB, terrains decoded $(decoded)"
curl -sf -o /dev/null "$base/v1/terrains/terrain-3/elevation?points=10,10"
echo "after one elevation request: RSS $(rss_mib) MiB, terrains decoded $(decoded)"
down
