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

import base64
import json
import os
import os.path as osp
import subprocess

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

    def dump_image(self, line):
        """The row's images under their own names (`image_path`: the content digest and
        extension), byte for byte: never re-encoded (VLMEvalKit's default saves a single image
        as `{index}.jpg`, which would show the model other pixels than the server does)."""
        if "image" not in line:
            return []
        images, names = line["image"], line["image_path"]
        if not isinstance(images, list):
            images, names = [images], [names]
        os.makedirs(self.img_root, exist_ok=True)
        paths = []
        for image, name in zip(images, names):
            path = osp.join(self.img_root, name)
            if not osp.exists(path):
                with open(path, "wb") as out:
                    out.write(base64.b64decode(image))
            paths.append(path)
        return paths

    def build_prompt(self, line):
        if isinstance(line, int):
            line = self.data.iloc[line]
        messages = [dict(type="image", value=path) for path in self.dump_image(line)]
        messages.append(dict(type="text", value=line["prompt"]))
        return messages

    def evaluate(self, eval_file, **judge_kwargs):
        data = load(eval_file)
        split = str(data["split"].iloc[0])
        # Kept in the working folder: a failed submission can be retried from it.
        predictions = osp.abspath(f"chronograph-{split}-predictions.jsonl")
        with open(predictions, "w") as out:
            for _, row in data.iterrows():
                prediction = row["prediction"]
                text = "" if prediction is None or prediction != prediction else str(prediction)
                out.write(json.dumps({"item": str(row["item"]), "output": text}) + "\n")
        if split == "eval":
            # $CHRONOGRAPH_SERVER and $CHRONOGRAPH_TOKEN are read by `chronograph submit`
            # itself: the token never appears on a command line.
            if not os.environ.get("CHRONOGRAPH_TOKEN"):
                raise RuntimeError("set CHRONOGRAPH_TOKEN (and CHRONOGRAPH_SERVER) to submit the "
                                   f"eval predictions; they are in {predictions}")
            reply = _chronograph(
                "submit", predictions, "--split", "eval",
                "--model", os.environ.get("CHRONOGRAPH_MODEL", "vlmevalkit"),
                "--prompt-style", STYLE, "--json")
        else:
            reply = _chronograph(
                "score", "--bundle", os.environ["CHRONOGRAPH_BUNDLE"], "--predictions",
                predictions, "--split", split, "--json")
        row = json.loads(reply)
        row = row.get("row", row)
        # One metric per Table 1 cell, the three tracks and the overall score (percent).
        result = {cell: value for cell, value in row["cells"].items()}
        result.update({f"track.{t}": v for t, v in row["tracks"].items()})
        result["overall"] = row["overall"]
        return result
