"""The exports of docs/research.md read by the consumer researchers use: Hugging Face `datasets`
loads the `hf` folder (items and samples per split, offline) and the `sft` folder (TRL's vision
chat layout), and their images open with Pillow. The binary writes them from the demo bundle."""

import json
import os
import subprocess

import pytest

from conftest import binary

datasets = pytest.importorskip("datasets")
from PIL import Image  # noqa: E402


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    work = tmp_path_factory.mktemp("research")
    # Offline, and no cache outside the test's folder.
    os.environ.update(HF_DATASETS_OFFLINE="1", HF_HUB_OFFLINE="1", HF_HOME=str(work / "hf-home"))
    run = lambda *args: subprocess.run([str(binary()), *map(str, args)], cwd=work, check=True,
                                       capture_output=True, text=True, timeout=600)
    run("demo", "--out", work / "demo")
    run("export", "--bundle", work / "demo", "--format", "hf", "--out", work / "hf")
    run("export", "--bundle", work / "demo", "--format", "sft", "--out", work / "sft")
    bundle = [json.loads(line) for line in (work / "demo" / "items.jsonl").open()]
    samples = {s["id"]: s for s in map(json.loads, (work / "demo" / "samples.jsonl").open())}
    return work, bundle, samples


def test_datasets_loads_the_hf_folder_with_every_split_and_no_eval_truth(exports):
    work, bundle, samples = exports
    items = datasets.load_dataset(str(work / "hf"))
    expected = {}
    for item in bundle:
        split = samples[item["sample"]]["split"]
        expected[split] = expected.get(split, 0) + 1
    assert {name: len(ds) for name, ds in items.items()} == expected
    for column in ["id", "question", "choices", "frames", "image", "prompt_graph", "dims", "fps"]:
        assert column in items["eval"].column_names
    by_id = {item["id"]: item for item in bundle}
    for row in items["eval"]:
        assert row["answer"] is None and row["target"] is None and row["reference"] is None
        for path in row["frames"] + ([row["image"]] if row["image"] else []):
            assert path.startswith("media/eval/") and (work / "hf" / path).is_file()
    for row in items["sft"].select(range(50)):
        original = by_id[row["id"]]
        assert row["answer"] == original.get("answer")
        assert row["question"] == original["question"]
        assert row["frames"] == original["input"]["frames"]
        if original.get("reference"):
            assert json.loads(row["reference"]) == original["reference"]
    first = next(r for r in items["rl"] if r["frames"])
    with Image.open(work / "hf" / first["frames"][0]) as image:
        assert image.size[0] > 0
    sample_rows = datasets.load_dataset(str(work / "hf"), "samples")
    assert sum(len(ds) for ds in sample_rows.values()) == len(samples)
    assert all(row["graph"] is None and row["frames"] == [] for row in sample_rows["eval"])


def test_datasets_loads_the_sft_targets_in_trls_vision_chat_layout(exports):
    work, bundle, samples = exports
    sft = datasets.load_dataset(str(work / "sft"))["train"]
    n_sft = sum(1 for item in bundle if samples[item["sample"]]["split"] == "sft" and
                item.get("reference", {}).get("trace"))
    assert len(sft) == n_sft
    row = sft[0]
    user, assistant = row["messages"]
    assert user["role"] == "user" and assistant["role"] == "assistant"
    assert sum(part["type"] == "image" for part in user["content"]) == len(row["images"])
    assert user["content"][-1]["type"] == "text" and "<graph>" in user["content"][-1]["text"]
    reply = assistant["content"][0]["text"]
    assert reply.startswith("<graph>") and "</evidence>\n<answer>" in reply
    for path in row["images"]:
        with Image.open(work / "sft" / path) as image:
            image.load()
