"""OpenRLHF 0.11.2 (PyPI, installed with --no-deps) asking the server's /get_reward as its
remote reward model, with a reward-only token in the URL.

What runs as released and what stands in:

- Real OpenRLHF code: `openrlhf.utils.agent.SingleTurnAgentExecutor`, the executor every
  single-turn rollout goes through with `--reward.remote_url`: it tokenizes the prompt, cuts it
  from the left when it is too long, stitches prompt and generated tokens, decodes the query with
  `skip_special_tokens=False`, and POSTs `{"query", "prompts", "labels"}` with aiohttp to the URL as
  given (`?token=`, no headers), 5 tries one second apart, then reads `rewards`, `scores` and
  `extra_logs` from the reply. `openrlhf.utils`'s __init__ imports torch (utils/utils.py), so that
  package object is made without running it; agent.py and logging_utils.py are the installed files.
- Stand-ins: the vLLM engine (it returns the completion's tokens and the end-of-turn token) and
  the tokenizer, a character-level one with the chat template's special tokens that also expands
  image placeholders as the Qwen2-VL processor (`<|image_pad|>` into one pad per image patch) and
  LLaVA (`<image>` into 576) do, so the decoded query is what a vision-language rollout gives.
- Replayed: how the reply becomes training data (trainer/ppo_utils/samples_generator.py:250-292:
  `torch.tensor([reward])`, one `torch.tensor([value])` per extra_logs key), checked as numbers.
"""

import asyncio
import importlib
import importlib.util
import pathlib
import re
import sys
import types
import urllib.parse
from types import SimpleNamespace

import pytest

from chronograph_client import COMPONENTS, RewardClient, get_reward
from conftest import assert_close

OPENRLHF_VERSION = "0.11.2"
SPECIAL = ["<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>", "<|image_pad|>", "<|endoftext|>",
           "<image>"]
SPECIAL_RE = re.compile("(" + "|".join(map(re.escape, SPECIAL)) + ")")
QWEN_IMAGE = "<|vision_start|><|image_pad|><|vision_end|>"


@pytest.fixture(scope="module")
def agent():
    import importlib.metadata

    try:
        version = importlib.metadata.version("openrlhf")
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(f"openrlhf is not installed: pip install --no-deps openrlhf=={OPENRLHF_VERSION} "
                    "(python/requirements-trainers.txt)")
    assert version == OPENRLHF_VERSION, f"openrlhf {version} is installed, the tests read {OPENRLHF_VERSION}"
    root = pathlib.Path(list(importlib.util.find_spec("openrlhf").submodule_search_locations)[0])
    saved = {k: v for k, v in sys.modules.items() if k.startswith("openrlhf.")}
    for k in saved:
        del sys.modules[k]
    utils = types.ModuleType("openrlhf.utils")
    utils.__path__ = [str(root / "utils")]
    sys.modules["openrlhf.utils"] = utils
    try:
        module = importlib.import_module("openrlhf.utils.agent")
        assert pathlib.Path(module.__file__).resolve() == (root / "utils" / "agent.py").resolve()
        yield module
    finally:
        for k in [k for k in sys.modules if k.startswith("openrlhf.")]:
            del sys.modules[k]
        sys.modules.update(saved)


class Row(list):
    def tolist(self):
        return list(self)


class Tokenizer:
    """Characters and special tokens, one id each; `expand` maps an image placeholder to the
    number of tokens the processor gives each of its occurrences, in order."""

    def __init__(self, expand=None):
        self.expand = {k: list(v) for k, v in (expand or {}).items()}

    def encode(self, text):
        ids, seen = [], {}
        for part in SPECIAL_RE.split(text):
            if part in SPECIAL:
                counts = self.expand.get(part)
                n = counts[seen.get(part, 0) % len(counts)] if counts else 1
                seen[part] = seen.get(part, 0) + 1
                ids += [SPECIAL.index(part)] * n
            else:
                ids += [1000 + ord(c) for c in part]
        return ids

    def __call__(self, text, add_special_tokens=False, return_tensors=None):
        return {"input_ids": [Row(self.encode(text))]}

    def decode(self, ids, skip_special_tokens=False):
        return "".join(("" if skip_special_tokens else SPECIAL[i]) if i < 1000 else chr(i - 1000) for i in ids)


class Engine:
    """vLLM's AsyncLLM as the executor uses it: generate() gives the completion and end of turn."""

    def __init__(self, tokenizer, completion):
        self.ids = tokenizer.encode(completion + "<|im_end|>")
        self.text = completion
        self.prompt_ids = None

    async def generate(self, prompt_token_ids, sampling_params, multi_modal_data=None):
        self.prompt_ids = list(prompt_token_ids)
        out = SimpleNamespace(token_ids=self.ids, text=self.text, finish_reason="stop", logprobs=None)
        return SimpleNamespace(outputs=[out])


def chat(text, images=""):
    """Qwen2-VL's chat template with the generation prompt, as OpenRLHF's prompts dataset renders it."""
    return (f"<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|im_start|>user\n{images}{text}"
            f"<|im_end|>\n<|im_start|>assistant\n")


CASES = {
    # name: (prompt from the item's text, tokenizer expansion, tokens cut from the left)
    "chat template": (lambda t: chat(t), {}, 0),
    "qwen2-vl 99 image pads": (lambda t: chat(t, QWEN_IMAGE), {"<|image_pad|>": [99]}, 0),
    "qwen2-vl three images": (lambda t: chat(t, QWEN_IMAGE * 3), {"<|image_pad|>": [99, 64, 256]}, 0),
    "llava <image> x576": (lambda t: f"USER: <image>\n{t} ASSISTANT:", {"<image>": [576]}, 0),
    "prompt cut from the left": (lambda t: chat(t), {}, 0.6),
}


