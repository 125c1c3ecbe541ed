"""ChronoGraphBench in VLMEvalKit, written by `chronograph export --format vlmevalkit`.

Put the TSV files of this folder in $LMUData (or point LMUData here), and this file where
VLMEvalKit can import it, then register the class (docs/research.md § VLMEvalKit):

    from chronograph_vlmeval import ChronoGraphBench
    dataset = ChronoGraphBench("ChronoGraphBench_rl")

The rows carry the server's prompt (`prompt`, in the style the export was made with) and the
protocol's media, so `build_prompt` gives the model exactly what the server would. `evaluate`
scores with chronograph itself, never with a copy of its metrics:

- open splits (sft, rl): `chronograph score` against the bundle in $CHRONOGRAPH_BUNDLE;
- eval: the truth never leaves the server, so the predictions are submitted to it with
  `chronograph submit` ($CHRONOGRAPH_SERVER, $CHRONOGRAPH_TOKEN, $CHRONOGRAPH_MODEL), and the
  server's row is returned.

$CHRONOGRAPH_BIN names the binary (default: `chronograph` on PATH).
"""

import json
import os
import os.path as osp
import subprocess
import tempfile

from vlmeval.dataset.image_base import ImageBaseDataset
from vlmeval.smp import LMUDataRoot, load

STYLE = "@STYLE@"


def _chronograph(*args):
    binary = os.environ.get("CHRONOGRAPH_BIN", "chronograph")
    done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"chronograph {args[0]} failed: {done.stderr.strip()}")
    return done.stdout


class ChronoGraphBench(ImageBaseDataset):
    TYPE = "VQA"
    MODALITY = "IMAGE"
    DATASET_URL = {@DATASETS@}
    DATASET_MD5 = {}

    def load_data(self, dataset):
        return load(osp.join(LMUDataRoot(), f"{dataset}.tsv"))

    def build_prompt(self, line):
        if isinstance(line, int):
            line = self.data.iloc[line]
        messages = [dict(type="image", value=path) for path in self.dump_image(line)]
        messages.append(dict(type="text", value=line["prompt"]))
        return messages

    def evaluate(self, eval_file, **judge_kwargs):
        data = load(eval_file)
        split = str(data["split"].iloc[0])
        with tempfile.NamedTemporaryFile("w", suffix=".jsonl", delete=False) as out:
            for _, row in data.iterrows():
                prediction = row["prediction"]
                text = "" if prediction is None or prediction != prediction else str(prediction)
                out.write(json.dumps({"item": str(row["item"]), "output": text}) + "\n")
            predictions = out.name
        try:
            if split == "eval":
                reply = _chronograph(
                    "submit", predictions, "--server", os.environ["CHRONOGRAPH_SERVER"],
                    "--token", os.environ["CHRONOGRAPH_TOKEN"], "--split", "eval",
                    "--model", os.environ.get("CHRONOGRAPH_MODEL", "vlmevalkit"),
                    "--prompt-style", STYLE, "--json")
            else:
                reply = _chronograph(
                    "score", "--bundle", os.environ["CHRONOGRAPH_BUNDLE"], "--predictions",
                    predictions, "--split", split, "--json")
        finally:
            os.unlink(predictions)
        row = json.loads(reply)
        row = row.get("row", row)
        # One metric per Table 1 cell, the three tracks and the overall score (percent).
        result = {cell: value for cell, value in row["cells"].items()}
        result.update({f"track.{t}": v for t, v in row["tracks"].items()})
        result["overall"] = row["overall"]
        return result
