"""RewardClient: chronograph's RewardService.Score for RL trainers.

    from chronograph_client import RewardClient

    client = RewardClient()                     # CHRONOGRAPH_GRPC, CHRONOGRAPH_TOKEN, CHRONOGRAPH_BENCHMARK
    batch = client.score([("it00004", completion), ...])
    batch[0].reward, batch[0].flat(), batch.version, batch.fingerprint

- Batching: a batch is sent in requests of at most `max_batch` rollouts and `max_request_bytes`
  bytes of text, in order; the rewards come back in request order.
- Retries: UNAVAILABLE, RESOURCE_EXHAUSTED and DEADLINE_EXCEEDED are retried with exponential
  backoff and jitter (a `retry-after` trailer is honoured), at most `max_attempts` tries in all;
  every other status (INVALID_ARGUMENT, NOT_FOUND, PERMISSION_DENIED, UNAUTHENTICATED, ...) fails
  at once with a `RewardError` naming it.
- Timeouts: every call has a deadline of `timeout` seconds.
- The version pin: the benchmark is `id` or `id@version`. Every reply names the version and the
  metric fingerprint that scored it; the client records them (`served`), logs them once when it
  first sees them (logger `chronograph_client`, level INFO; `CHRONOGRAPH_LOG=info` prints them on
  stderr) and warns when they change. With a pinned version, a reply scored by another version is
  a `RewardError`.
"""

from __future__ import annotations

import logging
import os
import random
import threading
import time
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Optional, Sequence, Tuple, Union

import grpc

from .v1 import reward_pb2, reward_pb2_grpc

log = logging.getLogger("chronograph_client")
# CHRONOGRAPH_LOG=info (or debug, warning): this package's log lines on stderr at that level, for
# processes whose logging is not configured (a trainer's reward workers).
if os.environ.get("CHRONOGRAPH_LOG"):
    _handler = logging.StreamHandler()
    _handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    log.addHandler(_handler)
    log.setLevel(os.environ["CHRONOGRAPH_LOG"].strip().upper())
    log.propagate = False

DEFAULT_ADDRESS = "127.0.0.1:50051"
# The components a reward may carry (docs/metrics.md), in the order they are reported.
COMPONENTS = ("node_f1", "edge_f1", "node_state", "state_count", "transitions", "actions", "center", "motion",
              "evidence")
# The keys of `RewardResult.flat()`: the same for every item, whatever applies to it.
FLAT_KEYS = ("score", "answer", "format", "graph", "parsed") + COMPONENTS

RETRYABLE = frozenset({grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.RESOURCE_EXHAUSTED,
                       grpc.StatusCode.DEADLINE_EXCEEDED})
# The server's default message limit is server.body_limit_mb = 64 MiB.
_MAX_MESSAGE = 64 << 20
# Reconnect quickly after a server restart instead of gRPC's default backoff of up to 120 s.
_CHANNEL_OPTIONS = (
    ("grpc.max_send_message_length", _MAX_MESSAGE),
    ("grpc.max_receive_message_length", _MAX_MESSAGE),
    ("grpc.initial_reconnect_backoff_ms", 200),
    ("grpc.min_reconnect_backoff_ms", 100),
    ("grpc.max_reconnect_backoff_ms", 2000),
)


def parse_benchmark(text: str) -> Tuple[str, Optional[str]]:
    """`id` or `id@version` as (id, version or None)."""
    benchmark, sep, version = str(text).partition("@")
    if not benchmark or (sep and not version):
        raise ValueError(f"a benchmark is `id` or `id@version`, not {text!r}")
    return benchmark, (version or None)


def channel(address: Optional[str] = None, options: Sequence[Tuple[str, object]] = ()) -> grpc.Channel:
    """A channel to the server's gRPC address (`CHRONOGRAPH_GRPC`, default 127.0.0.1:50051):
    `host:port` or `http://host:port` in plain text, `https://host:port` over TLS."""
    address = address or os.environ.get("CHRONOGRAPH_GRPC") or DEFAULT_ADDRESS
    merged = dict(_CHANNEL_OPTIONS)
    merged.update(dict(options))
    opts = list(merged.items())
    for prefix in ("grpcs://", "https://"):
        if address.startswith(prefix):
            return grpc.secure_channel(address[len(prefix):].rstrip("/"), grpc.ssl_channel_credentials(), options=opts)
    for prefix in ("grpc://", "http://"):
        if address.startswith(prefix):
            address = address[len(prefix):]
    return grpc.insecure_channel(address.rstrip("/"), options=opts)