@pytest.fixture(scope="module")
def reward_url(server):
    # --reward.remote_url as train_ppo_ray.py:673-674 hands it on: split on commas, a list of URLs
    url = f"{server.http}/get_reward?token={urllib.parse.quote(server.reward_token)}"
    return url.split(",")


@pytest.fixture(scope="module")
def cases(server, rollouts, expected):
    """Items whose completions earn something (a lost completion scores 0), with their prompts."""
    chosen = [(i, c) for i, c in rollouts if expected[i]["reward"] > 0.3][:8]
    out = []
    for item, completion in chosen:
        prompt = server.get(f"/api/v1/benchmarks/cgtest/items/{item}/prompt?style=graph")["text"]
        out.append((item, completion, prompt))
    assert any("<answer>" in p for _, _, p in out), "the prompts should hold the protocol's reply skeleton"
    return out


@pytest.fixture(scope="module")
def alone(server, cases):
    """Each completion's reward sent alone (RewardService)."""
    client = RewardClient(server.grpc, server.reward_token, "cgtest")
    return {r.item: r for r in client.score([(i, c) for i, c, _ in cases])}


@pytest.mark.parametrize("case", list(CASES))
def test_executor_reward_equals_completion_alone(agent, reward_url, cases, alone, case):
    make_prompt, expand, cut = CASES[case]
    executor = agent.SingleTurnAgentExecutor(reward_url)
    for item, completion, text in cases:
        prompt = make_prompt(text)
        tokenizer = Tokenizer(expand)
        engine = Engine(tokenizer, completion)
        n_prompt = len(tokenizer.encode(prompt))
        max_tokens = len(engine.ids) + 16
        max_length = n_prompt + max_tokens - int(n_prompt * cut)
        params = SimpleNamespace(max_tokens=max_tokens, logprobs=None)
        output = asyncio.run(executor.execute(prompt, item, params, max_length, tokenizer, engine))
        query = tokenizer.decode(output["observation_tokens"])
        if cut:
            assert len(engine.prompt_ids) < n_prompt and not query.startswith(prompt), "the prompt was not cut"
        elif expand:
            assert not query.startswith(prompt) and query.count(next(iter(expand))) >= 99, "no placeholder expanded"
        assert output["reward"] is not None, (
            f"{case}: OpenRLHF got no reward for {item} (the executor swallows the error: see the server log)")
        want = alone[item]
        assert isinstance(output["reward"], list) and len(output["reward"]) == 1, output["reward"]
        assert_close(output["reward"][0], want.reward, f"{case}: {item} reward")
        assert_close(output["scores"][0], want.reward, f"{case}: {item} scores")
        logs = output["extra_logs"]
        flat = want.flat()
        for key in ("answer", "format", "graph", "parsed", *COMPONENTS):
            assert key in logs, f"{case}: extra_logs has no {key!r}: {sorted(logs)}"
            assert_close(logs[key][0], flat[key], f"{case}: {item} extra_logs {key}")
        assert logs.get("unlocated") == [0], f"{case}: {item}: unlocated {logs.get('unlocated')}"
        # trainer/ppo_utils/samples_generator.py:281-292: torch.tensor([reward]), torch.tensor([value])
        for key, value in [("reward", output["reward"]), ("scores", output["scores"]), *logs.items()]:
            assert isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in value), f"{case}: {key} = {value!r} is not numeric"


def test_get_reward_batch_shape(server, reward_url, cases, alone, expected):
    """Several queries at once, labels of all three forms: one entry per query in every list,
    numbers only, and `versions` naming what scored them."""
    queries, prompts, labels = [], [], []
    for n, (item, completion, text) in enumerate(cases):
        prompt = chat(text, QWEN_IMAGE)
        prompts.append(prompt)
        queries.append(prompt.replace("<|image_pad|>", "<|image_pad|>" * 99) + completion + "<|im_end|>")
        labels.append([item, f"cgtest/{item}", f"cgtest@1.0/{item}"][n % 3])
    reply = get_reward(queries, prompts, labels, url=reward_url[0])
    for key in ("rewards", "scores"):
        assert len(reply[key]) == len(queries), key
    for n, (item, _, _) in enumerate(cases):
        assert_close(reply["rewards"][n], alone[item].reward, f"{item} ({labels[n]})")
    logs = reply["extra_logs"]
    assert {"answer", "parsed", "format", "graph", "unlocated", *COMPONENTS} <= set(logs), sorted(logs)
    for key, values in logs.items():
        assert len(values) == len(queries), f"extra_logs {key}: {len(values)} entries for {len(queries)} queries"
        assert all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values), (key, values)
    versions = reply.get("versions")
    assert versions, f"/get_reward names no versions: {sorted(reply)}"
    grpc_batch = RewardClient(server.grpc, server.reward_token, "cgtest").score([(cases[0][0], cases[0][1])])
    assert versions == {"cgtest": {"version": "1.0", "fingerprint": grpc_batch.fingerprint}}, versions


def test_completion_alone_over_http(reward_url, cases, alone):
    """The reference the cases compare with: /get_reward on the completion alone is RewardService's."""
    reply = get_reward([c for _, c, _ in cases], [], [i for i, _, _ in cases], url=reward_url[0])
    for n, (item, _, _) in enumerate(cases):
        assert_close(reply["rewards"][n], alone[item].reward, item)
