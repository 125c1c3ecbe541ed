"""ChronoGraphBench as lmms-eval tasks, written by `chronograph export --format lmms-eval`.

The tasks (`chronograph_sft`, `chronograph_rl`, `chronograph_eval`, one YAML each beside this
file) read the `hf` folder this folder sits in. Each doc is an item: `doc_to_visual` gives the
protocol's media (its frames for understanding and history-conditioned planning, its image for
static-conditioned planning), `doc_to_text` the server's prompt in the style chosen at export
(or $CHRONOGRAPH_STYLE: direct, think, graph or blind, which shows no media). `process_results` keeps the completion, and the
aggregations score all of a task's completions with chronograph itself, once, and report one
metric per Table 1 cell, the three tracks and the overall score (percent):

- sft and rl: `chronograph score` against $CHRONOGRAPH_BUNDLE (the benchmark's bundle, or the
  publisher's `--eval-truth` copy; default: the folder this one sits in);
- eval: the truth never leaves the server, so the completions are submitted to it with
  `chronograph submit` ($CHRONOGRAPH_SERVER, $CHRONOGRAPH_TOKEN, $CHRONOGRAPH_MODEL), once per
  run, and the server's row is what is reported.

$CHRONOGRAPH_BIN names the binary (default: `chronograph` on PATH).
"""

import hashlib
import json
import os
import subprocess
import sys
import types

from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.dirname(HERE)
STYLE = os.environ.get("CHRONOGRAPH_STYLE", "@STYLE@")
CELLS = [@CELLS@]
TRACKS = ["understanding", "history", "static"]


def doc_to_visual(doc):
    if STYLE == "blind":
        return []
    paths = [doc["image"]] if doc["setting"] == "static" else list(doc["frames"])
    return [Image.open(os.path.join(DATA, p)).convert("RGB") for p in paths if p]


def doc_to_text(doc, lmms_eval_specific_kwargs=None):
    return doc[f"prompt_{STYLE}"]


def doc_to_target(doc):
    # Never the truth: eval rows have none, and scoring is chronograph's.
    return doc["id"]


def process_results(doc, results):
    record = {"item": doc["id"], "output": results[0] if results else "", "split": doc["split"]}
    return {metric: record for metric in ["overall", *[f"track.{t}" for t in TRACKS], *CELLS]}


def _chronograph(*args):
    binary = os.environ.get("CHRONOGRAPH_BIN", "chronograph")
    done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"chronograph {args[0]} failed: {done.stderr.strip()}")
    return done.stdout


def _split_size(split):
    import pyarrow.parquet as pq

    return pq.ParquetFile(os.path.join(DATA, "data", "items", f"{split}.parquet")).metadata.num_rows


# lmms-eval loads this file afresh for every `!function` a YAML names, so a module-level dict
# would be one per metric: the rows are kept in one module of their own instead, which every
# copy finds in sys.modules (one score or submission per set of completions, not one per metric).
_CACHE = sys.modules.get("_chronograph_lmms_eval_rows")
if _CACHE is None:
    _CACHE = types.ModuleType("_chronograph_lmms_eval_rows")
    _CACHE.rows = {}
    sys.modules[_CACHE.__name__] = _CACHE
_ROWS = _CACHE.rows


def _row(records):
    """The leaderboard row of these completions, computed once however many metrics ask.

    The completions are written to a predictions file in the working folder first
    (`chronograph-{split}-{digest}.jsonl`), and kept: a failed submission can be retried from
    it (`chronograph submit FILE --split eval ...`) without generating again. On eval, a run
    that covers only part of the split (lmms-eval's --limit) is not submitted, since it would
    spend a submission on a row whose missing items score 0, unless
    $CHRONOGRAPH_ALLOW_PARTIAL=1.
    """
    key = hashlib.sha256(json.dumps(records, sort_keys=True).encode()).hexdigest()
    if key in _ROWS:
        return _ROWS[key]
    split = records[0]["split"]
    predictions = os.path.abspath(f"chronograph-{split}-{key[:12]}.jsonl")
    with open(predictions, "w") as out:
        for r in records:
            out.write(json.dumps({"item": r["item"], "output": r["output"]}) + "\n")
    covered, size = len({r["item"] for r in records}), _split_size(split)
    if covered < size:
        message = (f"chronograph: {covered} of the {size} {split} items have a completion; "
                   "the others score 0 in the row")
        if split == "eval" and os.environ.get("CHRONOGRAPH_ALLOW_PARTIAL") != "1":
            raise RuntimeError(f"{message}. Not submitted (it would spend an eval submission); "
                               f"the completions are in {predictions}. Set "
                               "CHRONOGRAPH_ALLOW_PARTIAL=1 to submit a partial run.")
        print(message, file=sys.stderr)
    if split == "eval":
        # The server and the token come from $CHRONOGRAPH_SERVER and $CHRONOGRAPH_TOKEN, which
        # `chronograph submit` reads itself: the token never appears on a command line.
        if not os.environ.get("CHRONOGRAPH_TOKEN"):
            raise RuntimeError("chronograph: set CHRONOGRAPH_TOKEN (and CHRONOGRAPH_SERVER) to "
                               f"submit the eval completions; they are in {predictions}")
        try:
            reply = json.loads(_chronograph(
                "submit", predictions, "--split", "eval",
                "--model", os.environ.get("CHRONOGRAPH_MODEL", "lmms-eval"),
                "--prompt-style", STYLE, "--json"))
        except RuntimeError as e:
            raise RuntimeError(f"{e}\nThe completions are kept in {predictions}.") from None
        row = reply["row"]
    else:
        try:
            row = json.loads(_chronograph(
                "score", "--bundle", os.environ.get("CHRONOGRAPH_BUNDLE", DATA),
                "--predictions", predictions, "--split", split, "--json"))
        except RuntimeError as e:
            hint = ("" if os.environ.get("CHRONOGRAPH_BUNDLE") else
                    "\nSet CHRONOGRAPH_BUNDLE to the benchmark's bundle (the folder `chronograph "
                    "import` takes): this folder is the public export, which scores nothing.")
            raise RuntimeError(f"{e}{hint}\nThe completions are kept in {predictions}.") from None
    _ROWS[key] = row
    return row


def _cell(name):
    def aggregate(records):
        if not records:
            return float("nan")
        row = _row(records)
        if name == "overall":
            return row["overall"]
        if name.startswith("track."):
            return row["tracks"][name.removeprefix("track.")]
        value = row["cells"].get(name)
        return float("nan") if value is None else value
    aggregate.__name__ = "aggregate_" + name.replace(".", "_")
    return aggregate


# One aggregation per metric, named as the task YAMLs name them (`utils.aggregate_overall`, …).
for _name in ["overall", *[f"track.{t}" for t in TRACKS], *CELLS]:
    globals()["aggregate_" + _name.replace(".", "_")] = _cell(_name)
