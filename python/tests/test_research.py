"""The exports of docs/research.md read by the consumers researchers use: Hugging Face `datasets`
loads the `hf` folder (items and samples per split, offline) and the `sft` folder (TRL's vision
chat layout), and their images open with Pillow. The binary writes them from the demo bundle.

VLMEvalKit cannot be imported here: its package imports its model zoo, and with it torch, on
import. Its dataset loading is replayed instead (`vlmeval_replay` below, written from VLMEvalKit's
`vlmeval/smp/file.py` `load` and `vlmeval/dataset/image_base.py` `ImageBaseDataset.__init__` and
`dump_image`): `pd.read_csv(sep="\t")`, `toliststr` on `image` and `image_path`, base64 decoded
into `$LMUData/images/{dataset}/`. The exported `chronograph_vlmeval.py` runs on that replay
unchanged, and its `evaluate` calls the real binary and the real server."""

import json
import os
import pathlib
import subprocess
import sys
import types
import urllib.request

import pytest

from conftest import Server, binary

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
    run("export", "--bundle", work / "demo", "--format", "vlmevalkit", "--out", work / "vlmevalkit")
    said = run("export", "--bundle", work / "demo", "--format", "lmms-eval", "--out", work / "lmms")
    (work / "lmms-export-said.txt").write_text(said.stderr)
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


def test_a_copy_rewritten_by_pyarrow_imports_and_a_bad_row_is_named(exports, tmp_path):
    """The publisher's copy rewritten as pyarrow writes by default (snappy) still imports; a
    tampered `position` is refused naming the parquet file and row."""
    import shutil

    import pyarrow.parquet as pq

    work, _, _ = exports
    subprocess.run([str(binary()), "export", "--bundle", work / "demo", "--format", "hf",
                    "--out", tmp_path / "truth", "--eval-truth"], check=True, capture_output=True)
    for config in ["items", "samples"]:
        for path in (tmp_path / "truth" / "data" / config).glob("*.parquet"):
            pq.write_table(pq.read_table(path), path)          # snappy, pyarrow's default
    assert pq.ParquetFile(tmp_path / "truth/data/items/rl.parquet").metadata.row_group(0).column(0).compression == "SNAPPY"
    server = Server(tmp_path / "db")
    server.cli("import", tmp_path / "truth")

    shutil.copytree(tmp_path / "truth", tmp_path / "bad")
    table = pq.read_table(tmp_path / "bad/data/items/rl.parquet")
    positions = table.column("position").to_pylist()
    positions[3] = positions[2]
    table = table.set_column(0, "position", __import__("pyarrow").array(positions))
    pq.write_table(table, tmp_path / "bad/data/items/rl.parquet")
    (tmp_path / "none.jsonl").write_text("")
    done = subprocess.run([str(binary()), "score", "--bundle", tmp_path / "bad", "--predictions",
                           tmp_path / "none.jsonl"], capture_output=True, text=True)
    assert done.returncode != 0
    assert "data/items/rl.parquet row" in done.stderr and "position" in done.stderr, done.stderr

    # An eval row's answer and an rl row's removed: a damaged copy, each row named, not "a
    # public hf export" (which is a folder none of whose eval rows has its truth).
    shutil.copytree(tmp_path / "truth", tmp_path / "damaged")
    removed = {}
    for split in ["eval", "rl"]:
        path = tmp_path / f"damaged/data/items/{split}.parquet"
        table = pq.read_table(path)
        answers = table.column("answer").to_pylist()
        removed[split] = next(i for i, a in enumerate(answers) if a is not None)
        answers[removed[split]] = None
        column = table.schema.get_field_index("answer")
        kind = table.schema.field(column).type
        pq.write_table(table.set_column(column, "answer", __import__("pyarrow").array(answers, type=kind)), path)
    done = subprocess.run([str(binary()), "import", tmp_path / "damaged"], capture_output=True, text=True,
                          env=dict(os.environ, CHRONOGRAPH__DATABASE__PATH=str(tmp_path / "damaged.db")))
    assert done.returncode == 2, done.stderr
    for split, row in removed.items():
        assert f"data/items/{split}.parquet row {row}: answer: is missing" in done.stderr, done.stderr
    assert "public hf export" not in done.stderr, done.stderr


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
    # docs/research.md's TRL snippet: the rows then hold PIL images.
    root = str(work / "sft")
    ready = sft.select(range(3)).map(lambda r: {"images": [f"{root}/{p}" for p in r["images"]]})
    ready = ready.cast_column("images", datasets.List(datasets.Image()))
    assert all(isinstance(image, Image.Image) for image in ready[0]["images"])


