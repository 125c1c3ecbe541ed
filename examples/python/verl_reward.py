"""A reward function for verl (`custom_reward_function.path=verl_reward.py`,
`custom_reward_function.name=compute_score`) that asks chronograph's RewardService.

The dataset's `ground_truth` is the item id (or `benchmark/item`); `data_source` names the
benchmark when the id carries none. Configure with CHRONOGRAPH_GRPC and CHRONOGRAPH_TOKEN.
"""

import os

from chronograph_grpc import channel, metadata, reward_pb2, reward_pb2_grpc

_STUB = None


def _stub():
    global _STUB
    if _STUB is None:
        _STUB = reward_pb2_grpc.RewardServiceStub(channel())
    return _STUB


def compute_score(data_source, solution_str, ground_truth, extra_info=None):
    """The chronograph-v1 reward of one completion, with its components for verl's logs."""
    benchmark, _, item = str(ground_truth).rpartition("/")
    benchmark = benchmark or os.environ.get("CHRONOGRAPH_BENCHMARK") or data_source
    request = reward_pb2.ScoreRequest(benchmark=benchmark, rollouts=[reward_pb2.Rollout(item=item, completion=solution_str)])
    reward = _stub().Score(request, metadata=metadata()).rewards[0]
    scores = {"score": reward.reward, "answer": reward.answer, "parsed": float(reward.parsed)}
    scores.update(dict(reward.components))
    return scores
