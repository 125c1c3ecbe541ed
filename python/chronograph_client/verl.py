"""verl entry points that ask chronograph's RewardService.

verl 0.9.1 reads its reward function under `reward.` (a top-level `custom_reward_function.path`
is dropped by `main_ppo` and the first reward step fails; docs/grpc.md § verl):

    reward.custom_reward_function.path=$PWD/examples/python/verl_reward.py
    reward.custom_reward_function.name=compute_score
    +reward.custom_reward_function.reward_kwargs.benchmark=chronograph-demo@1.0

`compute_score` is what verl's reward loop calls, once per rollout. `compute_score_batch` takes
lists (one request per benchmark of the batch): chronograph's reward-loop manager
(`chronograph_client.verl_manager.ChronographRewardManager`) calls it for every group of rollouts,
and older verl's `BatchRewardManager` called it; verl 0.9.1 has no `batch` manager.

Each dataset row's `reward_model.ground_truth` is the item id, `benchmark/item` or
`benchmark@version/item`; a bare id belongs to `CHRONOGRAPH_BENCHMARK` (or the `benchmark` kwarg,
which may be `id@version`), else to the row's `data_source`.

Both return, for every item, a dict with the same keys (FLAT_KEYS): `score`, `answer`, `format`,
`graph`, `parsed` and the nine components, all floats, 0.0 where one does not apply. verl's
reward loop builds one array per key from the first item's keys, and its naive manager one list
per key, so keys that differ between items break them.

Configuration, first found wins: keyword arguments (`reward.custom_reward_function.reward_kwargs`, which
verl passes as keyword arguments, or a `reward_kwargs` dict), then the environment:

| kwarg | environment | |
|---|---|---|
| `address` (or `grpc`) | `CHRONOGRAPH_GRPC` | host:port, default 127.0.0.1:50051 |
| `token` | `CHRONOGRAPH_TOKEN` | a reward-only token (`chronograph token create TEAM --scope reward`) |
| `benchmark` | `CHRONOGRAPH_BENCHMARK` | `id` or `id@version` |
| `timeout` | `CHRONOGRAPH_TIMEOUT` | seconds per call, default 60 |
| `coord_mode`, `weights`, `max_batch` | | as RewardClient's |

Other keyword arguments (verl's `reward_router_address`, `reward_model_tokenizer`, ...) are ignored.
One RewardClient is kept per process and configuration. It logs the benchmark version and metric
fingerprint that scored the rewards once per process (`CHRONOGRAPH_LOG=info` shows it on stderr) and
warns when they change.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Mapping
from typing import Any, Optional

from .reward import FLAT_KEYS, RewardClient, parse_benchmark

__all__ = ["FLAT_KEYS", "compute_score", "compute_score_batch", "client"]

# name -> (kwarg aliases, environment variable)
_SETTINGS = {
    "address": (("address", "grpc", "chronograph_grpc"), "CHRONOGRAPH_GRPC"),
    "token": (("token", "chronograph_token"), "CHRONOGRAPH_TOKEN"),
    "benchmark": (("benchmark", "chronograph_benchmark"), "CHRONOGRAPH_BENCHMARK"),
    "timeout": (("timeout", "chronograph_timeout"), "CHRONOGRAPH_TIMEOUT"),
    "coord_mode": (("coord_mode",), None),
    "weights": (("weights",), None),
    "max_batch": (("max_batch",), None),
}

_CLIENTS = {}
_LOCK = threading.Lock()


def _settings(kwargs: Mapping) -> dict:
    sources = [kwargs]
    nested = kwargs.get("reward_kwargs")
    if isinstance(nested, Mapping):
        sources.append(nested)
    out = {}
    for name, (aliases, env) in _SETTINGS.items():
        value = next((src[a] for src in sources for a in aliases if src.get(a) not in (None, "")), None)
        if value is None and env:
            value = os.environ.get(env) or None
        if value is not None:
            out[name] = value
    return out


def _hashable(value):
    if isinstance(value, Mapping):
        return tuple(sorted((str(k), _hashable(v)) for k, v in value.items()))
    return value


def client(**kwargs) -> RewardClient:
    """The process's RewardClient for this configuration (created on first use; a forked or
    spawned worker makes its own)."""
    s = _settings(kwargs)
    key = (os.getpid(), s.get("address"), s.get("token"), s.get("timeout"), s.get("coord_mode"),
           _hashable(s.get("weights")), s.get("max_batch"))
    with _LOCK:
        c = _CLIENTS.get(key)
        if c is None:
            options = {"timeout": float(s.get("timeout", 60.0)), "coord_mode": s.get("coord_mode") or ""}
            if s.get("weights") is not None:
                options["weights"] = dict(s["weights"])
            # One request for the whole batch: only the byte limit (16 MiB a request) splits it.
            options["max_batch"] = int(s.get("max_batch") or 1 << 20)
            c = _CLIENTS[key] = RewardClient(s.get("address"), s.get("token"), **options)
        return c


def _label(ground_truth: Any, data_source: Any, default: Optional[str]):
    """(benchmark, item) of one row: the label's benchmark, else the configured one, else data_source."""
    if isinstance(ground_truth, Mapping):
        ground_truth = ground_truth.get("item", ground_truth.get("ground_truth"))
    text = str(ground_truth)
    bench, sep, item = text.partition("/")
    if not sep:
        bench, item = "", text
    bench = bench or default or (str(data_source) if data_source is not None and str(data_source) else "")
    if not bench or not item:
        raise ValueError(f"cannot tell the benchmark and item of ground_truth {text!r} (data_source "
                         f"{data_source!r}): use `benchmark/item` labels or set CHRONOGRAPH_BENCHMARK")
    parse_benchmark(bench)
    return bench, item


def compute_score(data_source, solution_str, ground_truth, extra_info=None, **kwargs) -> dict:
    """The chronograph-v1 reward of one completion as verl's reward function: `score` and the
    same keys for every item (FLAT_KEYS), all floats."""
    bench, item = _label(ground_truth, data_source, _settings(kwargs).get("benchmark"))
    return client(**kwargs).score([(item, str(solution_str))], bench)[0].flat()


def compute_score_batch(data_sources, solution_strs, ground_truths, extra_infos=None, **kwargs) -> list:
    """The rewards of a whole batch (ChronographRewardManager's, or older verl's BatchRewardManager): one RewardService request per
    benchmark in the batch (one in all when every label is of one benchmark), a list of dicts as
    `compute_score` returns, in order."""
    data_sources, solution_strs, ground_truths = list(data_sources), list(solution_strs), list(ground_truths)
    if not (len(data_sources) == len(solution_strs) == len(ground_truths)):
        raise ValueError(f"{len(data_sources)} data_sources, {len(solution_strs)} solution_strs and "
                         f"{len(ground_truths)} ground_truths: one of each per rollout")
    default = _settings(kwargs).get("benchmark")
    groups = {}
    for i, (source, gt) in enumerate(zip(data_sources, ground_truths)):
        bench, item = _label(gt, source, default)
        groups.setdefault(bench, []).append((i, item))
    c = client(**kwargs)
    out = [None] * len(solution_strs)
    for bench, rows in groups.items():
        rewards = c.score([(item, str(solution_strs[i])) for i, item in rows], bench)
        for (i, _), reward in zip(rows, rewards):
            out[i] = reward.flat()
    return out
