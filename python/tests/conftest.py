"""The fixtures of the chronograph_client tests: a real `chronograph serve` (the binary from
CHRONOGRAPH_BIN, default target/debug/chronograph of the repository) on free ports over a
temporary database with tests/conformance/case-101 imported (benchmark `cgtest`), a team token,
a reward-only token, and the case's rl completions with their expected rewards."""

import json
import os
import pathlib
import queue
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CASE = ROOT / "tests" / "conformance" / "case-101"
PYTHON = ROOT / "python"
EXAMPLES = ROOT / "examples" / "python"


def binary():
    path = pathlib.Path(os.environ.get("CHRONOGRAPH_BIN", "target/debug/chronograph"))
    if not path.is_absolute():
        path = path if path.exists() else ROOT / path
    if not path.exists():
        pytest.exit(f"no chronograph binary at {path}: build it (cargo build --locked --bin chronograph) "
                    "or set CHRONOGRAPH_BIN", returncode=3)
    return path.resolve()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A `chronograph serve` over its own database; `cli(...)` runs another command on that database."""

    def __init__(self, work, grpc_addr="127.0.0.1:0"):
        self.work = pathlib.Path(work)
        self.work.mkdir(parents=True, exist_ok=True)
        # The built-in defaults: an empty file (a --config naming no file is refused).
        self.config = self.work / "defaults.toml"
        self.config.write_text("")
        self.env = dict(os.environ, CHRONOGRAPH__DATABASE__PATH=str(self.work / "cg.db"),
                        CHRONOGRAPH__MEDIA__ROOT=str(self.work / "media"),
                        CHRONOGRAPH__SERVER__HTTP_ADDR="127.0.0.1:0", CHRONOGRAPH__SERVER__GRPC_ADDR=grpc_addr,
                        CHRONOGRAPH__DEMO__LOAD="false", CHRONOGRAPH__LOG__LEVEL="warn")
        self.bin = binary()
        self.process = None
        self.http = self.grpc = None

    def cli(self, *args):
        done = subprocess.run([str(self.bin), "--config", str(self.config), *map(str, args)],
                              env=self.env, capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            raise AssertionError(f"chronograph {' '.join(map(str, args))} exited {done.returncode}:\n"
                                 f"{done.stdout}{done.stderr}")
        return done.stdout.strip()

    def start(self, timeout=60):
        self.log = open(self.work / "server.log", "w")
        self.process = subprocess.Popen([str(self.bin), "--config", str(self.config), "serve"],
                                        env=self.env, stdout=subprocess.PIPE, stderr=self.log, text=True)
        lines = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in self.process.stdout], daemon=True).start()
        deadline = time.monotonic() + timeout
        while self.http is None or self.grpc is None:
            try:
                line = lines.get(timeout=max(0.1, deadline - time.monotonic())).strip()
            except queue.Empty:
                self.stop()
                raise AssertionError(f"chronograph serve did not print its addresses in {timeout} s: "
                                     f"{(self.work / 'server.log').read_text()[-2000:]}")
            if line.startswith("listening on "):
                self.http = line.removeprefix("listening on ")
                if not self.http.startswith("http"):
                    self.http = "http://" + self.http
            elif line.startswith("grpc on "):
                self.grpc = line.removeprefix("grpc on ").removeprefix("http://")
        return self

    def stop(self):
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def get(self, path):
        with urllib.request.urlopen(self.http + path, timeout=30) as reply:
            return json.load(reply)


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("chronograph"))
    s.cli("import", "--allow-shared-scenes", CASE / "bundle")
    s.token = s.cli("team", "create", "pytest")
    s.reward_token = s.cli("token", "create", "pytest", "--scope", "reward")
    assert s.reward_token and len(s.reward_token.split()) == 1, \
        f"`token create --scope reward` should print the token alone, printed {s.reward_token!r}"
    s.start()
    yield s
    s.stop()


@pytest.fixture(scope="session")
def expected():
    """item -> its line of expected-rl.jsonl."""
    return {e["item"]: e for e in map(json.loads, open(CASE / "expected-rl.jsonl"))}


@pytest.fixture(scope="session")
def rollouts():
    """The case's rl completions (those given as text) as (item, completion), in file order."""
    return [(p["item"], p["output"]) for p in map(json.loads, open(CASE / "predictions-rl.jsonl"))
            if isinstance(p.get("output"), str)]


def flat_expected(e):
    """An expected-rl.jsonl line as the flat dict of chronograph_client (0.0 where not applicable)."""
    from chronograph_client import COMPONENTS

    out = {"score": e["reward"], "answer": e["answer"], "format": e["format"] or 0.0, "graph": e["graph"] or 0.0,
           "parsed": 1.0 if e["parsed"] else 0.0}
    components = e.get("components") or {}
    out.update({k: components.get(k) or 0.0 for k in COMPONENTS})
    return out


def assert_close(got, want, what, tol=1e-12):
    assert abs(float(got) - float(want)) <= tol, f"{what}: {got!r} != {want!r}"


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
