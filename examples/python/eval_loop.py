"""An evaluation loop for a model team, with the standard library alone: fetch every item of a
split with its prompt (docs/protocol.md) and its media, ask the model, submit the completions,
print the leaderboard row. Adapt `model()` to your VLM; everything else stays as it is.

    CHRONOGRAPH_HTTP=http://127.0.0.1:8080 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 eval_loop.py BENCHMARK --style graph --answers answers.jsonl --model "my-vlm 7B"

The stub model answers from a JSON Lines file of {"item": ..., "output": ...} (or "completion")
records; items it has no answer for are left out of the submission (they count as missing).
"""

import argparse
import json
import os
import sys
import urllib.error
import urllib.parse
import urllib.request

from chronograph_client import SubmissionError, submit

BASE = os.environ.get("CHRONOGRAPH_HTTP", "http://127.0.0.1:8080").rstrip("/")


def get(path, raw=False):
    try:
        with urllib.request.urlopen(BASE + path) as reply:
            return reply.read() if raw else json.load(reply)
    except urllib.error.HTTPError as e:
        sys.exit(f"GET {path}: {e.code} {e.read().decode(errors='replace')}")


def items(benchmark, split, limit=None):
    """Every item of the split, page by page, in items.jsonl order."""
    cursor, seen = None, 0
    while True:
        query = {"split": split, "limit": 500}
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


def prompt(benchmark, item_id, style, coord_mode):
    """The item's prompt text and its media, in the order the protocol shows them."""
    query = urllib.parse.urlencode({"style": style, "coord_mode": coord_mode})
    p = get(f"/api/v1/benchmarks/{urllib.parse.quote(benchmark)}/items/{urllib.parse.quote(item_id)}/prompt?{query}")
    media = [(m["kind"], get(m["url"], raw=True)) for m in p["media"]]
    return p["text"], media


class StubModel:
    """Answers from a file. Replace `__call__` with a call to your model: it gets the prompt text
    and the images (PNG or JPEG bytes; frames in order at 4 FPS, or the one current image)."""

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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("benchmark")
    parser.add_argument("--split", default="eval")
    parser.add_argument("--style", default="graph", choices=["direct", "think", "graph"])
    parser.add_argument("--coord-mode", default="norm01", choices=["norm01", "rel1000", "pixels"])
    parser.add_argument("--answers", help="the stub model's answers (JSON Lines)")
    parser.add_argument("--model", default="stub model", help="the model name on the leaderboard")
    parser.add_argument("--limit", type=int, help="evaluate only the first N items (a quick try)")
    args = parser.parse_args()

    model = StubModel(args.answers)
    predictions, shown, frames = [], 0, 0
    for item in items(args.benchmark, args.split, args.limit):
        text, media = prompt(args.benchmark, item["id"], args.style, args.coord_mode)
        shown += 1
        frames += len(media)
        completion = model(item["id"], text, media)
        if completion is not None:
            predictions.append({"item": item["id"], "output": completion})
    try:
        reply = submit(args.benchmark, predictions, args.model, args.split, args.coord_mode)
    except SubmissionError as e:
        sys.exit(str(e))
    print(json.dumps({"items": shown, "media": frames, "predictions": len(predictions),
                      "id": reply["id"], "row": reply["row"]}))


if __name__ == "__main__":
    main()
