"""Submits a predictions file over HTTP with the standard library alone and prints the row.

    CHRONOGRAPH_HTTP=http://127.0.0.1:8080 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 submit_http.py BENCHMARK predictions.jsonl "model name" [split] [coord_mode]
"""

import json
import os
import sys
import urllib.error
import urllib.request


def submit(benchmark, predictions, model, split="eval", coord_mode="norm01", public=True):
    base = os.environ.get("CHRONOGRAPH_HTTP", "http://127.0.0.1:8080")
    body = json.dumps({"split": split, "model": {"name": model}, "coord_mode": coord_mode,
                       "public": public, "predictions": predictions}).encode()
    request = urllib.request.Request(
        f"{base}/api/v1/benchmarks/{benchmark}/submissions", data=body, method="POST",
        headers={"Content-Type": "application/json", "Authorization": "Bearer " + os.environ["CHRONOGRAPH_TOKEN"]})
    try:
        with urllib.request.urlopen(request) as reply:
            return json.load(reply)
    except urllib.error.HTTPError as e:
        error = json.load(e)["error"]
        sys.exit(f"refused ({e.code} {error['code']}): {error['message']} {error['details']}")


def main():
    benchmark, path, model = sys.argv[1:4]
    split = sys.argv[4] if len(sys.argv) > 4 else "eval"
    coord_mode = sys.argv[5] if len(sys.argv) > 5 else "norm01"
    predictions = [json.loads(line) for line in open(path) if line.strip()]
    reply = submit(benchmark, predictions, model, split, coord_mode)
    print(json.dumps({"id": reply["id"], "row": reply["row"]}))


if __name__ == "__main__":
    main()
