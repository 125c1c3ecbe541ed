#!/usr/bin/env bash
# The cached leaderboard alone, before and after, three alternating 10 s runs of wrk (64
# connections) on boards of what 8 s of eval POSTs stored (some 60 rows); after benches/compare.sh REV build and one run of it
# (which writes the workload and the wrk script). docs/benchmarks.md § Side by side.
T=/work/main/target/compare; ROOT=/work/main; W=/tmp/cg-compare-workload
export CHRONOGRAPH__LOG__LEVEL=warn CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED=0 CHRONOGRAPH__QUOTAS__EVAL_PER_DAY=100000 CHRONOGRAPH__QUOTAS__EVAL_TOTAL=100000
for B in before after; do
  d=/tmp/lb-$B; rm -rf $d; mkdir -p $d
  export CHRONOGRAPH__DATABASE__PATH=$d/cg.db CHRONOGRAPH__MEDIA__ROOT=$d/media CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18190 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18191
  $T/$B/chronograph --config $ROOT/config.toml import $W/eval/bundle >/dev/null
  export TOKEN=$($T/$B/chronograph --config $ROOT/config.toml team create t 2>/dev/null)
  $T/$B/chronograph --config $ROOT/config.toml serve >/dev/null 2>&1 & P=$!
  until curl -sf 127.0.0.1:18190/readyz >/dev/null; do sleep 0.3; done
  wrk -t1 -c1 -d8s -s /tmp/cg-compare-post.lua http://127.0.0.1:18190/api/v1/benchmarks/workload/submissions >/dev/null
  kill $P; wait $P 2>/dev/null
done
for r in 1 2 3; do for B in before after; do
  d=/tmp/lb-$B
  export CHRONOGRAPH__DATABASE__PATH=$d/cg.db CHRONOGRAPH__MEDIA__ROOT=$d/media CHRONOGRAPH__SERVER__HTTP_ADDR=127.0.0.1:18190 CHRONOGRAPH__SERVER__GRPC_ADDR=127.0.0.1:18191
  $T/$B/chronograph --config $ROOT/config.toml serve >/dev/null 2>&1 & P=$!
  until curl -sf 127.0.0.1:18190/readyz >/dev/null; do sleep 0.3; done
  curl -sf -o /dev/null 127.0.0.1:18190/api/v1/benchmarks/workload/leaderboard
  echo "$B $r $(wrk -t2 -c64 -d10s --latency http://127.0.0.1:18190/api/v1/benchmarks/workload/leaderboard | grep -E 'Requests/sec|50%' | tr -s ' ' | tr '\n' ' ')"
  kill $P; wait $P 2>/dev/null
done; done