def metadata(token: Optional[str] = None) -> Tuple[Tuple[str, str], ...]:
    """The call metadata carrying the token (`CHRONOGRAPH_TOKEN`): a team token, or a reward-only
    one from `chronograph token create TEAM --scope reward`."""
    token = token or os.environ.get("CHRONOGRAPH_TOKEN")
    if not token:
        raise ValueError("no chronograph token: pass token= or set CHRONOGRAPH_TOKEN "
                         "(`chronograph token create TEAM --scope reward` makes a reward-only one)")
    return (("authorization", "Bearer " + token),)


class RewardError(Exception):
    """A request the server refused (or that kept failing): `code` is the grpc.StatusCode (None
    for a reply the client rejects), `details` the server's message, `attempts` the tries made."""

    def __init__(self, message: str, code: Optional[grpc.StatusCode] = None, details: str = "", attempts: int = 1):
        super().__init__(message)
        self.code = code
        self.details = details
        self.attempts = attempts


@dataclass(frozen=True)
class RewardResult:
    """One rollout's reward: `format` and `graph` are None for an item without a reference trace,
    and `components` holds only the components that apply to the item."""

    item: str
    reward: float
    answer: float
    parsed: bool
    format: Optional[float] = None
    graph: Optional[float] = None
    components: Mapping[str, float] = field(default_factory=dict)

    @classmethod
    def from_proto(cls, r: "reward_pb2.Reward") -> "RewardResult":
        return cls(item=r.item, reward=r.reward, answer=r.answer, parsed=r.parsed,
                   format=r.format if r.HasField("format") else None,
                   graph=r.graph if r.HasField("graph") else None,
                   components=dict(r.components))

    def flat(self) -> dict:
        """Every key of FLAT_KEYS as a float, 0.0 where it does not apply: the same keys for every
        item (what verl's reward loop and DataProto need, as /get_reward's extra_logs)."""
        out = {"score": float(self.reward), "answer": float(self.answer),
               "format": float(self.format or 0.0), "graph": float(self.graph or 0.0),
               "parsed": 1.0 if self.parsed else 0.0}
        for name in COMPONENTS:
            out[name] = float(self.components.get(name) or 0.0)
        return out


class ScoredBatch(list):
    """The RewardResults of a batch, in order, with what scored them: `benchmark`, `version` and
    `fingerprint` as the server named them."""

    benchmark: str = ""
    version: str = ""
    fingerprint: str = ""


RolloutLike = Union[Tuple[str, str], Mapping[str, str], "reward_pb2.Rollout"]


def _rollout(r: RolloutLike) -> "reward_pb2.Rollout":
    if isinstance(r, reward_pb2.Rollout):
        return r
    if isinstance(r, Mapping):
        return reward_pb2.Rollout(item=str(r["item"]), completion=str(r["completion"]))
    item, completion = r
    return reward_pb2.Rollout(item=str(item), completion=str(completion))


