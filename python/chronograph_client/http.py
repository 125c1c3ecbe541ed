"""The HTTP side, with the standard library alone: submissions, and OpenRLHF's `/get_reward`.

    from chronograph_client import submit
    reply = submit("chronograph-demo", predictions, "my model 7B")   # CHRONOGRAPH_HTTP, CHRONOGRAPH_TOKEN
    reply["id"], reply["row"]

Errors are `SubmissionError`s carrying the HTTP status and the server's error code, message and
details (docs/server.md).
"""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.parse
import urllib.request
from typing import Iterable, Mapping, Optional, Sequence, Union

DEFAULT_BASE = "http://127.0.0.1:8080"


class SubmissionError(Exception):
    """A request the server refused: `status` (HTTP), `code`, `message` and `details` of its error body."""

    def __init__(self, status: int, code: str, message: str, details=None):
        super().__init__(f"refused ({status} {code}): {message} {details if details is not None else ''}".rstrip())
        self.status = status
        self.code = code
        self.message = message
        self.details = details


def base_url(base: Optional[str] = None) -> str:
    """The server's base URL (`CHRONOGRAPH_HTTP`, default http://127.0.0.1:8080)."""
    return (base or os.environ.get("CHRONOGRAPH_HTTP") or DEFAULT_BASE).rstrip("/")


def _token(token):
    token = token or os.environ.get("CHRONOGRAPH_TOKEN")
    if not token:
        raise ValueError("no chronograph token: pass token= or set CHRONOGRAPH_TOKEN")
    return token


def _send(request, timeout):
    try:
        with urllib.request.urlopen(request, timeout=timeout) as reply:
            return json.load(reply)
    except urllib.error.HTTPError as e:
        raw = e.read()
        try:
            error = json.loads(raw)["error"]
            raise SubmissionError(e.code, error.get("code", ""), error.get("message", ""), error.get("details")) from None
        except (ValueError, KeyError, TypeError):
            raise SubmissionError(e.code, "", raw.decode("utf-8", errors="replace")) from None


def submit(benchmark: str, predictions: Iterable[Mapping], model: Union[str, Mapping], split: str = "eval",
           coord_mode: str = "norm01", public: bool = True, *, base: Optional[str] = None,
           token: Optional[str] = None, version: Optional[str] = None, idempotency_key: Optional[str] = None,
           timeout: float = 600.0) -> dict:
    """POSTs a submission (`/api/v1/benchmarks/{benchmark}/submissions`) and returns the reply
    (`id`, `row`, ...). `model` is a name or a model object ({"name": ..., ...}); `benchmark` may
    be `id@version`, or `version` may name the version."""
    bench, _, pinned = str(benchmark).partition("@")
    version = version or pinned or None
    body = json.dumps({"split": split, "model": {"name": model} if isinstance(model, str) else dict(model),
                       "coord_mode": coord_mode, "public": public, "predictions": list(predictions)}).encode()
    url = f"{base_url(base)}/api/v1/benchmarks/{urllib.parse.quote(bench, safe='')}/submissions"
    if version:
        url += "?" + urllib.parse.urlencode({"version": version})
    headers = {"Content-Type": "application/json", "Authorization": "Bearer " + _token(token)}
    if idempotency_key:
        headers["Idempotency-Key"] = idempotency_key
    return _send(urllib.request.Request(url, data=body, method="POST", headers=headers), timeout)


def get_reward(queries: Sequence[str], prompts: Sequence[str], labels: Sequence[str], *, url: Optional[str] = None,
               base: Optional[str] = None, token: Optional[str] = None, timeout: float = 180.0) -> dict:
    """OpenRLHF's remote reward call (`POST /get_reward`): `{"rewards", "scores", "extra_logs",
    "versions"}`. `url` is the whole reward URL (`http://HOST:8080/get_reward?token=T`); without
    it, `base` + `/get_reward` with the token in the Authorization header. With `prompts` empty,
    each query is the completion; with prompts, the server finds the completion after each (an
    empty prompt gives the whole query, as OpenRLHF's own `query[len(prompt):]` does)."""
    headers = {"Content-Type": "application/json"}
    if url is None:
        url = base_url(base) + "/get_reward"
        headers["Authorization"] = "Bearer " + _token(token)
    body = json.dumps({"query": list(queries), "prompts": list(prompts), "labels": list(labels)}).encode()
    return _send(urllib.request.Request(url, data=body, method="POST", headers=headers), timeout)
