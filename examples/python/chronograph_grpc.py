"""Stubs for chronograph.v1, generated from the repository's proto/ at run time with
grpcio-tools (no generated code is committed), and a channel with the team's token."""

import importlib
import os
import pathlib
import sys
import tempfile

import grpc

PROTO_ROOT = pathlib.Path(__file__).resolve().parents[2] / "proto"
_OUT = pathlib.Path(tempfile.mkdtemp(prefix="chronograph-stubs-"))


def _generate():
    from grpc_tools import protoc

    files = sorted(str(p.relative_to(PROTO_ROOT)) for p in (PROTO_ROOT / "chronograph" / "v1").glob("*.proto"))
    args = ["protoc", f"-I{PROTO_ROOT}", f"--python_out={_OUT}", f"--grpc_python_out={_OUT}", *files]
    if protoc.main(args) != 0:
        raise RuntimeError("protoc failed on " + ", ".join(files))
    sys.path.insert(0, str(_OUT))


_generate()
reward_pb2 = importlib.import_module("chronograph.v1.reward_pb2")
reward_pb2_grpc = importlib.import_module("chronograph.v1.reward_pb2_grpc")


def channel(address=None):
    """A channel to the server's gRPC address (`CHRONOGRAPH_GRPC`, default 127.0.0.1:50051)."""
    return grpc.insecure_channel(address or os.environ.get("CHRONOGRAPH_GRPC", "127.0.0.1:50051"))


def metadata(token=None):
    """The call metadata carrying the team token (`CHRONOGRAPH_TOKEN`)."""
    return (("authorization", "Bearer " + (token or os.environ["CHRONOGRAPH_TOKEN"])),)
