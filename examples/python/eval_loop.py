"""An evaluation loop for a model team, with the standard library alone: fetch every item of a
split with its prompt (docs/protocol.md) and its media, ask the model, write its completions to
a predictions file, and submit them (only with --submit), printing the leaderboard row. Adapt
`StubModel.__call__` to your VLM; everything else stays as it is.

    CHRONOGRAPH_HTTP=http://127.0.0.1:8080 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 eval_loop.py BENCHMARK --style graph --answers answers.jsonl --model "my-vlm 7B" \\
            [--out predictions.jsonl] [--submit]

The stub model answers from a JSON Lines file of {"item": ..., "output": ...} (or "completion")
records; items it has no answer for are left out (they count as missing and score 0).

- The predictions file: the completions are always written first, to --out (default
  `predictions-BENCHMARK-SPLIT.jsonl` in the current folder), one {"item": ..., "output": ...}
  per line in the split's order. Without --submit nothing is sent: the run prints where the file
  is and how to submit it: the `chronograph submit` command with the same run conditions and
  --coord-mode (`--dry-run` first checks it at no quota), or the same command again with
  --submit.
- Nothing empty is submitted: a run whose model answered no item writes no file, sends nothing
  and exits non-zero. A run that answered fewer items than the split holds (a --limit run, or
  items the model gave no answer for) warns on stderr: "N of M items answered; missing ones
  score 0".
- The version: BENCHMARK is `id` or `id@version`. The version (the current one unless pinned) is
  resolved once at the start, and the items, prompts, media and the submission all pin it, so a
  benchmark promoted during the run cannot mix two versions.
- The run conditions go into the submission's model info: `prompt_style` (--style),
  `prompt_version` (the `version` of the prompts the server rendered, e.g.
  `chronograph-prompts-v2`; the benchmark version if it names none), `frames_protocol`
  (--frames-protocol, default `protocol`: the items' own frames, as served), and, when given,
  --reasoning-effort, --base-model, --params, --paper-url, --code-url and --notes. Only fields
  with a value are sent; each is checked against the server's limits (characters: name and
  base_model 128, prompt_style, prompt_version, reasoning_effort and params 32, frames_protocol
  64, the URLs 512, notes 2000; no control characters, except line breaks and tabs in notes)
  before any item is fetched (the prompt version once the prompts give it).

stdout is one JSON object: `items` (items shown to the model), `media` (files fetched),
`predictions`, `split_items` (the split's size), `version`, `out` (the predictions file),
`model` (the model info), `submitted`, and with --submit the submission's `id` and `row`, or
without it `submit_command`. Messages and warnings go to stderr.
"""

import argparse
import json
import os
import re
import shlex
import sys
import tempfile
import urllib.error
import urllib.parse
import urllib.request

from chronograph_client import SubmissionError, submit

BASE = os.environ.get("CHRONOGRAPH_HTTP", "http://127.0.0.1:8080").rstrip("/")

# The server's limits on the model info's fields, in characters (docs/server.md), and the flags
# that set them.
LIMITS = {"name": 128, "prompt_style": 32, "prompt_version": 32, "frames_protocol": 64,
          "reasoning_effort": 32, "base_model": 128, "params": 32, "paper_url": 512, "code_url": 512,
          "notes": 2000}
FLAGS = {"name": "--model", "prompt_style": "--style", "prompt_version": "the prompts' version",
         "frames_protocol": "--frames-protocol", "reasoning_effort": "--reasoning-effort",
         "base_model": "--base-model", "params": "--params", "paper_url": "--paper-url",
         "code_url": "--code-url", "notes": "--notes"}
MULTILINE = {"notes"}
# Control characters and bidirectional overrides, which the server refuses in model info.
REFUSED = re.compile("[\u0000-\u001f\u007f-\u009f\u202a-\u202e\u2066-\u2069]")


def get(path, raw=False):
    try:
        with urllib.request.urlopen(BASE + path) as reply:
            return reply.read() if raw else json.load(reply)
    except urllib.error.HTTPError as e:
        sys.exit(f"GET {path}: {e.code} {e.read().decode(errors='replace')}")
    except urllib.error.URLError as e:
        sys.exit(f"GET {BASE}{path}: {e.reason} (is the server at CHRONOGRAPH_HTTP={BASE}?)")


