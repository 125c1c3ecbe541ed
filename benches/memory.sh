#!/bin/bash
# The server's resident memory with the demo benchmark and about 1,000 stored submissions,
# serving leaderboards and rewards (docs/benchmarks.md § Memory). Release build first:
#   cargo build --release --bin chronograph --example mixed_load
# Usage: benches/memory.sh [CHRONOGRAPH_BINARY] [fresh]
# (CHRONOGRAPH_BENCH_LOAD=PATH names the mixed_load binary, as in target/compare/after.)
# The first run (or `fresh`) fills /tmp/cg-memory with 20 s of the 200-client rush and keeps
# that database as base.db; every run then restores it, starts the server, reads its RSS at
# ready, drives it for 10 s with 20 mixed clients and reads its RSS (now and peak) again.
# With CHRONOGRAPH_BENCH_POSTGRES=postgres://USER@HOST:PORT the server runs on PostgreSQL
# instead: each run copies base.db into a new database cg_memory there (migrate-store).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${1:-$ROOT/target/release/chronograph}
LOAD=${CHRONOGRAPH_BENCH_LOAD:-$ROOT/target/release/examples/mixed_load}
BIN=$(realpath "$BIN"); LOAD=$(realpath "$LOAD")
# The built-in defaults (equal to the shipped config.toml's), from /tmp where no config.toml
# is found, so that an older build that does not know a newer key runs too.
cd /tmp
D=/tmp/cg-memory
export CHRONOGRAPH__DATABASE__PATH=$D/cg.db CHRONOGRAPH__MEDIA__ROOT=$D/media \
       CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18290 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18291 \
       CHRONOGRAPH__LOG__LEVEL=warn
serve() {
  "$BIN" serve > "$D/serve.log" 2>&1 &
  pid=$!
  until curl -sf 127.0.0.1:18290/readyz > /dev/null; do sleep 0.2; done
}
if [ "${2:-}" = fresh ] || [ ! -f $D/base.db ]; then
  rm -rf $D && mkdir -p $D
  for t in 1 2 3 4; do "$BIN" team create load-$t > $D/tok$t 2> /dev/null; done
  serve
  "$LOAD" http://127.0.0.1:18290 http://127.0.0.1:18291 200 20 $(cat $D/tok?) > $D/fill.txt
  kill $pid; wait $pid || true
  cp $D/cg.db $D/base.db
fi
cp $D/base.db $D/cg.db && rm -f $D/cg.db-wal $D/cg.db-shm
echo "stored submissions: $(sqlite3 $D/cg.db 'SELECT count(*) FROM submissions')"
if [ -n "${CHRONOGRAPH_BENCH_POSTGRES:-}" ]; then
  PG=$CHRONOGRAPH_BENCH_POSTGRES
  psql -q "$PG/postgres" -c "DROP DATABASE IF EXISTS cg_memory" -c "CREATE DATABASE cg_memory"
  "$BIN" migrate-store --from "sqlite://$D/cg.db" --to "$PG/cg_memory" > /dev/null
  export CHRONOGRAPH__DATABASE__URL=$PG/cg_memory
  echo "store: PostgreSQL ($PG/cg_memory)"
fi
serve
echo "at ready: $(grep VmRSS /proc/$pid/status)"
"$LOAD" http://127.0.0.1:18290 http://127.0.0.1:18291 20 10 $(cat $D/tok?) > $D/mix.txt
grep -E "VmRSS|VmHWM" /proc/$pid/status
kill $pid; wait $pid || true
grep -E "^\| (leaderboard|reward|submission) " $D/mix.txt