def vlmeval_replay(lmudata):
    """The parts of VLMEvalKit that `chronograph_vlmeval.py` uses, as VLMEvalKit behaves
    (`dump_image` is the class's own, so VLMEvalKit's is not replayed)."""
    import ast

    import pandas as pd

    def toliststr(s):
        if isinstance(s, str) and len(s) > 1 and s[0] == "[" and s[-1] == "]":
            return [str(x) for x in ast.literal_eval(s)]
        return [str(s)] if isinstance(s, str) else [str(x) for x in s]

    def load(path):
        if path.endswith(".tsv"):
            return pd.read_csv(path, sep="\t")
        if path.endswith(".xlsx"):
            return pd.read_excel(path)
        raise ValueError(path)

    class ImageBaseDataset:
        def __init__(self, dataset):
            self.dataset_name = dataset
            self.img_root = os.path.join(lmudata, "images", dataset)
            data = self.load_data(dataset)
            if "image" in data:
                data["image"] = [str(x) for x in data["image"]]
                assert all(len(x) > 64 for x in data["image"]), "short image: a reference to another row"
                images = [toliststr(x) for x in data["image"]]
                data["image"] = [x[0] if len(x) == 1 else x for x in images]
            if "image_path" in data:
                paths = [toliststr(x) for x in data["image_path"]]
                data["image_path"] = [x[0] if len(x) == 1 else x for x in paths]
            self.data = data

    vlmeval = types.ModuleType("vlmeval")
    smp = types.ModuleType("vlmeval.smp")
    smp.load, smp.LMUDataRoot = load, lambda: lmudata
    dataset = types.ModuleType("vlmeval.dataset")
    image_base = types.ModuleType("vlmeval.dataset.image_base")
    image_base.ImageBaseDataset = ImageBaseDataset
    return {"vlmeval": vlmeval, "vlmeval.smp": smp, "vlmeval.dataset": dataset,
            "vlmeval.dataset.image_base": image_base}


