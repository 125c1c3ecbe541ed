#!/usr/bin/env bash
# Side by side with an earlier build, in the same hour (docs/benchmarks.md § Side by side).
# Builds REV and the working tree into one target folder (target/compare, so the dependencies
# are built once), keeps each build's binaries in target/compare/{before,after}, then runs
# each measurement alternately, before, after, before, after, each server on its own
# database. The load tools are the working tree's, for both servers.
# Needs wrk (apt install wrk).
# Usage: benches/compare.sh REV build        # build both (REV in a worktree)
#        benches/compare.sh REV run [ROUNDS]  # rewards, submissions, leaderboard; ROUNDS=2
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REV=${1:?usage: benches/compare.sh REV build|run [ROUNDS]}
T=$ROOT/target/compare
BINS="--bin chronograph --example mixed_load --example reward_load --example workload"
build() { # source-dir name
  # Cargo names a workspace's units by their place in the workspace, not by the folder it is
  # in, so both trees share fingerprints here, and a tree whose files are older than the other
  # build's fingerprints is taken as built already: the second build silently keeps the first
  # one's binaries (it happened once, when the tree was edited before REV was built). Touching
  # the tree's sources makes cargo compile it.
  find "$1/src" "$1"/crates/*/src "$1/examples" "$1/benches" "$1/proto" -type f -exec touch {} +
  (cd "$1" && CARGO_TARGET_DIR=$T cargo build -q --release $BINS) || exit 1
  # And check it: each build's binary must be its own.
  if [ -n "$(git -C "$1" rev-parse HEAD 2>/dev/null)" ] && [ "$2" = after ] &&
     cmp -s "$T/release/chronograph" "$T/before/chronograph"; then
    echo "the two builds are the same binary: nothing was compiled for $1" >&2; exit 1
  fi
  mkdir -p "$T/$2"
  cp "$T/release/chronograph" "$T/$2/"
  for e in mixed_load reward_load workload; do cp "$T/release/examples/$e" "$T/$2/"; done
}
case ${2:?build or run} in
build)
  wt=/tmp/cg-compare-$REV
  [ -d "$wt" ] || git -C "$ROOT" worktree add -q --detach "$wt" "$REV"
  build "$wt" before
  build "$ROOT" after
  exit 0 ;;
run) ;;
*) echo "build or run" >&2; exit 2 ;;
esac
ROUNDS=${3:-2}
export CHRONOGRAPH__LOG__LEVEL=warn CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED=0 \
       CHRONOGRAPH__QUOTAS__EVAL_PER_DAY=100000 CHRONOGRAPH__QUOTAS__EVAL_TOTAL=100000
W=/tmp/cg-compare-workload
[ -d $W/rl ] || "$T/after/workload" $W/rl rl >/dev/null
[ -d $W/eval ] || "$T/after/workload" $W/eval >/dev/null
# The built-in defaults, which equal the shipped config.toml's (a test checks it): from /tmp,
# where no config.toml is found, so that a build that does not know a newer key runs too.
cd /tmp || exit 1
C() { "$T/$B/chronograph" "$@"; }
serve() { # dir [bundle]: a fresh database (the demo when no bundle), the server on :18190/:18191
  local d=$1; rm -rf "$d"; mkdir -p "$d"
  export CHRONOGRAPH__DATABASE__PATH=$d/cg.db CHRONOGRAPH__MEDIA__ROOT=$d/media \
         CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18190 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18191
  [ $# -gt 1 ] && C import "$2" >/dev/null
  TOKENS=""; for t in 1 2 3 4; do TOKENS="$TOKENS $(C team create load-$t)"; done
  # The binary itself in the background (not the function C, whose subshell a kill would
  # leave the server running under).
  "$T/$B/chronograph" serve >"$d/serve.out" 2>&1 &
  PID=$!
  until curl -sf 127.0.0.1:18190/readyz >/dev/null; do sleep 0.3; done
}
stop() { kill "$PID"; wait "$PID" 2>/dev/null; }
cat > /tmp/cg-compare-post.lua <<LUA
local f = io.open("$W/eval/submission.json", "rb")
wrk.method = "POST"
wrk.body = f:read("*a")
f:close()
wrk.headers["Content-Type"] = "application/json"
wrk.headers["Authorization"] = "Bearer " .. os.getenv("TOKEN")
LUA
for round in $(seq "$ROUNDS"); do
  for B in before after; do
    echo "== round $round: $B"
    serve /tmp/cg-compare-$B $W/rl/bundle
    R=$(C token create load-1 --scope reward)
    echo "-- rewards over gRPC, 64 x 1, 10 s"
    "$T/after/reward_load" http://127.0.0.1:18191 "$R" $W/rl/predictions.jsonl 64 1 10 | tail -4
    stop
    serve /tmp/cg-compare-$B
    echo "-- the rush on the demo, 200 clients, 20 s"
    "$T/after/mixed_load" http://127.0.0.1:18190 http://127.0.0.1:18191 200 20 $TOKENS | tail -12
    stop
    serve /tmp/cg-compare-$B $W/eval/bundle
    export TOKEN=$(echo $TOKENS | cut -d" " -f1)
    echo "-- POST a full eval submission (1,811 predictions, 5.4 MB), one client, 20 s"
    wrk -t1 -c1 -d20s --latency -s /tmp/cg-compare-post.lua http://127.0.0.1:18190/api/v1/benchmarks/workload/submissions | grep -E "50%|99%|Requests/sec|Non-2xx"
    echo "-- GET the leaderboard, 64 connections, 20 s"
    wrk -t2 -c64 -d20s --latency http://127.0.0.1:18190/api/v1/benchmarks/workload/leaderboard | grep -E "50%|99%|Requests/sec|Non-2xx"
    stop
  done
done