class RewardClient:
    """A RewardService client (see the module's documentation). Thread-safe; one per process."""

    def __init__(self, address: Optional[str] = None, token: Optional[str] = None, benchmark: Optional[str] = None,
                 *, timeout: float = 60.0, max_batch: int = 4096, max_request_bytes: int = 16 << 20,
                 max_attempts: int = 6, backoff: float = 0.25, max_backoff: float = 8.0,
                 max_retry_after: float = 60.0, coord_mode: str = "", weights=None,
                 channel_options: Sequence[Tuple[str, object]] = ()):
        self.address = address or os.environ.get("CHRONOGRAPH_GRPC") or DEFAULT_ADDRESS
        self._metadata = metadata(token)
        self.benchmark = benchmark or os.environ.get("CHRONOGRAPH_BENCHMARK") or None
        if self.benchmark:
            parse_benchmark(self.benchmark)
        self.timeout = float(timeout)
        self.max_batch = max(1, int(max_batch))
        self.max_request_bytes = max(1, int(max_request_bytes))
        self.max_attempts = max(1, int(max_attempts))
        self.backoff = float(backoff)
        self.max_backoff = float(max_backoff)
        self.max_retry_after = float(max_retry_after)
        self.coord_mode = coord_mode or ""
        self.weights = weights
        self._channel = channel(self.address, channel_options)
        self._stub = reward_pb2_grpc.RewardServiceStub(self._channel)
        self._lock = threading.Lock()
        # benchmark id -> (version, fingerprint) of the last reply; `retries`: retries made so far.
        self.served = {}
        self.retries = 0
        self.requests = 0

    # -- the calls -------------------------------------------------------------------------------

    def score(self, rollouts: Iterable[RolloutLike], benchmark: Optional[str] = None, *, weights=None,
              coord_mode: Optional[str] = None, timeout: Optional[float] = None) -> ScoredBatch:
        """Rewards of `(item, completion)` pairs (or {"item", "completion"} dicts, or Rollouts), in
        order. `benchmark` (`id` or `id@version`) defaults to the client's."""
        bench = benchmark or self.benchmark
        if not bench:
            raise ValueError("no benchmark: pass benchmark= (id or id@version) or set CHRONOGRAPH_BENCHMARK")
        bench_id, pin = parse_benchmark(bench)
        rollouts = [_rollout(r) for r in rollouts]
        weights = self.weights if weights is None else weights
        out = ScoredBatch()
        out.benchmark = bench_id
        for chunk in self._chunks(rollouts):
            request = reward_pb2.ScoreRequest(benchmark=bench_id, rollouts=chunk,
                                              coord_mode=self.coord_mode if coord_mode is None else coord_mode,
                                              version=pin or "")
            if weights is not None:
                request.weights.CopyFrom(weights if isinstance(weights, reward_pb2.RewardWeights)
                                         else reward_pb2.RewardWeights(**dict(weights)))
            response = self._call(request, self.timeout if timeout is None else timeout)
            if len(response.rewards) != len(chunk):
                raise RewardError(f"{len(chunk)} rollouts sent, {len(response.rewards)} rewards received")
            self._record(bench_id, pin, response)
            if not out.version:
                out.version, out.fingerprint = response.version, response.fingerprint
            if response.benchmark:
                out.benchmark = response.benchmark
            out.extend(RewardResult.from_proto(r) for r in response.rewards)
        return out

    def score_one(self, item: str, completion: str, benchmark: Optional[str] = None, **kwargs) -> RewardResult:
        """The reward of one completion."""
        return self.score([(item, completion)], benchmark, **kwargs)[0]

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- internals -------------------------------------------------------------------------------

    def _chunks(self, rollouts):
        chunk, size = [], 0
        for r in rollouts:
            n = len(r.item.encode("utf-8")) + len(r.completion.encode("utf-8")) + 16
            if chunk and (len(chunk) >= self.max_batch or size + n > self.max_request_bytes):
                yield chunk
                chunk, size = [], 0
            chunk.append(r)
            size += n
        if chunk:
            yield chunk

    def _delay(self, attempt, error):
        delay = min(self.max_backoff, self.backoff * (2 ** (attempt - 1)))
        delay = random.uniform(delay / 2, delay)  # equal jitter
        for key, value in (error.trailing_metadata() or ()):
            if key == "retry-after":
                try:
                    delay = max(delay, float(value))
                except ValueError:
                    pass
        return delay

    def _call(self, request, timeout):
        attempt = 0
        while True:
            attempt += 1
            try:
                with self._lock:
                    self.requests += 1
                return self._stub.Score(request, metadata=self._metadata, timeout=timeout)
            except grpc.RpcError as error:
                code, details = error.code(), error.details() or ""
                where = f"RewardService.Score at {self.address} ({request.benchmark}, {len(request.rollouts)} rollouts)"
                if code not in RETRYABLE:
                    raise RewardError(f"{where}: {code.name}: {details}", code, details, attempt) from error
                if attempt >= self.max_attempts:
                    raise RewardError(f"{where}: {code.name} after {attempt} attempts: {details}", code, details,
                                      attempt) from error
                delay = self._delay(attempt, error)
                if delay > self.max_retry_after:
                    raise RewardError(f"{where}: {code.name}, retry after {delay:.0f} s: {details}", code, details,
                                      attempt) from error
                log.warning("chronograph: %s: %s (attempt %d of %d), retrying in %.2f s", where, code.name, attempt,
                            self.max_attempts, delay)
                with self._lock:
                    self.retries += 1
                time.sleep(delay)

    def _record(self, bench_id, pin, response):
        version, fingerprint = response.version, response.fingerprint
        if pin and version != pin:
            raise RewardError(f"asked for {bench_id}@{pin}, but the server scored with version {version!r} "
                              "(a server without version pins?)")
        with self._lock:
            seen = self.served.get(bench_id)
            self.served[bench_id] = (version, fingerprint)
        if seen is None:
            if not version:
                log.warning("chronograph: the server at %s does not say which version of %s scored the rewards",
                            self.address, bench_id)
            else:
                log.info("chronograph: rewards of %s version %s, metric fingerprint %s (from %s)", bench_id, version,
                         fingerprint, self.address)
        elif seen != (version, fingerprint):
            log.warning("chronograph: rewards of %s changed from version %s (fingerprint %s) to version %s "
                        "(fingerprint %s): pin a version (%s@VERSION) to keep rewards fixed during training",
                        bench_id, seen[0], seen[1], version, fingerprint, bench_id)