def test_vlmevalkit_reads_the_tsv_and_the_hook_scores_with_chronograph(exports, tmp_path, monkeypatch):
    import pandas as pd

    work, bundle, samples = exports
    monkeypatch.chdir(tmp_path)    # where evaluate keeps its predictions file
    folder = work / "vlmevalkit"
    for name, module in vlmeval_replay(str(folder)).items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.syspath_prepend(str(folder))
    sys.modules.pop("chronograph_vlmeval", None)
    from chronograph_vlmeval import ChronoGraphBench

    by_id = {item["id"]: item for item in bundle}
    rl = ChronoGraphBench("ChronoGraphBench_rl")
    assert len(rl.data) > 1000
    for column in ["index", "item", "image", "image_path", "question", "A", "B", "C", "D", "answer",
                   "category", "l2-category", "split", "prompt"]:
        assert column in rl.data.columns
    line = rl.data.iloc[0]
    messages = rl.build_prompt(line)
    original = by_id[line["item"]]
    shown = original["input"]["frames"] if original["setting"] != "static" else [original["input"]["image"]]
    assert [m["type"] for m in messages] == ["image"] * len(shown) + ["text"]
    assert messages[-1]["value"].startswith("You are shown")
    eval_rows = ChronoGraphBench("ChronoGraphBench_eval").data
    assert eval_rows["answer"].isna().all()
    assert all(len(n) == 36 for names in eval_rows["image_path"] for n in
               (names if isinstance(names, list) else [names]))

    # evaluate() on the rl split: the true letters as completions score 100 on every
    # multiple-choice cell, through `chronograph score`.
    monkeypatch.setenv("CHRONOGRAPH_BIN", str(binary()))
    monkeypatch.setenv("CHRONOGRAPH_BUNDLE", str(work / "demo"))
    answers = rl.data["answer"].fillna("")
    predictions = rl.data.assign(prediction=[f"<answer>{a}</answer>" for a in answers])
    eval_file = tmp_path / "model_ChronoGraphBench_rl.xlsx"
    predictions.drop(columns=["image"]).to_excel(eval_file, index=False)
    result = rl.evaluate(str(eval_file))
    assert result["understanding.action"] == 100.0 and result["static.spatial"] == 100.0
    assert 0 < result["overall"] <= 100

    # evaluate() on eval: submitted to a live server, which returns the row.
    server = Server(tmp_path / "server")
    server.cli("import", work / "demo")
    token = server.cli("team", "create", "vlmevalkit")
    server.start()
    try:
        monkeypatch.setenv("CHRONOGRAPH_SERVER", server.http)
        monkeypatch.setenv("CHRONOGRAPH_TOKEN", token)
        ev = ChronoGraphBench("ChronoGraphBench_eval")
        guesses = ev.data.assign(prediction="<answer>A</answer>")
        eval_file = tmp_path / "model_ChronoGraphBench_eval.xlsx"
        guesses.drop(columns=["image"]).to_excel(eval_file, index=False)
        result = ev.evaluate(str(eval_file))
        assert set(result) >= {"understanding.action", "static.grounding", "overall"}
    finally:
        server.stop()


def test_lmms_evals_task_loader_reads_the_tasks_and_they_score_with_chronograph(exports, tmp_path, monkeypatch):
    """lmms-eval 0.7.3's own TaskManager loads the exported tasks; their doc_to_visual,
    doc_to_text and process_results run on its docs and the aggregations call chronograph (no
    model is run: the completions are written here)."""
    from lmms_eval.tasks import TaskManager
    from PIL import Image

    work, bundle, samples = exports
    monkeypatch.chdir(tmp_path)    # where the tasks keep their predictions files
    manager = TaskManager(include_path=str(work / "lmms" / "lmms_eval_tasks"), include_defaults=False)
    assert {"chronograph_sft", "chronograph_rl", "chronograph_eval"} <= set(manager.all_tasks)
    monkeypatch.setenv("CHRONOGRAPH_BIN", str(binary()))
    monkeypatch.setenv("CHRONOGRAPH_BUNDLE", str(work / "demo"))

    task = manager.load_task_or_group(["chronograph_rl"])["chronograph_rl"]
    docs = task.test_docs()
    by_id = {item["id"]: item for item in bundle}
    assert len(docs) == sum(1 for i in bundle if samples[i["sample"]]["split"] == "rl")
    doc = next(d for d in docs if d["frames"])
    assert task.doc_to_text(doc) == doc["prompt_direct"]
    visuals = task.doc_to_visual(doc)
    assert len(visuals) == len(by_id[doc["id"]]["input"]["frames"])
    assert all(isinstance(v, Image.Image) for v in visuals)
    # The true letters as completions: every multiple-choice cell scores 100.
    results = [task.process_results(d, [f"<answer>{d['answer'] or 'A'}</answer>"]) for d in docs]
    aggregate = task.aggregation()
    assert set(aggregate) >= {"overall", "track.static", "understanding.action", "static.grounding"}
    for cell in ["understanding.action", "history.state_change", "static.spatial"]:
        assert aggregate[cell]([r[cell] for r in results]) == 100.0
    assert 0 < aggregate["overall"]([r["overall"] for r in results]) <= 100

    # A blind run: the blind prompt, and no images at all.
    monkeypatch.setenv("CHRONOGRAPH_STYLE", "blind")
    blind = manager.load_task_or_group(["chronograph_rl"])["chronograph_rl"]
    assert blind.doc_to_text(doc) == doc["prompt_blind"]
    assert "not shown: answer from the question alone" in doc["prompt_blind"]
    assert blind.doc_to_visual(doc) == []
    monkeypatch.setenv("CHRONOGRAPH_STYLE", "direct")

    # eval: the completions go to the server once, whatever the number of metrics.
    server = Server(tmp_path / "server")
    server.cli("import", work / "demo")
    token = server.cli("team", "create", "lmms-eval")
    server.start()
    try:
        monkeypatch.setenv("CHRONOGRAPH_SERVER", server.http)
        monkeypatch.setenv("CHRONOGRAPH_TOKEN", token)
        task = manager.load_task_or_group(["chronograph_eval"])["chronograph_eval"]
        docs = task.test_docs()
        assert all(d["answer"] is None and d["reference"] is None for d in docs)
        results = [task.process_results(d, ["<answer>B</answer>"]) for d in docs]
        aggregate = task.aggregation()
        # A partial run (lmms-eval's --limit) is not submitted: it would spend a slot.
        with pytest.raises(RuntimeError, match="Not submitted"):
            aggregate["overall"]([r["overall"] for r in results[:10]])
        overall = aggregate["overall"]([r["overall"] for r in results])
        cell = aggregate["understanding.action"]([r["understanding.action"] for r in results])
        assert 0 <= cell <= 100 and 0 <= overall <= 100
        request = urllib.request.Request(server.http + "/api/v1/submissions?team=me",
                                         headers={"Authorization": f"Bearer {token}"})
        with urllib.request.urlopen(request, timeout=30) as reply:
            mine = json.load(reply)
        assert len(mine["submissions"]) == 1, mine
    finally:
        server.stop()


