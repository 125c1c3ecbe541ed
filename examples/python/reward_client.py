"""A trainer's reward client: scores one group of rollouts through RewardService.Score (with
chronograph_client.RewardClient: batching, retries, timeouts, the version pin) and prints each
reward with its components. Adapt `rollouts` to your trainer's batch.

    CHRONOGRAPH_GRPC=127.0.0.1:50051 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 reward_client.py BENCHMARK[@VERSION] rollouts.jsonl   # lines {"item": ..., "completion": ...}
"""

import json
import logging
import sys

from chronograph_client import RewardClient


def main():
    logging.basicConfig(level=logging.INFO, stream=sys.stderr)  # shows the version that scored the rewards
    if len(sys.argv) != 3:
        sys.exit("usage: reward_client.py BENCHMARK[@VERSION] ROLLOUTS.jsonl   "
                 "(lines {\"item\": ..., \"completion\": ...})")
    benchmark, path = sys.argv[1], sys.argv[2]
    rollouts = [json.loads(line) for line in open(path) if line.strip()]
    with RewardClient(benchmark=benchmark) as client:
        batch = client.score(rollouts)
    for r in batch:
        print(json.dumps({"item": r.item, "reward": r.reward, "answer": r.answer, "parsed": r.parsed,
                          "format": r.format, "graph": r.graph, "components": dict(r.components),
                          "version": batch.version, "fingerprint": batch.fingerprint}))


if __name__ == "__main__":
    main()