def resolve(benchmark):
    """The benchmark's id, its version (the pinned one, or the current one) and that version's
    summary (`splits`: item counts by split)."""
    bench, _, pinned = benchmark.partition("@")
    for summary in get("/api/v1/benchmarks")["benchmarks"]:
        if summary.get("id") == bench and (summary.get("version") == pinned if pinned else summary.get("current")):
            return bench, summary["version"], summary
    sys.exit(f"{benchmark}: no such benchmark{' version' if pinned else ''} on {BASE}")


def items(benchmark, version, split, limit=None):
    """Every item of the split, page by page, in items.jsonl order."""
    cursor, seen = None, 0
    while True:
        query = {"split": split, "limit": 500, "version": version}
        if cursor:
            query["cursor"] = cursor
        page = get(f"/api/v1/benchmarks/{urllib.parse.quote(benchmark)}/items?{urllib.parse.urlencode(query)}")
        for item in page["items"]:
            if limit is not None and seen >= limit:
                return
            seen += 1
            yield item
        cursor = page.get("next_cursor")
        if not cursor:
            return


def prompt(benchmark, version, item_id, style, coord_mode):
    """The item's prompt text, its media in the order the protocol shows them, and the version of
    the templates that rendered it."""
    query = urllib.parse.urlencode({"style": style, "coord_mode": coord_mode, "version": version})
    p = get(f"/api/v1/benchmarks/{urllib.parse.quote(benchmark)}/items/{urllib.parse.quote(item_id)}/prompt?{query}")
    media = []
    for m in p["media"]:
        if not m.get("url"):
            sys.exit(f"{item_id}: the server holds no file for {m.get('path')!r} (its media url is empty)")
        media.append((m["kind"], get(m["url"], raw=True)))
    return p["text"], media, p.get("version")


class StubModel:
    """Answers from a file. Replace `__call__` with a call to your model: it gets the prompt text
    and the images (PNG or JPEG bytes; frames in order at 4 FPS, or the one current image), and
    returns the completion, or None for no answer."""

    def __init__(self, answers_path):
        self.answers = {}
        if answers_path:
            for line in open(answers_path):
                if line.strip():
                    record = json.loads(line)
                    text = record.get("output", record.get("completion"))
                    if isinstance(text, str):
                        self.answers[record["item"]] = text

    def __call__(self, item_id, text, media):
        return self.answers.get(item_id)


def check_model_info(model):
    """Exits naming the flag of every field the server would refuse, before the run starts."""
    problems = []
    for field, value in model.items():
        if len(value) > LIMITS[field]:
            problems.append(f"{FLAGS[field]}: {len(value)} characters; at most {LIMITS[field]}")
        bad = REFUSED.search(value.replace("\n", "").replace("\r", "").replace("\t", "")
                             if field in MULTILINE else value)
        if bad:
            problems.append(f"{FLAGS[field]}: holds U+{ord(bad.group()):04X}, which the server refuses "
                            "(control characters and bidirectional overrides)")
    if problems:
        sys.exit("the model info would be refused:\n  " + "\n  ".join(problems))


