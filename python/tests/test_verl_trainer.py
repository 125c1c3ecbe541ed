"""verl 0.9.1 started as docs/grpc.md § verl says: the trainer's own `ppo_trainer` config composed
by Hydra with the overrides the docs print (read from the docs' text), then verl's own reward loop
(`RewardLoopManager` and its `RewardLoopWorker` Ray actors, real Ray on loopback, torch on the
CPU) scoring a batch against a live server, on both of verl's paths: the colocated one
(`compute_rm_score`, a chunk per worker) and the agent loop's streaming one (one
`compute_score.remote` per rollout on a random worker, as `agent_loop.py` `_compute_score` calls
it). Every reward equals the case's expected reward to 1e-12.

What is not verl's own here: the trainer that would build the RewardLoopManager (it needs GPUs and
model weights); the test builds it as `trainer/ppo/v1/trainer_base.py` does (step 7, no reward
model), under `ray.init` with the kwargs `main_ppo.run_ppo` computes, after the same
`OmegaConf.resolve` as `TaskRunnerV1.run`. The tokenizer is a byte-level one made here (no model
is downloaded), which decodes every completion back byte for byte; the rollouts' token ids are
the completions encoded with it, laid out as verl's agent loop lays them out.

The overrides the test adds to the docs' are its own: the tokenizer's path
(`actor_rollout_ref.model.path`), two reward workers on two cores, and the benchmark of the
test's server (`cgtest` for the docs' `chronograph-demo`).
"""

import os
import pathlib
import random
import re
import shlex
import urllib.request

import pytest

from chronograph_client import FLAT_KEYS
from conftest import EXAMPLES, ROOT, assert_close, flat_expected

VERL_VERSION = "0.9.1"
DOCS = ROOT / "docs" / "grpc.md"


def verl_section():
    text = DOCS.read_text()
    start = text.index("### verl\n")
    return text[start:text.index("\n### ", start + 1)]


def documented_starts():
    """Each `python3 -m verl.trainer.main_ppo` command of the docs' verl section as (its
    overrides, the environment its block exports), `$PWD` read as the checkout's root, the
    placeholders (`…`) left out."""
    starts = []
    for block in re.findall(r"```sh\n(.*?)```", verl_section(), re.S):
        env = {}
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words[:1] == ["export"]:
                env.update(w.split("=", 1) for w in words[1:])
            if "verl.trainer.main_ppo" in words:
                overrides = [w.replace("$PWD", str(ROOT)) for w in words[words.index("verl.trainer.main_ppo") + 1:]
                             if "=" in w and "…" not in w]
                starts.append((overrides, env))
    assert len(starts) == 2, f"docs/grpc.md § verl should show the plain start and the manager's: {starts}"
    return starts


def test_every_place_prints_the_docs_overrides():
    """README, the entry file's and the package's docstrings print verl overrides: each is one
    of the docs', and none is a top-level (legacy) key that verl 0.9.1's main_ppo drops."""
    documented = {o.replace(str(ROOT), "$PWD") for overrides, _ in documented_starts() for o in overrides}
    places = [ROOT / "README.md", EXAMPLES / "verl_reward.py", ROOT / "python" / "chronograph_client" / "verl.py",
              ROOT / "python" / "chronograph_client" / "verl_manager.py", DOCS]
    seen = 0
    for place in places:
        for override in re.findall(r"\+?[a-z_.]*(?:custom_reward_function|reward_manager)\.[a-z_.]+=\S+", place.read_text()):
            override = override.rstrip("`,;")
            if "…" in override or override.endswith("=..."):
                continue
            seen += 1
            assert re.match(r"\+?reward\.", override), f"{place.name}: {override} is a key verl 0.9.1 does not read"
            if override.endswith(("verl_reward.py", "=compute_score", "=importlib", "=ChronographRewardManager")) \
                    or "reward_kwargs.benchmark=" in override:
                assert override.replace("/abs/path/to", "$PWD") in documented, f"{place.name}: {override}"
    assert seen >= 8


@pytest.fixture(scope="module")
def verl_root():
    import importlib.util

    spec = importlib.util.find_spec("verl")
    if spec is None:
        pytest.fail(f"verl is not installed: python/requirements-verl.txt and verl=={VERL_VERSION}")
    root = pathlib.Path(list(spec.submodule_search_locations)[0])
    version = (root / "version" / "version").read_text().strip()
    assert version == VERL_VERSION, f"verl {version} is installed, the tests read {VERL_VERSION}"
    return root


