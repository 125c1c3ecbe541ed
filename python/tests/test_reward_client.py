"""RewardClient against the real server: the rewards of case-101's rl completions, batching, the
version and fingerprint of every reply, retries (and what is never retried)."""

import logging
import threading
import time

import grpc
import pytest

from chronograph_client import FLAT_KEYS, RewardClient, RewardError
from conftest import CASE, Server, assert_close, flat_expected, free_port


def test_rewards_equal_expected(server, rollouts, expected):
    with RewardClient(server.grpc, server.reward_token, "cgtest") as client:
        batch = client.score(rollouts)
    assert [r.item for r in batch] == [item for item, _ in rollouts], "rewards out of request order"
    for r in batch:
        e = expected[r.item]
        assert_close(r.reward, e["reward"], f"{r.item} reward")
        assert_close(r.answer, e["answer"], f"{r.item} answer")
        assert r.parsed == e["parsed"], r.item
        for name in ("format", "graph"):
            if e[name] is None:
                assert getattr(r, name) is None, f"{r.item}: {name} should be absent"
            else:
                assert_close(getattr(r, name), e[name], f"{r.item} {name}")
        want = {k: v for k, v in (e.get("components") or {}).items() if v is not None}
        assert set(r.components) == set(want), f"{r.item}: components {sorted(r.components)} != {sorted(want)}"
        for k, v in want.items():
            assert_close(r.components[k], v, f"{r.item} {k}")
        flat = r.flat()
        assert tuple(flat) == FLAT_KEYS and all(type(v) is float for v in flat.values())
        for k, v in flat_expected(e).items():
            assert_close(flat[k], v, f"{r.item} flat {k}")
    # the items differ in which components apply: that is what the flat dict must absorb
    assert len({frozenset(r.components) for r in batch}) >= 3


def test_reply_names_version_and_fingerprint(server, rollouts, caplog):
    client = RewardClient(server.grpc, server.reward_token, "cgtest")
    with caplog.at_level(logging.INFO, logger="chronograph_client"):
        first = client.score(rollouts[:3])
        second = client.score(rollouts[3:6])
    assert first.version == "1.0", f"ScoreResponse.version is {first.version!r}: the server does not name it yet"
    assert first.fingerprint, "ScoreResponse.fingerprint is empty: the server does not name it yet"
    assert first.benchmark == "cgtest"
    assert (second.version, second.fingerprint) == (first.version, first.fingerprint)
    assert client.served == {"cgtest": ("1.0", first.fingerprint)}
    seen = [r for r in caplog.records if r.name == "chronograph_client" and first.fingerprint in r.getMessage()]
    assert len(seen) == 1 and seen[0].levelno == logging.INFO, [r.getMessage() for r in caplog.records]
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    client.close()


def test_pinned_version(server, rollouts, expected):
    client = RewardClient(server.grpc, server.reward_token, "cgtest@1.0")
    batch = client.score(rollouts[:5])
    assert batch.version == "1.0"
    for r in batch:
        assert_close(r.reward, expected[r.item]["reward"], r.item)
    with pytest.raises(RewardError) as err:
        client.score(rollouts[:1], "cgtest@9.9")
    assert err.value.code == grpc.StatusCode.NOT_FOUND, err.value
    assert err.value.attempts == 1 and client.retries == 0
    client.close()


def test_split_batches_give_the_same_rewards(server, rollouts, expected):
    client = RewardClient(server.grpc, server.reward_token, "cgtest", max_batch=7)
    batch = client.score(rollouts)
    assert client.requests == -(-len(rollouts) // 7)
    assert [r.item for r in batch] == [i for i, _ in rollouts]
    for r in batch:
        assert_close(r.reward, expected[r.item]["reward"], r.item)
    tiny = RewardClient(server.grpc, server.reward_token, "cgtest", max_request_bytes=1)
    assert [r.reward for r in tiny.score(rollouts[:4])] == [r.reward for r in batch[:4]]
    assert tiny.requests == 4


def test_unknown_item_is_not_retried(server, rollouts):
    client = RewardClient(server.grpc, server.reward_token, "cgtest", max_attempts=5, backoff=0.5)
    started = time.monotonic()
    with pytest.raises(RewardError) as err:
        client.score([rollouts[0], ("no-such-item", "<answer>A</answer>")])
    assert err.value.code == grpc.StatusCode.NOT_FOUND
    assert "no-such-item" in err.value.details
    assert err.value.attempts == 1 and client.retries == 0 and client.requests == 1
    assert time.monotonic() - started < 2


def _eval_item():
    import json

    evals = {s["id"] for s in map(json.loads, open(CASE / "bundle" / "samples.jsonl")) if s["split"] == "eval"}
    for item in map(json.loads, open(CASE / "bundle" / "items.jsonl")):
        if item["sample"] in evals:
            return item["id"]
    pytest.fail("case-101 has no eval item")


def test_eval_item_and_bad_token_are_not_retried(server):
    client = RewardClient(server.grpc, server.reward_token, "cgtest", max_attempts=5)
    with pytest.raises(RewardError) as err:
        client.score([(_eval_item(), "<answer>A</answer>")])
    assert err.value.code == grpc.StatusCode.PERMISSION_DENIED and client.retries == 0
    bad = RewardClient(server.grpc, "cgt_not_a_token", "cgtest", max_attempts=5)
    with pytest.raises(RewardError) as err:
        bad.score([("it00004", "<answer>A</answer>")])
    assert err.value.code == grpc.StatusCode.UNAUTHENTICATED and bad.retries == 0


def test_nothing_listening_is_retried_then_fails(caplog):
    port = free_port()
    client = RewardClient(f"127.0.0.1:{port}", "cgt_x", "cgtest", max_attempts=4, backoff=0.05, max_backoff=0.2,
                          timeout=5)
    started = time.monotonic()
    with caplog.at_level(logging.WARNING, logger="chronograph_client"), pytest.raises(RewardError) as err:
        client.score([("it00004", "<answer>A</answer>")])
    assert err.value.code == grpc.StatusCode.UNAVAILABLE
    assert err.value.attempts == 4 and client.retries == 3 and client.requests == 4
    assert time.monotonic() - started < 10
    assert len([r for r in caplog.records if "UNAVAILABLE" in r.getMessage()]) == 3


def test_server_not_up_yet(tmp_path, rollouts, expected):
    """A trainer started before the server: the client retries until the server is up."""
    port = free_port()
    late = Server(tmp_path / "late", grpc_addr=f"127.0.0.1:{port}")
    late.cli("import", "--allow-shared-scenes", CASE / "bundle")
    late.cli("team", "create", "late")
    token = late.cli("token", "create", "late", "--scope", "reward")
    client = RewardClient(f"127.0.0.1:{port}", token, "cgtest", max_attempts=12, backoff=0.2, max_backoff=1.0)
    starter = threading.Timer(1.0, late.start)
    starter.start()
    try:
        batch = client.score(rollouts[:3])
        assert client.retries >= 1, "the first call should have found no server"
        for r in batch:
            assert_close(r.reward, expected[r.item]["reward"], r.item)
    finally:
        starter.join()
        late.stop()
