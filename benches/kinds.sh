#!/usr/bin/env bash
# CPU per request, by kind (docs/benchmarks.md § CPU per request): each kind alone against a
# fresh server, the server's process CPU time (utime + stime of /proc/PID/stat) over the run
# divided by the requests answered. Builds alternate, kind by kind, so both see the same hour.
# Kinds: item, items page of 50, cached leaderboard (wrk, 16 connections), reward of 16
# rollouts (reward_load, 4 concurrent), sft submission of 50 predictions and a full eval
# submission of 1,811 (5.4 MB) (wrk POST, one connection).
# Needs wrk, and the workloads of benches/compare.sh in /tmp/cg-compare-workload.
# Usage: [KINDS="item page leaderboard reward sft eval"] benches/kinds.sh SECONDS NAME=BINARY_DIR [NAME=BINARY_DIR...]
#   (a BINARY_DIR holds chronograph and reward_load, as target/compare/{before,after})
set -u
# Binary folders as absolute paths, then the built-in defaults (config.toml may hold keys an
# older build does not know): run where there is no config.toml.
ARGS=()
for pair in "${@:2}"; do ARGS+=("${pair%%=*}=$(realpath "${pair#*=}")"); done
cd /tmp || exit 1
SECS=${1:?usage: benches/kinds.sh SECONDS NAME=DIR...}
set -- "${ARGS[@]}"
W=/tmp/cg-compare-workload
TICK=$(getconf CLK_TCK)
export CHRONOGRAPH__LOG__LEVEL=warn CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED=0 \
       CHRONOGRAPH__QUOTAS__EVAL_PER_DAY=1000000 CHRONOGRAPH__QUOTAS__EVAL_TOTAL=1000000 \
       CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18390 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18391
H=http://127.0.0.1:18390
for split in rl eval sft; do
  [ -d $W/$split ] || "${1#*=}/workload" $W/$split $split >/dev/null
done
python3 - "$W" <<'PY'
import json, sys
w = sys.argv[1]
rows = [json.loads(l) for l in open(f"{w}/sft/predictions.jsonl")][:50]
json.dump({"split": "sft", "model": {"name": "kinds"}, "public": False, "predictions": rows},
          open(f"{w}/sft50.json", "w"))
PY
cpu() { awk '{print $14 + $15}' /proc/$PID/stat; }
serve() { # dir bin [bundle]
  rm -rf "$1"; mkdir -p "$1"
  export CHRONOGRAPH__DATABASE__PATH=$1/cg.db CHRONOGRAPH__MEDIA__ROOT=$1/media
  [ $# -gt 2 ] && "$2/chronograph" import "$3" >/dev/null 2>&1
  TOKEN=$("$2/chronograph" team create kinds 2>/dev/null)
  "$2/chronograph" serve >"$1/serve.out" 2>&1 &
  PID=$!
  until curl -sf $H/readyz >/dev/null; do sleep 0.3; done
}
stop() { kill "$PID"; wait "$PID" 2>/dev/null; }
post_lua() { # body file -> lua script
  cat > /tmp/cg-kinds-post.lua <<LUA
local f = io.open("$1", "rb")
wrk.method = "POST"
wrk.body = f:read("*a")
f:close()
wrk.headers["Content-Type"] = "application/json"
wrk.headers["Authorization"] = "Bearer $TOKEN"
LUA
}
# measure NAME KIND COMMAND...: runs COMMAND (its output holds the request count), prints a row.
measure() {
  local name=$1 kind=$2; shift 2
  local before; before=$(cpu)
  local out; out=$("$@" 2>&1)
  local after; after=$(cpu)
  local n
  n=$(echo "$out" | grep -oE '^ *[0-9]+ requests in' | grep -oE '[0-9]+' | head -1)
  [ -n "$n" ] || n=$(echo "$out" | grep -oE '[0-9]+ calls' | grep -oE '[0-9]+' | head -1)
  local non2xx; non2xx=$(echo "$out" | grep -oE 'Non-2xx or 3xx responses: [0-9]+' | grep -oE '[0-9]+$')
  awk -v k="$kind" -v b="$name" -v n="$n" -v c=$((after - before)) -v t="$TICK" -v e="${non2xx:-0}" \
    'BEGIN { printf "| %s | %s | %d | %.0f ms | **%.3f ms** | %d |\n", k, b, n, c * 1000 / t, c * 1000 / t / n, e }'
}
echo "| kind | build | requests | server CPU | CPU per request | non-2xx |"
echo "|---|---|---|---|---|---|"
for kind in ${KINDS:-item page leaderboard reward sft eval}; do
  for pair in "$@"; do
    name=${pair%%=*} bin=${pair#*=}
    d=/tmp/cg-kinds-$name
    case $kind in
    item|page|leaderboard)
      serve $d "$bin"
      B=$(curl -s $H/api/v1/benchmarks | python3 -c "import json,sys; print(json.load(sys.stdin)['benchmarks'][0]['id'])")
      ID=$(curl -s "$H/api/v1/benchmarks/$B/items?split=eval&limit=1" | python3 -c "import json,sys; print(json.load(sys.stdin)['items'][0]['id'])")
      case $kind in
      item) url=$H/api/v1/benchmarks/$B/items/$ID; label="item" ;;
      page) url="$H/api/v1/benchmarks/$B/items?split=eval&limit=50"; label="items page of 50" ;;
      leaderboard) url=$H/api/v1/benchmarks/$B/leaderboard; label="leaderboard (cached)" ;;
      esac
      curl -sf "$url" >/dev/null
      measure "$name" "$label" wrk -t1 -c16 -d${SECS}s "$url"
      stop ;;
    reward)
      serve $d "$bin" $W/rl/bundle
      R=$("$bin/chronograph" token create kinds --scope reward 2>/dev/null)
      measure "$name" "reward of 16 rollouts" "$bin/reward_load" http://127.0.0.1:18391 "$R" $W/rl/predictions.jsonl 16 4 "$SECS"
      stop ;;
    sft)
      serve $d "$bin" $W/sft/bundle
      post_lua $W/sft50.json
      measure "$name" "sft submission of 50" wrk -t1 -c1 -d${SECS}s -s /tmp/cg-kinds-post.lua $H/api/v1/benchmarks/workload/submissions
      stop ;;
    eval)
      serve $d "$bin" $W/eval/bundle
      post_lua $W/eval/submission.json
      measure "$name" "eval submission of 1,811" wrk -t1 -c1 -d${SECS}s -s /tmp/cg-kinds-post.lua $H/api/v1/benchmarks/workload/submissions
      stop ;;
    esac
  done
done