# lmms-eval's own command line, started as docs/research.md and the export's message say, with a
# scripted model in place of a real one: a plugin registered through the `lmms_eval.models`
# entry-point group (lmms-eval 0.7.3's documented way, `ModelRegistryV2.load_entrypoint_manifests`)
# that answers each doc from a file of completions. Everything else is lmms-eval's: its argument
# parsing, task loading, request building, `doc_to_visual`, aggregation and results file.
SCRIPTED = '''
import json, os
from lmms_eval.api.model import lmms
from lmms_eval.models.registry_v2 import ModelManifest

def manifest():
    return ModelManifest(model_id="chronograph_scripted", simple_class_path="chronograph_scripted.Scripted")

class Scripted(lmms):
    """Answers each request with the completion a file gives for its item."""
    def __init__(self, script, **kwargs):
        super().__init__()
        self.script = {r["item"]: r["output"] for r in map(json.loads, open(script))}
        self.visuals = 0

    def generate_until(self, requests):
        out = []
        for context, gen_kwargs, doc_to_visual, doc_id, task, split in [r.args for r in requests]:
            doc = self.task_dict[task][split][doc_id]
            self.visuals += len(doc_to_visual(doc))
            out.append(self.script[doc["id"]])
        with open(os.environ["SCRIPTED_LOG"], "a") as log:
            log.write(json.dumps({"requests": len(requests), "visuals": self.visuals}) + "\\n")
        return out

    def generate_until_multi_round(self, requests):
        return self.generate_until(requests)

    def loglikelihood(self, requests):
        raise NotImplementedError("chronograph's tasks only generate")
'''


def documented_lmms_eval():
    """The lmms-eval block of docs/research.md: its exported environment and its two commands
    (continuation lines joined), as argument lists."""
    import re
    import shlex

    text = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "research.md").read_text()
    section = text[text.index("\n## lmms-eval"):text.index("\n## VLMEvalKit")]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1).replace("\\\n", " ")
    lines = [l for l in block.splitlines() if l.strip() and not l.lstrip().startswith("#")]
    env = dict(kv.split("=", 1) for kv in shlex.split(lines[0].removeprefix("export ")))
    rl, ev = (shlex.split(l) for l in lines[1:3])
    prefix = {}
    while ev and "=" in ev[0] and not ev[0].startswith("-"):
        key, value = ev.pop(0).split("=", 1)
        prefix[key] = value
    return env, rl, (prefix, ev)