def compose(verl_root, overrides):
    """`ppo_trainer` as `@hydra.main(config_path="config", config_name="ppo_trainer")` of
    verl/trainer/main_ppo.py composes it."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(verl_root / "trainer" / "config"), version_base=None):
        return hydra_compose(config_name="ppo_trainer", overrides=list(overrides))


def test_the_legacy_key_is_dropped_by_main_ppo(verl_root):
    """Why the docs say `reward.`: the top-level key composes, and nothing reads it."""
    path = str(EXAMPLES / "verl_reward.py")
    config = compose(verl_root, [f"custom_reward_function.path={path}"])
    assert config.custom_reward_function.path == path
    assert config.reward.custom_reward_function.path is None


@pytest.fixture(scope="module")
def tokenizer_dir(tmp_path_factory):
    """A byte-level BPE tokenizer without merges, saved as a Hugging Face tokenizer folder."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    vocab = {c: i for i, c in enumerate(sorted(pre_tokenizers.ByteLevel.alphabet()))}
    vocab["<|endoftext|>"] = len(vocab)
    tok = Tokenizer(models.BPE(vocab=vocab, merges=[]))
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tok.decoder = decoders.ByteLevel()
    out = tmp_path_factory.mktemp("tokenizer")
    PreTrainedTokenizerFast(tokenizer_object=tok, eos_token="<|endoftext|>", pad_token="<|endoftext|>",
                            clean_up_tokenization_spaces=False).save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def ray_cluster(server, verl_root):
    """A local Ray cluster on loopback, started as main_ppo.run_ppo starts it, with the
    environment the docs' block exports (the reward workers inherit it)."""
    _, env = documented_starts()[0]
    values = {"HOST:50051": server.grpc, "$RTOKEN": server.reward_token}
    saved = {k: os.environ.get(k) for k in [*env, "RAY_USAGE_STATS_ENABLED", "CHRONOGRAPH_BENCHMARK"]}
    assert set(env) == {"CHRONOGRAPH_GRPC", "CHRONOGRAPH_TOKEN"}, env
    for k, v in env.items():
        os.environ[k] = values.get(v, v)
    os.environ.pop("CHRONOGRAPH_BENCHMARK", None)
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"  # no usage report leaves the machine
    import ray
    from omegaconf import OmegaConf
    from verl.trainer.constants_ppo import get_ppo_ray_runtime_env

    config = compose(verl_root, documented_starts()[0][0])
    # verl/trainer/main_ppo.py run_ppo: the runtime env and ray_init kwargs of the config; the
    # test's own: two CPUs, no dashboard, every address on loopback.
    runtime_env = OmegaConf.merge(get_ppo_ray_runtime_env(config), config.ray_kwargs.get("ray_init", {}).get(
        "runtime_env", {}))
    kwargs = OmegaConf.to_container(OmegaConf.create({**config.ray_kwargs.get("ray_init", {}),
                                                      "runtime_env": runtime_env}))
    kwargs.update(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    ray.init(**kwargs)
    try:
        yield ray
    finally:
        ray.shutdown()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def reward_loop(ray_cluster, verl_root, tokenizer_dir, overrides):
    """verl's RewardLoopManager for the composed config, as trainer_base.py step 7 makes it."""
    from omegaconf import OmegaConf
    from verl.experimental.reward_loop import RewardLoopManager

    config = compose(verl_root, [*overrides, f"actor_rollout_ref.model.path={tokenizer_dir}",
                                 "reward.num_workers=2"])
    OmegaConf.resolve(config)  # TaskRunnerV1.run
    return config, RewardLoopManager(config=config, rm_resource_pool=None)


def batch_of(rollouts, tokenizer_dir):
    """The rollouts as verl's batch: prompts, right-padded responses and their attention mask;
    data_source, reward_model.ground_truth (the three label forms) and extra_info per row."""
    import numpy as np
    import torch
    from tensordict import TensorDict
    from transformers import AutoTokenizer
    from verl import DataProto

    tok = AutoTokenizer.from_pretrained(str(tokenizer_dir))
    prompt = tok.encode("<|im_start|>user\nWhat happens next?<|im_end|>\n", add_special_tokens=False)
    responses = [tok.encode(text, add_special_tokens=False) for _, text in rollouts]
    width = max(map(len, responses))
    pad = tok.pad_token_id
    rows = len(rollouts)
    labels = [[item, f"cgtest/{item}", f"cgtest@1.0/{item}"][n % 3] for n, (item, _) in enumerate(rollouts)]
    batch = TensorDict({
        "prompts": torch.tensor([prompt] * rows),
        "responses": torch.tensor([r + [pad] * (width - len(r)) for r in responses]),
        "attention_mask": torch.tensor([[1] * len(prompt) + [1] * len(r) + [0] * (width - len(r))
                                        for r in responses]),
    }, batch_size=rows)
    non_tensor = {
        "data_source": np.array(["cgtest"] * rows, dtype=object),
        "reward_model": np.array([{"ground_truth": label, "style": "rule"} for label in labels], dtype=object),
        "extra_info": np.array([{"index": n, "split": "train"} for n in range(rows)], dtype=object),
    }
    return DataProto(batch=batch, non_tensor_batch=non_tensor), [len(r) for r in responses]


def requests_scored(server):
    """RewardService.Score requests the server has answered, from its /metrics."""
    with urllib.request.urlopen(server.http + "/metrics", timeout=30) as reply:
        text = reply.read().decode()
    return sum(float(line.rsplit(" ", 1)[1]) for line in text.splitlines()
               if line.startswith("chronograph_grpc_requests_total{")
               and 'method="/chronograph.v1.RewardService/Score"' in line)


def check(scores, extra, rollouts, expected, lengths, rm_scores=None):
    for n, (item, _) in enumerate(rollouts):
        assert_close(scores[n], expected[item]["reward"], item)
        for key, want in flat_expected(expected[item]).items():
            assert_close(extra[key][n], want, f"{item} {key}")
        if rm_scores is not None:
            # assemble_rm_scores: the reward on the last valid response token, float32
            row = rm_scores[n].tolist()
            assert row[lengths[n] - 1] == pytest.approx(expected[item]["reward"], abs=1e-6)
            assert sum(abs(v) for i, v in enumerate(row) if i != lengths[n] - 1) == 0


def streamed(ray, manager, data):
    """agent_loop.py _compute_score: each finished rollout on a random worker, concurrently."""
    random.seed(7)
    refs = [random.choice(manager.reward_loop_worker_handles).compute_score.remote(data[i:i + 1])
            for i in range(len(data))]
    return ray.get(refs)


@pytest.mark.parametrize("start", [0, 1], ids=["compute_score", "ChronographRewardManager"])
def test_the_reward_loop_as_documented(start, ray_cluster, verl_root, tokenizer_dir, server, rollouts, expected):
    starts = documented_starts()
    overrides = starts[0][0] + (starts[1][0] if start else [])
    overrides = [o.replace("benchmark=chronograph-demo", "benchmark=cgtest") for o in overrides]
    config, manager = reward_loop(ray_cluster, verl_root, tokenizer_dir, overrides)
    assert config.reward.custom_reward_function.path == str((EXAMPLES / "verl_reward.py").resolve())
    assert config.reward.custom_reward_function.reward_kwargs.benchmark == "cgtest@1.0"
    data, lengths = batch_of(rollouts, tokenizer_dir)

    # The colocated path: RewardLoopManager.compute_rm_score, a chunk per worker.
    before = requests_scored(server)
    out = manager.compute_rm_score(data)
    sent = requests_scored(server) - before
    assert list(out.meta_info["reward_extra_keys"]) == list(FLAT_KEYS)
    check(out.non_tensor_batch["score"], out.non_tensor_batch, rollouts, expected, lengths,
          rm_scores=out.batch["rm_scores"])
    # naive: one request per rollout; the manager: one per worker's chunk and benchmark named in
    # it (the labels name `cgtest` and `cgtest@1.0`, two references the client does not merge).
    workers = len(manager.reward_loop_workers)
    size = -(-len(rollouts) // workers)  # DataProto.chunk after pad_dataproto_to_divisor
    named = [{"cgtest" if n % 3 == 1 else "cgtest@1.0" for n in range(c * size, min((c + 1) * size, len(rollouts)))}
             for c in range(workers)]
    assert sent == (sum(map(len, named)) if start else len(rollouts)), (sent, named)

    # The streaming path: one compute_score.remote per rollout.
    before = requests_scored(server)
    results = streamed(ray_cluster, manager, data)
    sent = requests_scored(server) - before
    extra = {k: [r["reward_extra_info"][k] for r in results] for k in FLAT_KEYS}
    check([r["reward_score"] for r in results], extra, rollouts, expected, lengths)
    if start:
        assert sent < len(rollouts), f"the manager sent {sent} requests for {len(rollouts)} streamed rollouts"
    else:
        assert sent == len(rollouts)
