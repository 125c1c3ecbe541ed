#!/usr/bin/env bash
# Rewards/s and the 200-client rush on both stores, with one and with two servers
# (docs/benchmarks.md § The two stores). Release build first:
#   cargo build --release --bin chronograph --example mixed_load --example reward_load --example workload
#   target/release/examples/workload /tmp/rlw rl
# Usage: CHRONOGRAPH_BENCH_POSTGRES=postgres://USER@HOST:PORT benches/stores.sh [rewards|rush]
# CHRONOGRAPH_BENCH_BIN=DIR runs another build: DIR holds chronograph, mixed_load and
# reward_load side by side (target/compare/before, as benches/compare.sh builds them). The
# servers run on the built-in defaults (from /tmp, where no config.toml is), which equal the
# shipped config.toml's, so that a build that does not know a newer key runs too.
# The PostgreSQL user must be able to create databases (ms_*, mr_*, dropped and made again),
# and psql connects to its own database (one named as the user) to do it.
# Two servers run on the same machine as one, each with half the clients: on one 2-core
# machine this measures what sharing costs, not what a second machine adds.
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
R=${CHRONOGRAPH_BENCH_BIN:-$ROOT/target/release}
L=$R/examples
[ -n "${CHRONOGRAPH_BENCH_BIN:-}" ] && L=$R
R=$(realpath "$R"); L=$(realpath "$L")
cd /tmp || exit 1
PG=${CHRONOGRAPH_BENCH_POSTGRES:?set CHRONOGRAPH_BENCH_POSTGRES=postgres://USER@HOST:PORT}
PGHOSTPORT=${PG#postgres://}; PGUSERNAME=${PGHOSTPORT%@*}; PGHOSTPORT=${PGHOSTPORT#*@}
PGH=${PGHOSTPORT%:*}; PGP=${PGHOSTPORT#*:}
out=${CHRONOGRAPH_BENCH_OUT:-/tmp/stores.log}
: > $out
common() {
  export CHRONOGRAPH__LOG__LEVEL=warn CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED=0
}
serve() { # dir url http grpc
  CHRONOGRAPH__DATABASE__PATH=$1/cg.db CHRONOGRAPH__DATABASE__URL=$2 CHRONOGRAPH__MEDIA__ROOT=$1/media \
  CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:$3 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:$4 \
  $R/chronograph serve > $1/serve-$3.out 2> $1/serve-$3.err &
  echo $!
}
cli() { # dir url args...
  local d=$1 u=$2; shift 2
  CHRONOGRAPH__DATABASE__PATH=$d/cg.db CHRONOGRAPH__DATABASE__URL=$u CHRONOGRAPH__MEDIA__ROOT=$d/media \
  $R/chronograph "$@"
}
ready() { until curl -sf 127.0.0.1:$1/readyz >/dev/null; do sleep 0.5; done; }
common
rush() { # name url nservers
  local name=$1 url=$2 n=$3 d=/tmp/ms-$1
  rm -rf $d; mkdir -p $d
  if [[ $url == postgres* ]]; then
    db=ms_$name; psql -q -h $PGH -p $PGP -U $PGUSERNAME -c "DROP DATABASE IF EXISTS $db" -c "CREATE DATABASE $db"; url=$PG/$db
  fi
  p1=$(serve $d "$url" 18190 18191); ready 18190
  for t in 1 2 3 4; do cli $d "$url" team create load-$t > $d/tok$t 2>/dev/null; done
  toks="$(cat $d/tok1) $(cat $d/tok2) $(cat $d/tok3) $(cat $d/tok4)"
  pids=$p1
  if [ $n = 2 ]; then p2=$(serve $d "$url" 18290 18291); ready 18290; pids="$p1 $p2"; fi
  echo "== rush $name ($n servers)" >> $out
  if [ $n = 1 ]; then
    $L/mixed_load http://127.0.0.1:18190 http://127.0.0.1:18191 200 20 $toks >> $out 2>&1
  else
    $L/mixed_load http://127.0.0.1:18190 http://127.0.0.1:18191 100 20 $toks > $d/a.log 2>&1 &
    a=$!
    $L/mixed_load http://127.0.0.1:18290 http://127.0.0.1:18291 100 20 $toks > $d/b.log 2>&1
    wait $a; cat $d/a.log $d/b.log >> $out
  fi
  kill $pids; wait $pids 2>/dev/null
}
rewards() { # name url nservers
  local name=$1 url=$2 n=$3 d=/tmp/mr-$1
  rm -rf $d; mkdir -p $d
  if [[ $url == postgres* ]]; then
    db=mr_$name; psql -q -h $PGH -p $PGP -U $PGUSERNAME -c "DROP DATABASE IF EXISTS $db" -c "CREATE DATABASE $db"; url=$PG/$db
  fi
  export CHRONOGRAPH__DEMO__LOAD=false
  cli $d "$url" import /tmp/rlw/bundle > /dev/null 2>&1
  cli $d "$url" team create rl > /dev/null 2>&1
  tok=$(cli $d "$url" token create rl --scope reward 2>/dev/null)
  p1=$(serve $d "$url" 18390 18391); ready 18390; pids=$p1
  if [ $n = 2 ]; then p2=$(serve $d "$url" 18490 18491); ready 18490; pids="$p1 $p2"; fi
  for spec in "64 1 10" "512 2 10 stream"; do
    echo "== rewards $name ($n servers) $spec" >> $out
    if [ $n = 1 ]; then
      $L/reward_load http://127.0.0.1:18391 $tok /tmp/rlw/predictions.jsonl $spec >> $out 2>&1
    else
      $L/reward_load http://127.0.0.1:18391 $tok /tmp/rlw/predictions.jsonl $spec > $d/a.log 2>&1 &
      a=$!
      $L/reward_load http://127.0.0.1:18491 $tok /tmp/rlw/predictions.jsonl $spec > $d/b.log 2>&1
      wait $a; cat $d/a.log $d/b.log >> $out
    fi
  done
  unset CHRONOGRAPH__DEMO__LOAD
  kill $pids; wait $pids 2>/dev/null
}
if [ "${1:-all}" != rush ]; then
rewards sqlite "" 1
rewards pg1 postgres 1
rewards pg2 postgres 2
fi
if [ "${1:-all}" != rewards ]; then
rush sqlite "" 1
rush pg1 postgres 1
rush pg2 postgres 2
fi
echo DONE >> $out
cat $out
