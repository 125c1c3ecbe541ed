"""Submits a predictions file over HTTP (chronograph_client.submit: the standard library alone)
and prints the row.

    CHRONOGRAPH_HTTP=http://127.0.0.1:8080 CHRONOGRAPH_TOKEN=cgt_... \\
        python3 submit_http.py BENCHMARK predictions.jsonl "model name" [split] [coord_mode]
"""

import json
import sys

from chronograph_client import SubmissionError, submit


def main():
    benchmark, path, model = sys.argv[1:4]
    split = sys.argv[4] if len(sys.argv) > 4 else "eval"
    coord_mode = sys.argv[5] if len(sys.argv) > 5 else "norm01"
    predictions = [json.loads(line) for line in open(path) if line.strip()]
    try:
        reply = submit(benchmark, predictions, model, split, coord_mode)
    except SubmissionError as e:
        sys.exit(str(e))
    print(json.dumps({"id": reply["id"], "row": reply["row"]}))


if __name__ == "__main__":
    main()
