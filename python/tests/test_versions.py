"""Rewards do not move under a running trainer: importing a second version of the benchmark and a
second benchmark changes no reward of a bare or pinned label until `chronograph benchmark
promote`, and every reply names the version and the metric fingerprint that scored it."""

import json
import logging
import shutil
import time

import pytest

from chronograph_client import RewardClient, get_reward
from conftest import CASE, Server, assert_close

CHANGED = "it00232"  # multiple choice, answered right in predictions-rl.jsonl (reward 1.0)


def bundle_copy(dest, version=None, benchmark=None, item_prefix=None, change_answer=None):
    shutil.copytree(CASE / "bundle", dest)
    meta = json.loads((dest / "benchmark.json").read_text())
    if version:
        meta["version"] = version
    if benchmark:
        meta["id"] = benchmark
    (dest / "benchmark.json").write_text(json.dumps(meta))
    items = [json.loads(line) for line in open(dest / "items.jsonl")]
    for item in items:
        if change_answer and item["id"] == change_answer:
            item["answer"] = next(c for c in "ABCD" if c != item["answer"])
        if item_prefix:
            item["id"] = item_prefix + item["id"]
    (dest / "items.jsonl").write_text("".join(json.dumps(i) + "\n" for i in items))
    return dest


@pytest.fixture
def versioned(tmp_path):
    s = Server(tmp_path / "server")
    s.cli("import", "--allow-shared-scenes", CASE / "bundle")
    s.cli("team", "create", "versions")
    s.reward_token = s.cli("token", "create", "versions", "--scope", "reward")
    s.start()
    yield s
    s.stop()


def test_imports_change_nothing_until_promote(versioned, tmp_path, rollouts, expected, caplog):
    s = versioned
    batch = [(i, c) for i, c in rollouts if i == CHANGED] + rollouts[:6]
    url = f"{s.http}/get_reward?token={s.reward_token}"
    bare = RewardClient(s.grpc, s.reward_token, "cgtest")
    pinned = RewardClient(s.grpc, s.reward_token, "cgtest@1.0")

    def http(labels):
        return get_reward([c for _, c in batch], [], labels, url=url)

    def check(result, version, changed_reward=None):
        assert result.version == version, f"scored by {result.version!r}, expected {version}"
        assert result.fingerprint, "the reply names no fingerprint"
        for r in result:
            want = changed_reward if (r.item == CHANGED and changed_reward is not None) else expected[r.item]["reward"]
            assert_close(r.reward, want, f"{r.item} under {version}")

    check(bare.score(batch), "1.0")
    check(pinned.score(batch), "1.0")
    before = http([i for i, _ in batch])
    assert before["versions"]["cgtest"]["version"] == "1.0"

    s.cli("import", "--allow-shared-scenes", bundle_copy(tmp_path / "v2", version="2.0", change_answer=CHANGED))
    s.cli("import", "--allow-shared-scenes", bundle_copy(tmp_path / "other", benchmark="cgother", item_prefix="o"))
    with caplog.at_level(logging.INFO, logger="chronograph_client"):
        check(bare.score(batch), "1.0")
        check(pinned.score(batch), "1.0")
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], "nothing should have changed"
    after = http([i for i, _ in batch])
    assert after["rewards"] == before["rewards"], "an import changed the rewards of bare labels"
    assert after["versions"] == before["versions"], after["versions"]

    s.cli("benchmark", "promote", "cgtest", "2.0")
    # A promote by another process (here the command line) reaches the server's reward routes
    # within rewards.refresh_ms (2,000 ms by default; docs/server.md § Tokens and their scopes):
    # the bound is waited out, as a trainer's next steps would.
    time.sleep(2.5)
    with caplog.at_level(logging.WARNING, logger="chronograph_client"):
        promoted = bare.score(batch)
    check(promoted, "2.0", changed_reward=0.0)
    assert promoted.fingerprint
    assert [r for r in caplog.records if "changed from version 1.0" in r.getMessage()], \
        "the client should warn that the version changed"
    check(pinned.score(batch), "1.0")
    now = http([i for i, _ in batch])
    assert now["versions"]["cgtest"]["version"] == "2.0"
    assert_close(now["rewards"][0], 0.0, f"{CHANGED} under 2.0")
    old = http([f"cgtest@1.0/{i}" for i, _ in batch])
    assert old["rewards"] == before["rewards"] and old["versions"]["cgtest"]["version"] == "1.0"
    other = RewardClient(s.grpc, s.reward_token, "cgother").score([("o" + i, c) for i, c in batch])
    assert other.version == "1.0"
    assert [r.reward for r in other] == [r.reward for r in bare.score(batch, "cgtest@1.0")]
