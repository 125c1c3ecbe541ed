"""A reward-only token (`chronograph token create TEAM --scope reward`) scores, and does nothing else."""

import json

import grpc
import pytest

from chronograph_client import RewardClient, SubmissionError, get_reward, submit
from chronograph_client.v1 import leaderboard_pb2, submission_pb2, submission_pb2_grpc
from conftest import CASE, assert_close


def test_reward_token_scores(server, rollouts, expected):
    item, completion = rollouts[0]
    r = RewardClient(server.grpc, server.reward_token, "cgtest").score_one(item, completion)
    assert_close(r.reward, expected[item]["reward"], item)
    reply = get_reward([completion], [], [item], url=f"{server.http}/get_reward?token={server.reward_token}")
    assert_close(reply["rewards"][0], expected[item]["reward"], item)


def test_reward_token_cannot_submit(server):
    predictions = [json.loads(line) for line in open(CASE / "predictions.jsonl")][:5]
    with pytest.raises(SubmissionError) as err:
        submit("cgtest", predictions, "reward token", "eval", base=server.http, token=server.reward_token)
    assert err.value.status == 403, err.value


def test_reward_token_cannot_submit_over_grpc(server):
    stub = submission_pb2_grpc.SubmissionServiceStub(grpc.insecure_channel(server.grpc))
    header = submission_pb2.SubmitRequest(header=submission_pb2.SubmissionHeader(
        benchmark="cgtest", split="eval", model=leaderboard_pb2.ModelInfo(name="reward token"), public=False))
    with pytest.raises(grpc.RpcError) as err:
        stub.Submit(iter([header]), metadata=(("authorization", "Bearer " + server.reward_token),), timeout=30)
    assert err.value.code() == grpc.StatusCode.PERMISSION_DENIED, err.value


def test_team_token_still_submits(server):
    predictions = [json.loads(line) for line in open(CASE / "predictions.jsonl")]
    coord_mode = (CASE / "coord_mode").read_text().strip()
    reply = submit("cgtest", predictions, "team token", "eval", coord_mode, public=False, base=server.http,
                   token=server.token)
    assert reply["id"] and reply["row"]
