"""verl 0.9.1 (PyPI, installed with --no-deps) loading examples/python/verl_reward.py and
scoring a batch whose items have different components.

What runs as released and what is replayed:

- Real verl code: `verl.trainer.ppo.reward.get_custom_reward_fn` and the
  `verl.utils.import_utils.load_extern_object` it calls load our file by path, and wrap it with
  the `custom_reward_function.reward_kwargs` exactly as in training. `import verl` itself pulls in
  torch, tensordict and Ray (verl/__init__.py imports verl.protocol), and the PyPI torch wheel is
  the CUDA build (GBs with its nvidia-* packages; there is no CPU wheel on PyPI), so the `verl`
  and `verl.utils` package objects are made without running their __init__ (the `_verl` fixture):
  every module the test imports below them is the installed file, unchanged.
- Replayed (they need torch tensors and DataProto): the reward managers' loops, copied from the
  installed verl 0.9.1 with file and line cited at each, calling the wrapped function with the
  same arguments: the reward loop (experimental/reward_loop: NaiveRewardManager.run_single, then
  RewardLoopManager.compute_rm_score building one array per key of the first item), the legacy
  NaiveRewardManager (one list per key, which DataProto needs of equal length) and the
  BatchRewardManager (compute_score_batch, one call for the batch).
"""

import asyncio
import importlib
import importlib.util
import pathlib
import sys
import types
from collections import defaultdict
from functools import partial

import pytest

import chronograph_client.verl as cverl
from chronograph_client import FLAT_KEYS
from conftest import EXAMPLES, assert_close, flat_expected

VERL_VERSION = "0.9.1"


