"""A verl reward-loop manager that asks chronograph's RewardService for many rollouts at once.

verl 0.9.1 computes rewards in its reward loop (`verl/experimental/reward_loop`): each reward
worker calls its manager's `run_single` once per rollout, for a whole chunk of the batch at once
(`RewardLoopWorker.compute_score_batch`, the colocated path) or as each rollout finishes (the
agent loop's streaming path, `agent_loop.py` `_compute_score`). verl's `naive` manager sends one
reward function call, so one RewardService request, per rollout. This one gathers the rollouts
whose `run_single` calls are waiting on the same worker and sends them as one request
(`chronograph_client.verl.compute_score_batch`): a worker's chunk is one request, and streamed
rollouts that finish within `batch_window_ms` of each other share one.

verl loads it by path (`reward.reward_manager.source=importlib`):

    reward.reward_manager.source=importlib
    reward.reward_manager.name=ChronographRewardManager
    reward.reward_manager.module.path=/abs/path/to/examples/python/verl_reward.py

It is configured as `compute_score` is, by `reward.custom_reward_function.reward_kwargs`
(`address`, `token`, `benchmark`, `timeout`, ...; `+reward.custom_reward_function.reward_kwargs.benchmark=...`
on the command line) and the environment (CHRONOGRAPH_GRPC, CHRONOGRAPH_TOKEN,
CHRONOGRAPH_BENCHMARK), plus `batch_window_ms` (default 5: how long the first rollout of a
request waits for others; 0 sends what is already waiting). A reward function set in
`reward.custom_reward_function.path` is not called: the rewards are chronograph's. Every rollout
gets the same keys in `reward_extra_info` as `compute_score` returns (FLAT_KEYS).

This module imports verl (torch among its imports), so only a process that runs verl imports it;
`verl_reward.py` names the class lazily.
"""

from __future__ import annotations

import asyncio
from typing import Any

from verl.experimental.reward_loop.reward_manager.base import RewardManagerBase

from .verl import compute_score_batch

__all__ = ["ChronographRewardManager"]

_OWN_KWARGS = ("batch_window_ms",)


class ChronographRewardManager(RewardManagerBase):
    """verl's RewardManagerBase: `run_single` per rollout, one RewardService request per group of
    rollouts waiting together."""

    def __init__(self, config, tokenizer, compute_score=None, reward_router_address=None,
                 reward_model_tokenizer=None, **_ignored: Any):
        super().__init__(config, tokenizer, compute_score)
        reward = config.get("reward") or {}
        function = reward.get("custom_reward_function") or {}
        kwargs = dict(function.get("reward_kwargs") or {})
        self.batch_window = max(0.0, float(kwargs.get("batch_window_ms", 5))) / 1000.0
        self.reward_kwargs = {k: v for k, v in kwargs.items() if k not in _OWN_KWARGS}
        self._waiting: list = []
        self._sender = None

    def _decode(self, data) -> tuple:
        """(data_source, completion, ground_truth, extra_info) of the batch's last sequence, read
        as verl's naive manager reads it (experimental/reward_loop/reward_manager/naive.py)."""
        item = data[-1:][0]
        response_ids = item.batch["responses"]
        valid = int(item.batch["attention_mask"][-response_ids.shape[-1]:].sum())
        text = self.tokenizer.decode(response_ids[:valid], skip_special_tokens=True)
        extra_info = dict(item.non_tensor_batch.get("extra_info", None) or {})
        return (item.non_tensor_batch["data_source"], text,
                item.non_tensor_batch["reward_model"]["ground_truth"], extra_info)

    async def run_single(self, data) -> dict:
        # Decoded here, before any await, so that every run_single the worker started together
        # is waiting before the request goes.
        row = self._decode(data)
        loop = asyncio.get_running_loop()
        done = loop.create_future()
        self._waiting.append((row, done))
        if self._sender is None:
            self._sender = loop.create_task(self._send())
        result = await done
        return {"reward_score": result["score"], "reward_extra_info": result}

    async def _send(self) -> None:
        # Two turns of the loop let the calls already scheduled join; the window, later ones.
        await asyncio.sleep(0)
        await asyncio.sleep(self.batch_window)
        waiting, self._waiting, self._sender = self._waiting, [], None
        sources, texts, truths, extras = (list(column) for column in zip(*(row for row, _ in waiting)))
        try:
            results = await asyncio.get_running_loop().run_in_executor(
                None, lambda: compute_score_batch(sources, texts, truths, extras, **self.reward_kwargs))
        except Exception as error:  # every rollout of the request fails with its cause
            for _, done in waiting:
                if not done.done():
                    done.set_exception(error)
            return
        for (_, done), result in zip(waiting, results):
            if not done.done():
                done.set_result(result)
