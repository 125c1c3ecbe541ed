#!/usr/bin/env bash
# Database growth per full eval submission (1,811 predictions with traces, 5.4 MB of JSON) on
# SQLite and, with CHRONOGRAPH_BENCH_POSTGRES set, on PostgreSQL (docs/benchmarks.md § Issue 16
# in one table). Release build and the workload first:
#   cargo build --release --bin chronograph --example workload
#   target/release/examples/workload /tmp/workload
# Usage: [CHRONOGRAPH_BENCH_POSTGRES=postgres://USER@HOST:PORT] benches/growth.sh [N]
# Imports the workload into a new store, POSTs its submission.json N times (10 by default) and
# prints the store's size before and after: SQLite's page_count × page_size, PostgreSQL's
# pg_database_size and the submissions tables with their indexes and TOAST.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=$ROOT/target/release/chronograph
N=${1:-10}
W=/tmp/workload
[ -f $W/submission.json ] || { echo "run target/release/examples/workload $W first" >&2; exit 1; }
export CHRONOGRAPH__LOG__LEVEL=warn CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED=0 \
       CHRONOGRAPH__QUOTAS__EVAL_PER_DAY=100000 CHRONOGRAPH__QUOTAS__EVAL_TOTAL=100000 \
       CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18390 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18391
run() { # name url
  local d=/tmp/cg-growth-$1
  rm -rf "$d" && mkdir -p "$d"
  export CHRONOGRAPH__DATABASE__PATH=$d/cg.db CHRONOGRAPH__MEDIA__ROOT=$d/media CHRONOGRAPH__DATABASE__URL=$2
  size() {
    if [ -n "$CHRONOGRAPH__DATABASE__URL" ]; then
      psql -At "$CHRONOGRAPH__DATABASE__URL" -c "SELECT pg_database_size(current_database()),
        pg_total_relation_size('submissions') + pg_total_relation_size('submission_data')"
    else
      echo "$(( $(sqlite3 "$d/cg.db" 'PRAGMA page_count') * $(sqlite3 "$d/cg.db" 'PRAGMA page_size') ))"
    fi
  }
  "$BIN" --config "$ROOT/config.toml" import $W/bundle > /dev/null
  local token
  token=$("$BIN" --config "$ROOT/config.toml" team create growth 2> /dev/null)
  "$BIN" --config "$ROOT/config.toml" serve > "$d/serve.log" 2>&1 &
  local pid=$!
  until curl -sf 127.0.0.1:18390/readyz > /dev/null; do sleep 0.2; done
  local before after
  before=$(size)
  for _ in $(seq "$N"); do
    curl -sf -o /dev/null -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
      --data-binary @$W/submission.json http://127.0.0.1:18390/api/v1/benchmarks/workload/submissions
  done
  [ -z "$CHRONOGRAPH__DATABASE__URL" ] && sqlite3 "$d/cg.db" 'PRAGMA wal_checkpoint(TRUNCATE)' > /dev/null
  after=$(size)
  kill $pid; wait $pid || true
  echo "$1: $N eval submissions; size before: $before; after: $after (bytes)"
}
run sqlite ""
if [ -n "${CHRONOGRAPH_BENCH_POSTGRES:-}" ]; then
  PG=$CHRONOGRAPH_BENCH_POSTGRES
  psql -q "$PG/postgres" -c "DROP DATABASE IF EXISTS cg_growth" -c "CREATE DATABASE cg_growth"
  run postgres "$PG/cg_growth"
fi
