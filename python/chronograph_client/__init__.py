"""chronograph_client: the Python client of the chronograph evaluation server.

- `RewardClient`: RewardService.Score for RL trainers (batching, retries, timeouts, the version
  and metric fingerprint that scored the rewards);
- `submit`, `get_reward`: HTTP submissions and OpenRLHF's `/get_reward`, with the standard library;
- `chronograph_client.verl`: `compute_score` and `compute_score_batch` for verl;
- `chronograph_client.v1`: the generated gRPC stubs of every service.
"""

from .http import SubmissionError, get_reward, submit
from .reward import COMPONENTS, FLAT_KEYS, RewardClient, RewardError, RewardResult, ScoredBatch, channel, metadata

__version__ = "0.1.0"

__all__ = [
    "COMPONENTS",
    "FLAT_KEYS",
    "RewardClient",
    "RewardError",
    "RewardResult",
    "ScoredBatch",
    "SubmissionError",
    "channel",
    "get_reward",
    "metadata",
    "submit",
]
