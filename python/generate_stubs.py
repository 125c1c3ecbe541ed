"""Generates chronograph_client/v1/*_pb2.py and *_pb2_grpc.py from the repository's proto/ with
grpcio-tools (the version pinned in examples/python/requirements.txt), then rewrites their
imports so that they live inside chronograph_client:

    python3 python/generate_stubs.py            # writes python/chronograph_client/v1/
    python3 python/generate_stubs.py --out DIR  # writes DIR (the stub test compares the two)

The generated files are committed; python/tests/test_stubs.py regenerates them into a
temporary folder and fails if any differs from the committed ones, so they stay equal to proto/.
"""

import argparse
import pathlib
import re
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
PROTO_ROOT = HERE.parent / "proto"
DEFAULT_OUT = HERE / "chronograph_client" / "v1"
FILES = ["benchmark", "leaderboard", "reward", "submission"]


def rewrite(text):
    """`chronograph.v1` (the proto package, as protoc names the modules) becomes
    `chronograph_client.v1`, in imports and in the module names given to the protobuf builder."""
    text = re.sub(r"^from chronograph\.v1 import ", "from chronograph_client.v1 import ", text, flags=re.M)
    return re.sub(r"'chronograph\.v1\.(\w+_pb2)'", r"'chronograph_client.v1.\1'", text)


def generate(out, proto_root=PROTO_ROOT):
    """Writes the stubs of every proto file into `out`; returns the paths written."""
    from grpc_tools import protoc

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="chronograph-stubs-") as tmp:
        args = ["protoc", f"-I{proto_root}", f"--python_out={tmp}", f"--grpc_python_out={tmp}",
                *[f"chronograph/v1/{f}.proto" for f in FILES]]
        if protoc.main(args) != 0:
            raise RuntimeError("protoc failed on " + ", ".join(args[4:]))
        written = []
        for generated in sorted((pathlib.Path(tmp) / "chronograph" / "v1").glob("*.py")):
            target = out / generated.name
            target.write_bytes(rewrite(generated.read_text(encoding="utf-8")).encode("utf-8"))
            written.append(target)
    return written


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="where to write the stubs")
    args = parser.parse_args()
    for path in generate(args.out):
        print(path)


if __name__ == "__main__":
    sys.exit(main())
