"""verl's reward function for ChronoGraphBench, asking chronograph's RewardService. verl loads
this file by path, from any folder; it needs only the installed package (pip install ./python):

    custom_reward_function.path=/abs/path/to/examples/python/verl_reward.py
    custom_reward_function.name=compute_score          # the reward loop, reward_manager=naive
    custom_reward_function.name=compute_score_batch    # reward_manager=batch
    +custom_reward_function.reward_kwargs.benchmark=cgtest@1.0   # optional: or CHRONOGRAPH_BENCHMARK

Each row's `reward_model.ground_truth` is the item id (or `benchmark/item`,
`benchmark@version/item`). Configure with CHRONOGRAPH_GRPC, CHRONOGRAPH_TOKEN (a reward-only
token: `chronograph token create TEAM --scope reward`) and CHRONOGRAPH_BENCHMARK, or with
`reward_kwargs` (address, token, benchmark, timeout). Every item gets the same keys: `score`,
`answer`, `format`, `graph`, `parsed` and the nine components, 0.0 where one does not apply.
"""

from chronograph_client.verl import compute_score, compute_score_batch

__all__ = ["compute_score", "compute_score_batch"]
