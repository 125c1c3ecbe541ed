"""A trainer's reward client: scores one group of rollouts through RewardService.Score and
prints each reward with its components. Adapt `rollouts` to your trainer's batch.

    CHRONOGRAPH_GRPC=127.0.0.1:50051 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 reward_client.py BENCHMARK rollouts.jsonl     # lines {"item": ..., "completion": ...}
"""

import json
import sys

from chronograph_grpc import channel, metadata, reward_pb2, reward_pb2_grpc


def score(benchmark, rollouts, weights=None, coord_mode="norm01"):
    """Rewards for `(item, completion)` pairs, in order."""
    stub = reward_pb2_grpc.RewardServiceStub(channel())
    request = reward_pb2.ScoreRequest(
        benchmark=benchmark,
        rollouts=[reward_pb2.Rollout(item=i, completion=c) for i, c in rollouts],
        coord_mode=coord_mode,
    )
    if weights is not None:
        request.weights.CopyFrom(reward_pb2.RewardWeights(**weights))
    return stub.Score(request, metadata=metadata()).rewards


def main():
    benchmark, path = sys.argv[1], sys.argv[2]
    rollouts = [(r["item"], r["completion"]) for r in map(json.loads, open(path)) if r]
    for r in score(benchmark, rollouts):
        print(json.dumps({"item": r.item, "reward": r.reward, "answer": r.answer, "parsed": r.parsed,
                          "format": r.format if r.HasField("format") else None,
                          "graph": r.graph if r.HasField("graph") else None,
                          "components": dict(r.components)}))


if __name__ == "__main__":
    main()
