"""The committed gRPC stubs equal what proto/ generates (python/generate_stubs.py, with the
grpcio-tools pinned in examples/python/requirements.txt)."""

import importlib.metadata
import importlib.util
import pathlib
import re

from conftest import EXAMPLES, PYTHON, ROOT

COMMITTED = PYTHON / "chronograph_client" / "v1"


def _generator():
    spec = importlib.util.spec_from_file_location("generate_stubs", PYTHON / "generate_stubs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pinned(name):
    for line in open(EXAMPLES / "requirements.txt"):
        m = re.match(rf"^{re.escape(name)}==(\S+)", line.strip())
        if m:
            return m.group(1)
    raise AssertionError(f"{name} is not pinned in examples/python/requirements.txt")


def test_grpcio_tools_is_the_pinned_one():
    want, got = _pinned("grpcio-tools"), importlib.metadata.version("grpcio-tools")
    assert got == want, (f"grpcio-tools {got} is installed, the stubs are generated with {want} "
                         "(pip install -r examples/python/requirements.txt)")


def test_committed_stubs_equal_proto(tmp_path):
    written = _generator().generate(tmp_path, ROOT / "proto")
    names = sorted(p.name for p in written)
    protos = sorted(p.stem for p in (ROOT / "proto" / "chronograph" / "v1").glob("*.proto"))
    assert names == sorted([f"{p}_pb2.py" for p in protos] + [f"{p}_pb2_grpc.py" for p in protos])
    committed = sorted(p.name for p in COMMITTED.glob("*_pb2*.py"))
    assert committed == names, f"committed stubs {committed}, proto/ generates {names}"
    stale = [n for n in names if (tmp_path / n).read_bytes() != (COMMITTED / n).read_bytes()]
    assert not stale, (f"python/chronograph_client/v1/{stale} differ from what proto/ generates: "
                       "run python3 python/generate_stubs.py")


def test_imports_live_inside_the_package():
    for path in COMMITTED.glob("*_pb2*.py"):
        text = path.read_text()
        assert not re.search(r"^(from|import) chronograph\.v1\b", text, re.M), f"{path.name} imports chronograph.v1"


def test_installed_package_has_the_committed_stubs():
    import chronograph_client.v1 as v1

    installed = pathlib.Path(v1.__file__).parent
    if installed.resolve() == COMMITTED.resolve():
        return
    stale = [p.name for p in COMMITTED.glob("*_pb2*.py")
             if not (installed / p.name).exists() or (installed / p.name).read_bytes() != p.read_bytes()]
    assert not stale, f"the installed chronograph_client ({installed}) is stale in {stale}: pip install ./python"


def test_stubs_import_and_carry_the_version_fields():
    from chronograph_client.v1 import benchmark_pb2, leaderboard_pb2, reward_pb2, reward_pb2_grpc, submission_pb2

    assert {"benchmark", "version", "fingerprint"} <= set(reward_pb2.ScoreResponse.DESCRIPTOR.fields_by_name)
    assert "version" in reward_pb2.ScoreRequest.DESCRIPTOR.fields_by_name
    assert reward_pb2_grpc.RewardServiceStub
    for module in (benchmark_pb2, leaderboard_pb2, submission_pb2):
        assert module.DESCRIPTOR.package == "chronograph.v1"