class Config(dict):
    """The attribute-or-get access verl's code uses on its OmegaConf DictConfig."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e


@pytest.fixture(scope="module")
def verl_reward_module():
    """verl.trainer.ppo.reward, the installed file, under a `verl` package whose torch-importing
    __init__ (and verl.utils's) is not run."""
    spec = importlib.util.find_spec("verl")
    if spec is None or not spec.submodule_search_locations:
        pytest.fail(f"verl is not installed: pip install --no-deps verl=={VERL_VERSION} "
                    "(python/requirements-trainers.txt)")
    root = pathlib.Path(list(spec.submodule_search_locations)[0])
    version = (root / "version" / "version").read_text().strip()
    assert version == VERL_VERSION, f"verl {version} is installed, the tests read {VERL_VERSION}"
    saved = {k: v for k, v in sys.modules.items() if k == "verl" or k.startswith("verl.")}
    for k in saved:
        del sys.modules[k]
    verl = types.ModuleType("verl")
    verl.__path__ = [str(root)]
    verl.__version__ = version
    verl.DataProto = type("DataProto", (), {})  # only named in annotations by reward.py
    utils = types.ModuleType("verl.utils")
    utils.__path__ = [str(root / "utils")]
    verl.utils = utils
    sys.modules.update({"verl": verl, "verl.utils": utils})
    try:
        module = importlib.import_module("verl.trainer.ppo.reward")
        assert pathlib.Path(module.__file__).resolve() == (root / "trainer" / "ppo" / "reward.py").resolve()
        yield module
    finally:
        for k in [k for k in sys.modules if k == "verl" or k.startswith("verl.")]:
            del sys.modules[k]
        sys.modules.update(saved)


@pytest.fixture
def batch(rollouts):
    """A batch as verl's dataset rows give it: item labels of all three forms, items with and
    without a reference trace (different components), multiple choice and grounding."""
    rows = []
    for n, (item, completion) in enumerate(rollouts):
        label = [item, f"cgtest/{item}", f"cgtest@1.0/{item}"][n % 3]
        rows.append({"data_source": "cgtest", "ground_truth": label, "item": item, "response": completion,
                     "extra_info": {"index": n, "split": "train"}})
    return rows


def load(verl_reward_module, server, name, tmp_path, monkeypatch, **reward_kwargs):
    """get_custom_reward_fn as verl's trainer calls it, from another working directory."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(exist_ok=True)
    monkeypatch.chdir(elsewhere)
    for var in ("CHRONOGRAPH_GRPC", "CHRONOGRAPH_TOKEN", "CHRONOGRAPH_BENCHMARK"):
        monkeypatch.delenv(var, raising=False)
    kwargs = {"address": server.grpc, "token": server.reward_token, **reward_kwargs}
    config = Config(reward=Config(custom_reward_function=Config(
        path=str((EXAMPLES / "verl_reward.py").resolve()), name=name, reward_kwargs=kwargs)))
    fn = verl_reward_module.get_custom_reward_fn(config)
    assert isinstance(fn, partial), fn
    return fn


def check_scores(scores, rows, expected):
    assert len(scores) == len(rows)
    for row, score in zip(rows, scores):
        assert isinstance(score, dict) and tuple(score) == FLAT_KEYS, sorted(score)
        assert all(type(v) is float for v in score.values()), score
        for k, v in flat_expected(expected[row["item"]]).items():
            assert_close(score[k], v, f"{row['item']} {k}")


def test_reward_loop(verl_reward_module, server, batch, expected, tmp_path, monkeypatch):
    """verl 0.9.1's default path: the reward loop worker's NaiveRewardManager, then the manager."""
    compute_score = load(verl_reward_module, server, "compute_score", tmp_path, monkeypatch)
    router = "127.0.0.1:9"  # a reward router address, as verl passes one when a reward model runs

    async def run_single(row, with_router):
        # verl/experimental/reward_loop/reward_manager/naive.py:34-99 (NaiveRewardManager.run_single)
        extra_info = dict(row["extra_info"])
        extra_info["num_turns"] = None
        extra_info["rollout_reward_scores"] = {}
        extra_reward_kwargs = ({"reward_router_address": router, "reward_model_tokenizer": None}
                               if with_router else {})
        loop = asyncio.get_running_loop()
        result = await loop.run_in_executor(None, lambda: compute_score(
            data_source=row["data_source"], solution_str=row["response"], ground_truth=row["ground_truth"],
            extra_info=extra_info, **extra_reward_kwargs))
        reward_extra_info = {}
        if isinstance(result, dict):
            score = result["score"]
            for key, value in result.items():
                reward_extra_info[key] = value
        else:
            score = result
            reward_extra_info["acc"] = score
        return {"reward_score": score, "reward_extra_info": reward_extra_info}

    async def compute_score_batch(rows, with_router):
        # verl/experimental/reward_loop/reward_loop.py:138-143 (RewardLoopWorker.compute_score_batch)
        return await asyncio.gather(*[asyncio.create_task(run_single(r, with_router)) for r in rows])

    for with_router in (False, True):
        outputs_flat = asyncio.run(compute_score_batch(batch, with_router))
        # verl/experimental/reward_loop/reward_loop.py:361-369 (RewardLoopManager.compute_rm_score):
        # one np.array per key of the FIRST item: a key another item lacks is a KeyError there.
        scores = [item["reward_score"] for item in outputs_flat]
        reward_extra_infos = [output.get("reward_extra_info", {}) for output in outputs_flat]
        reward_extra_keys = list(reward_extra_infos[0].keys())
        non_tensor_batch = {key: [info[key] for info in reward_extra_infos] for key in reward_extra_keys}
        assert all(set(info) == set(reward_extra_keys) for info in reward_extra_infos)
        assert all(len(v) == len(batch) and all(type(x) is float for x in v) for v in non_tensor_batch.values())
        for row, s in zip(batch, scores):
            assert_close(s, expected[row["item"]]["reward"], row["item"])
        check_scores([o["reward_extra_info"] for o in outputs_flat], batch, expected)


def test_legacy_naive_manager(verl_reward_module, server, batch, expected, tmp_path, monkeypatch):
    compute_score = load(verl_reward_module, server, "compute_score", tmp_path, monkeypatch)
    # verl/workers/reward_manager/naive.py:90-175 (NaiveRewardManager.__call__), tensors left out
    reward_tensor = [0.0] * len(batch)
    reward_extra_info = defaultdict(list)
    for i, row in enumerate(batch):
        extra_info = dict(row["extra_info"])
        extra_info["num_turns"] = None
        extra_info["rollout_reward_scores"] = {}
        score = compute_score(data_source=row["data_source"], solution_str=row["response"],
                              ground_truth=row["ground_truth"], extra_info=extra_info)
        if isinstance(score, dict):
            reward = score["score"]
            for key, value in score.items():
                reward_extra_info[key].append(value)
        else:
            reward = score
        reward_tensor[i] = reward
    # DataProto.from_dict / non_tensor_batch: every list as long as the batch
    assert {k: len(v) for k, v in reward_extra_info.items()} == {k: len(batch) for k in FLAT_KEYS}
    for row, r in zip(batch, reward_tensor):
        assert_close(r, expected[row["item"]]["reward"], row["item"])


def test_batch_manager(verl_reward_module, server, batch, expected, tmp_path, monkeypatch):
    compute_score = load(verl_reward_module, server, "compute_score_batch", tmp_path, monkeypatch,
                         benchmark="cgtest")
    client = cverl.client(address=server.grpc, token=server.reward_token)
    before = client.requests
    # verl/workers/reward_manager/batch.py:47-78 (BatchRewardManager.verify) and :80-128 (__call__)
    data_sources = [row["data_source"] for row in batch]
    responses_str = [row["response"] for row in batch]
    # bare ids and `cgtest/` labels: one benchmark, so one request (a `cgtest@1.0/` label is another)
    ground_truths = [row["ground_truth"].removeprefix("cgtest@1.0/") for row in batch]
    extras = [dict(row["extra_info"]) for row in batch]
    for i in range(len(batch)):
        extras[i]["rollout_reward_scores"] = {}
    reward_kwargs = {}  # BatchRewardManager's own **reward_kwargs (reward.reward_kwargs)
    scores = compute_score(data_sources=data_sources, solution_strs=responses_str, ground_truths=ground_truths,
                           extra_infos=extras, **reward_kwargs)
    assert client.requests - before == 1, "compute_score_batch should make one request for the batch"
    reward_extra_info = defaultdict(list)
    rewards = []
    for i in range(len(batch)):
        score = scores[i]
        if isinstance(score, dict):
            reward = score["score"]
            for key, value in score.items():
                reward_extra_info[key].append(value)
        else:
            reward = score
        rewards.append(reward)
    assert {k: len(v) for k, v in reward_extra_info.items()} == {k: len(batch) for k in FLAT_KEYS}
    check_scores(scores, batch, expected)
    mixed = compute_score(data_sources=data_sources, solution_strs=responses_str,
                          ground_truths=[row["ground_truth"] for row in batch], extra_infos=extras)
    assert client.requests - before == 3, "one request per benchmark (cgtest, cgtest@1.0) of the batch"
    check_scores(mixed, batch, expected)


def test_configuration_sources(server, rollouts, expected, monkeypatch):
    """Environment, flat kwargs and a nested reward_kwargs dict; unknown kwargs are ignored."""
    item, completion = rollouts[0]
    want = expected[item]["reward"]
    monkeypatch.setenv("CHRONOGRAPH_GRPC", server.grpc)
    monkeypatch.setenv("CHRONOGRAPH_TOKEN", server.reward_token)
    monkeypatch.setenv("CHRONOGRAPH_BENCHMARK", "cgtest@1.0")
    assert_close(cverl.compute_score("ignored-source", completion, item)["score"], want, "env")
    monkeypatch.delenv("CHRONOGRAPH_BENCHMARK")
    assert_close(cverl.compute_score("cgtest", completion, item, None, reward_router_address="x:1",
                                     reward_model_tokenizer=None)["score"], want, "data_source")
    for var in ("CHRONOGRAPH_GRPC", "CHRONOGRAPH_TOKEN"):
        monkeypatch.delenv(var)
    nested = {"address": server.grpc, "token": server.reward_token, "benchmark": "cgtest"}
    assert_close(cverl.compute_score("other", completion, item, {}, reward_kwargs=nested)["score"], want, "nested")
    assert cverl.client(reward_kwargs=nested) is cverl.client(reward_kwargs=dict(nested)), "one client per config"
    assert cverl.compute_score_batch([], [], [], [], reward_kwargs=nested) == []


def test_file_loads_by_path_in_a_fresh_process(server, rollouts, expected, tmp_path):
    """verl_reward.py needs nothing but the installed package: a new interpreter in another folder
    loads it by path as verl's load_module does (spec_from_file_location) and scores."""
    import json
    import os
    import subprocess

    item, completion = rollouts[0]
    code = (
        "import importlib.util, json, sys\n"
        "spec = importlib.util.spec_from_file_location('custom_module_x', sys.argv[1])\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(json.dumps([m.compute_score('cgtest', sys.argv[3], sys.argv[2], {}),\n"
        "                  m.compute_score_batch(['cgtest'], [sys.argv[3]], [sys.argv[2]], [{}])]))\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(CHRONOGRAPH_GRPC=server.grpc, CHRONOGRAPH_TOKEN=server.reward_token)
    done = subprocess.run([sys.executable, "-c", code, str((EXAMPLES / "verl_reward.py").resolve()), item, completion],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    single, batched = json.loads(done.stdout)
    assert single == batched[0] and tuple(single) == FLAT_KEYS
    assert_close(single["score"], expected[item]["reward"], item)
