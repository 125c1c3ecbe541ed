"""verl's reward function for ChronoGraphBench, asking chronograph's RewardService. verl 0.9.1
loads this file by path, from any folder; it needs only the installed package (pip install
./python) on every node that computes rewards. The overrides of `python3 -m verl.trainer.main_ppo`
(docs/grpc.md § verl; verl 0.9.1 reads them under `reward.`, not at the top level):

    reward.custom_reward_function.path=$PWD/examples/python/verl_reward.py
    reward.custom_reward_function.name=compute_score
    +reward.custom_reward_function.reward_kwargs.benchmark=chronograph-demo@1.0

and, for one RewardService request per group of rollouts instead of one per rollout, verl's
reward loop with chronograph's manager:

    reward.reward_manager.source=importlib
    reward.reward_manager.name=ChronographRewardManager
    reward.reward_manager.module.path=$PWD/examples/python/verl_reward.py

Each row's `reward_model.ground_truth` is the item id (or `benchmark/item`,
`benchmark@version/item`). Configure with CHRONOGRAPH_GRPC, CHRONOGRAPH_TOKEN (a reward-only
token: `chronograph token create TEAM --scope reward`) and CHRONOGRAPH_BENCHMARK, or with
`reward_kwargs` (address, token, benchmark, timeout). Every item gets the same keys: `score`,
`answer`, `format`, `graph`, `parsed` and the nine components, 0.0 where one does not apply.
"""

from chronograph_client.verl import compute_score, compute_score_batch

__all__ = ["compute_score", "compute_score_batch", "ChronographRewardManager"]


def __getattr__(name):
    # The manager imports verl (and torch): only verl's reward workers ask for it.
    if name == "ChronographRewardManager":
        from chronograph_client.verl_manager import ChronographRewardManager

        return ChronographRewardManager
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