def lmms_run(argv, env, cwd):
    return subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True, timeout=900)


def test_lmms_eval_runs_as_documented_and_reports_chronographs_scores(exports, tmp_path):
    """`lmms-eval` as docs/research.md prints it, with the scripted model: exit 0, a results file,
    and every metric equal to `chronograph score` on the same completions; the eval line submits
    once and reports the server's row; a failed run exits non-zero and keeps its completions."""
    import pathlib
    import shutil

    work, bundle, samples = exports
    env_doc, rl_argv, (eval_env, eval_argv) = documented_lmms_eval()
    assert set(eval_env) == {"CHRONOGRAPH_SERVER", "CHRONOGRAPH_TOKEN", "CHRONOGRAPH_MODEL"}, eval_env
    assert rl_argv[0] == "lmms-eval" and shutil.which("lmms-eval"), rl_argv
    # The export's own message prints the same commands, one split per run, with their
    # environment: the same flags and values as the docs', the placeholders aside.
    import shlex
    said = (work / "lmms-export-said.txt").read_text()
    assert "lmms_eval --" not in said, said
    printed = [shlex.split(l) for l in said.splitlines() if " lmms-eval --model " in l]
    assert len(printed) == 2, said
    flags = lambda argv: {w: argv[i + 1] for i, w in enumerate(argv) if w.startswith("--")}
    for words, (env_want, argv_want) in zip(printed, [(env_doc, rl_argv), (eval_env, eval_argv)]):
        env_said = {}
        while "=" in words[0]:
            key, value = words.pop(0).split("=", 1)
            env_said[key] = value
        assert set(env_said) == set(env_want) - {"HF_DATASETS_OFFLINE"}, (env_said, env_want)
        argv_want = rl_argv if argv_want[1] == "..." else argv_want  # the eval line's `...`
        said_flags, doc_flags = flags(words), flags(argv_want)
        assert words[0] == "lmms-eval" and set(said_flags) == set(doc_flags) - {"--model_args"}, (words, argv_want)
        for flag in ["--batch_size", "--verbosity"]:
            assert said_flags[flag] == doc_flags[flag], (flag, words)
        assert said_flags["--include_path"] == str(work / "lmms" / "lmms_eval_tasks"), words
    assert [flags(w)["--tasks"] for w in printed] == ["chronograph_rl", "chronograph_eval"], printed

    plugin = tmp_path / "plugin"
    (plugin / "chronograph_scripted-0.1.dist-info").mkdir(parents=True)
    (plugin / "chronograph_scripted.py").write_text(SCRIPTED)
    (plugin / "chronograph_scripted-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: chronograph-scripted\nVersion: 0.1\n")
    (plugin / "chronograph_scripted-0.1.dist-info" / "entry_points.txt").write_text(
        "[lmms_eval.models]\nchronograph_scripted = chronograph_scripted:manifest\n")

    def substitute(argv, script, out):
        argv = list(argv)
        argv[argv.index("--model") + 1] = "chronograph_scripted"
        argv[argv.index("--model_args") + 1] = f"script={script}"
        argv[argv.index("--include_path") + 1] = str(work / "lmms" / "lmms_eval_tasks")
        argv[argv.index("--output_path") + 1] = str(out)
        return argv

    assert env_doc == {"HF_DATASETS_OFFLINE": "1", "CHRONOGRAPH_BUNDLE": "/path/to/bundle"}, env_doc
    env = {**os.environ, **env_doc, "CHRONOGRAPH_BUNDLE": str(work / "demo"),
           "CHRONOGRAPH_BIN": str(binary()), "HF_HOME": str(tmp_path / "hf-home"),
           "PYTHONPATH": os.pathsep.join([str(plugin), os.environ.get("PYTHONPATH", "")]),
           "SCRIPTED_LOG": str(tmp_path / "scripted.log")}
    by_split = {}
    for item in bundle:
        by_split.setdefault(samples[item["sample"]]["split"], []).append(item)

    # rl: a third right, a third wrong, a third unreadable.
    rl = []
    for i, item in enumerate(by_split["rl"]):
        answer = item.get("answer") or "A"
        rl.append({"item": item["id"], "output": [f"<answer>{answer}</answer>", "<answer>B</answer>",
                                                   "no answer here"][i % 3]})
    script = tmp_path / "rl.jsonl"
    script.write_text("".join(json.dumps(r) + "\n" for r in rl))
    out = tmp_path / "results-rl"
    done = lmms_run(substitute(rl_argv, script, out), env, tmp_path)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    files = list(out.glob("*_results.json"))
    assert len(files) == 1, (list(out.rglob("*")), done.stdout[-2000:])
    reported = {k.removesuffix(",none"): v for k, v in
                json.loads(files[0].read_text())["results"]["chronograph_rl"].items() if k.endswith(",none")}
    log = [json.loads(l) for l in (tmp_path / "scripted.log").open()]
    assert sum(l["requests"] for l in log) == len(rl) and log[-1]["visuals"] > 0, log
    row = json.loads(subprocess.run(
        [str(binary()), "score", "--bundle", str(work / "demo"), "--predictions", str(script),
         "--split", "rl", "--json"], capture_output=True, text=True, check=True).stdout)
    want = {"overall": row["overall"], **{f"track.{t}": v for t, v in row["tracks"].items()},
            **{c: v for c, v in row["cells"].items() if v is not None}}
    assert len(want) == 17 and set(want) <= set(reported), (sorted(reported), sorted(want))
    for name, value in want.items():
        assert abs(reported[name] - value) <= 1e-9, (name, reported[name], value)
    assert 0 < reported["overall"] < 100

    # eval: the second line, against a live server: one submission, the server's row reported.
    ev = [{"item": i["id"], "output": "<answer>B</answer>"} for i in by_split["eval"]]
    script = tmp_path / "eval.jsonl"
    script.write_text("".join(json.dumps(r) + "\n" for r in ev))
    full = rl_argv[:rl_argv.index("--tasks")] + eval_argv[eval_argv.index("--tasks"):] \
        + rl_argv[rl_argv.index("--tasks") + 2:]
    assert eval_argv[:2] == ["lmms-eval", "..."], eval_argv
    server = Server(tmp_path / "server")
    server.cli("import", work / "demo")
    token = server.cli("team", "create", "lmms-eval-cli")
    server.start()
    try:
        # A wrong token: a non-zero exit, no results file, the completions kept to submit later.
        wrong = {**env, **eval_env, "CHRONOGRAPH_SERVER": server.http, "CHRONOGRAPH_TOKEN": "cgt_wrong"}
        failed = tmp_path / "failed"
        failed.mkdir()
        done = lmms_run(substitute(full, script, failed / "results"), wrong, failed)
        assert done.returncode != 0, done.stdout[-2000:]
        assert not list((failed / "results").rglob("*_results.json"))
        kept = list(failed.glob("chronograph-eval-*.jsonl"))
        assert len(kept) == 1 and len(kept[0].read_text().splitlines()) == len(ev), kept

        right = dict(wrong, CHRONOGRAPH_TOKEN=token)
        out = tmp_path / "results-eval"
        done = lmms_run(substitute(full, script, out), right, tmp_path)
        assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
        files = list(out.glob("*_results.json"))
        assert len(files) == 1, list(out.rglob("*"))
        reported = json.loads(files[0].read_text())["results"]["chronograph_eval"]
        request = urllib.request.Request(server.http + "/api/v1/submissions?team=me",
                                         headers={"Authorization": f"Bearer {token}"})
        with urllib.request.urlopen(request, timeout=30) as reply:
            mine = json.load(reply)["submissions"]
        assert len(mine) == 1, mine
        assert abs(reported["overall,none"] - mine[0]["row"]["overall"]) <= 1e-9, (reported, mine[0])
    finally:
        server.stop()