def write_predictions(path, predictions):
    """Writes the predictions as JSON Lines, whole or not at all (a temporary file renamed)."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".predictions-", suffix=".jsonl", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            for p in predictions:
                f.write(json.dumps(p, ensure_ascii=False) + "\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", help="the benchmark: id, or id@version to pin one")
    parser.add_argument("--split", default="eval")
    parser.add_argument("--style", default="graph", choices=["direct", "think", "graph"])
    parser.add_argument("--coord-mode", default="norm01", choices=["norm01", "rel1000", "pixels"])
    parser.add_argument("--answers", help="the stub model's answers (JSON Lines)")
    parser.add_argument("--model", default="stub model", help="the model name on the leaderboard")
    parser.add_argument("--limit", type=int, help="evaluate only the first N items (a quick try)")
    parser.add_argument("--out", help="the predictions file (default predictions-BENCHMARK-SPLIT.jsonl here)")
    parser.add_argument("--submit", action="store_true",
                        help="submit the predictions (CHRONOGRAPH_TOKEN); without it, only write --out")
    conditions = parser.add_argument_group("run conditions (recorded in the submission's model info)")
    conditions.add_argument("--frames-protocol", default="protocol",
                            help="how frames were given to the model (default `protocol`: the items' own frames)")
    conditions.add_argument("--reasoning-effort", help="the reasoning effort or thinking budget, e.g. high")
    conditions.add_argument("--base-model", help="the model this one was fine-tuned from")
    conditions.add_argument("--params", help="the parameter count, e.g. 7B")
    conditions.add_argument("--paper-url", help="a link to the paper that reports the model")
    conditions.add_argument("--code-url", help="a link to the code that produced the run")
    conditions.add_argument("--notes", help="anything else about the run")
    args = parser.parse_args()

    if args.limit is not None and args.limit < 1:
        sys.exit(f"--limit must be at least 1, not {args.limit}")
    token = os.environ.get("CHRONOGRAPH_TOKEN")
    if args.submit and not token:
        sys.exit("--submit needs the team token in CHRONOGRAPH_TOKEN (`chronograph team create NAME` prints one)")
    bench, version, summary = resolve(args.benchmark)
    out = args.out or "predictions-" + re.sub(r"[^A-Za-z0-9._-]", "_", f"{bench}-{args.split}") + ".jsonl"
    if not os.path.isdir(os.path.dirname(os.path.abspath(out))):
        sys.exit(f"--out {out}: no such folder")
    # The run conditions; prompt_version is filled in from the prompts the server renders.
    info = {"name": args.model, "prompt_style": args.style, "frames_protocol": args.frames_protocol,
            "reasoning_effort": args.reasoning_effort, "base_model": args.base_model, "params": args.params,
            "paper_url": args.paper_url, "code_url": args.code_url, "notes": args.notes}
    check_model_info({k: v for k, v in info.items() if v})

    model = StubModel(args.answers)
    predictions, shown, frames, prompt_versions = [], 0, 0, []
    for item in items(bench, version, args.split, args.limit):
        text, media, prompt_version = prompt(bench, version, item["id"], args.style, args.coord_mode)
        shown += 1
        frames += len(media)
        if prompt_version and prompt_version not in prompt_versions:
            prompt_versions.append(prompt_version)
        completion = model(item["id"], text, media)
        if completion is not None:
            predictions.append({"item": item["id"], "output": completion})
    split_items = (summary.get("splits") or {}).get(args.split, shown)

    if not predictions:
        sys.exit(f"the model answered none of the {shown} items shown ({split_items} in {bench}@{version} "
                 f"{args.split}): nothing written, nothing submitted")
    if len(predictions) < split_items:
        print(f"warning: {len(predictions)} of {split_items} items answered; missing ones score 0",
              file=sys.stderr)
    if len(prompt_versions) > 1:
        print(f"warning: the prompts were rendered by several template versions ({', '.join(prompt_versions)}); "
              f"recording {prompt_versions[0]}", file=sys.stderr)
    info["prompt_version"] = prompt_versions[0] if prompt_versions else version
    info = {k: v for k, v in info.items() if v}

    write_predictions(out, predictions)
    check_model_info(info)  # the prompt version, now known (the rest was checked at the start)
    result = {"items": shown, "media": frames, "predictions": len(predictions), "split_items": split_items,
              "version": version, "out": out, "model": info}
    if not args.submit:
        # `chronograph submit` takes the token from CHRONOGRAPH_TOKEN, and the run conditions
        # and coordinates as flags: the command records what --submit would.
        flags = ["chronograph", "submit", "--server", BASE, "--benchmark", f"{args.benchmark.split('@')[0]}@{version}",
                 "--split", args.split, "--coord-mode", args.coord_mode]
        for key, value in info.items():
            if key != "name":
                flags += ["--" + key.replace("_", "-"), value]
        command = shlex.join(flags + ["--model", args.model, out])
        print(f"wrote {len(predictions)} predictions to {out}; nothing was submitted. To submit them "
              f"(with CHRONOGRAPH_TOKEN set):\n  {command} --dry-run\n  {command}\n"
              f"or run this command again with --submit.", file=sys.stderr)
        print(json.dumps(dict(result, submitted=False, submit_command=command)))
        return
    try:
        reply = submit(bench, predictions, info, args.split, args.coord_mode, version=version, token=token)
    except SubmissionError as e:
        sys.exit(f"{e}\n(the predictions are kept in {out})")
    print(json.dumps(dict(result, submitted=True, id=reply["id"], row=reply["row"])))


if __name__ == "__main__":
    main()
