"""Standard tools against what a live server serves (issue 15): /openapi.json is valid under
openapi-spec-validator; a client generated from it by openapi-python-client (the released
generator, from PyPI) lists and pages items, submits, reads the team's quota and submissions and
the leaderboard; /metrics passes `promtool check metrics` (Debian's prometheus package) in the
Prometheus text format, and is OpenMetrics when asked for."""

import importlib
import json
import shutil
import subprocess
import sys
import urllib.request

import pytest
from conftest import CASE


def fetch(server, path, headers=None):
    request = urllib.request.Request(server.http + path, headers=headers or {})
    with urllib.request.urlopen(request, timeout=30) as reply:
        return reply.headers, reply.read()


@pytest.fixture(scope="module")
def document(server):
    return json.loads(fetch(server, "/openapi.json")[1])


def test_openapi_document_is_valid(document):
    from openapi_spec_validator import OpenAPIV31SpecValidator

    errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in OpenAPIV31SpecValidator(document).iter_errors()]
    assert not errors, f"{len(errors)} errors, the first: {errors[:5]}"
    for path, item in document["paths"].items():
        for method, operation in item.items():
            for status, response in operation.get("responses", {}).items():
                assert response.get("description"), f"{method.upper()} {path} {status} has no description"


def test_openapi_declares_what_the_server_answers(document):
    board = document["paths"]["/api/v1/benchmarks/{b}/leaderboard"]["get"]["responses"]["200"]["content"]
    assert set(board) == {"application/json", "text/csv", "text/markdown", "application/x-latex"}
    submit = document["paths"]["/api/v1/benchmarks/{b}/submissions"]["post"]
    assert set(submit["requestBody"]["content"]) == {"application/json", "application/x-ndjson"}
    assert any(p["name"] == "Content-Encoding" for p in submit["parameters"])
    for path, content_type in [("leaderboard.csv", "text/csv"), ("leaderboard.md", "text/markdown"),
                               ("leaderboard.tex", "text/x-tex"), ("breakdown.csv", "text/csv")]:
        text = document["paths"][f"/api/v1/benchmarks/{{b}}/{path}"]["get"]["responses"]["200"]["content"]
        assert set(text) == {content_type}, (path, text)
    metrics = document["paths"]["/metrics"]["get"]["responses"]["200"]["content"]
    assert set(metrics) == {"application/openmetrics-text", "text/plain"}


@pytest.fixture(scope="module")
def generated(server, document, tmp_path_factory):
    """The package openapi-python-client generates from the live document, imported."""
    out = tmp_path_factory.mktemp("generated")
    spec = out / "openapi.json"
    spec.write_text(json.dumps(document))
    tool = shutil.which("openapi-python-client") or str(
        __import__("pathlib").Path(sys.executable).parent / "openapi-python-client")
    done = subprocess.run([tool, "generate", "--path", str(spec), "--meta", "none",
                           "--output-path", str(out / "chronograph_api")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"openapi-python-client refused the document:\n{done.stdout}{done.stderr}"
    # The one warning it may give: it generates no NDJSON body (it supports JSON, forms and
    # files); `submit` takes the JSON body. Any other warning is a fault of the document.
    warnings = [l for l in (done.stdout + done.stderr).splitlines()
                if l.strip() and ("WARNING" in l or "Unsupported" in l)]
    assert all("submissions" in l or "application/x-ndjson" in l for l in warnings), warnings
    sys.path.insert(0, str(out))
    try:
        yield importlib.import_module("chronograph_api")
    finally:
        sys.path.remove(str(out))


def test_generated_client_lists_pages_submits_and_reads(server, generated):
    from chronograph_api import AuthenticatedClient, Client
    from chronograph_api.api.benchmarks import benchmarks, items
    from chronograph_api.api.leaderboard import leaderboard
    from chronograph_api.api.submissions import list_submissions, submit, team_me
    from chronograph_api.models import ItemsPage, SubmitBody, SubmitReply, TeamView
    from chronograph_api.models.split import Split

    anonymous = Client(base_url=server.http)
    listed = benchmarks.sync(client=anonymous)
    assert [b.id for b in listed.benchmarks] == ["cgtest"]

    # Every rl item, two a page, through the cursors.
    seen, cursor = [], None
    while True:
        page = items.sync("cgtest", client=anonymous, split=Split.RL, limit=2,
                          **({"cursor": cursor} if cursor else {}))
        assert isinstance(page, ItemsPage), page
        seen += [i["id"] if isinstance(i, dict) else i.to_dict()["id"] for i in page.items]
        cursor = page.to_dict().get("next_cursor")
        if not cursor:
            break
    assert len(seen) == len(set(seen)) == listed.benchmarks[0].splits.to_dict()["rl"]

    team = AuthenticatedClient(base_url=server.http, token=server.token)
    before = team_me.sync(client=team)
    assert isinstance(before, TeamView), before
    predictions = [json.loads(line) for line in open(CASE / "predictions-rl.jsonl")]
    body = SubmitBody.from_dict({"split": "rl", "model": {"name": "generated client", "prompt_style": "graph"},
                                 "predictions": predictions})
    reply = submit.sync("cgtest", client=team, body=body)
    assert isinstance(reply, SubmitReply), reply
    assert reply.page == f"/#/submission/{reply.id}"
    assert reply.quota.split.value == "rl" and reply.quota.used_total == \
        next(q.used_total for q in before.quotas if q.split.value == "rl") + 1

    mine = list_submissions.sync(client=team, team="me", limit=1)
    assert mine.submissions[0].id == reply.id
    assert mine.submissions[0].model.prompt_style == "graph"

    board = leaderboard.sync("cgtest", client=anonymous, split=Split.RL)
    assert board.benchmark == "cgtest"



def test_generated_client_reads_every_text_format(server, generated):
    """Every text form of the leaderboard and the breakdown, through the generated client: the
    operations of their own (one content type each), the same bytes as `?format=`."""
    from chronograph_api import Client
    from chronograph_api.api.leaderboard import breakdown_csv, leaderboard_csv, leaderboard_md, leaderboard_tex
    from chronograph_api.models.facet import Facet
    from chronograph_api.models.split import Split

    anonymous = Client(base_url=server.http)
    for operation, fmt, content_type in [(leaderboard_csv, "csv", "text/csv"),
                                         (leaderboard_md, "md", "text/markdown"),
                                         (leaderboard_tex, "latex", "text/x-tex")]:
        text = operation.sync("cgtest", client=anonymous, split=Split.RL)
        assert isinstance(text, str) and text, (fmt, text)
        headers, body = fetch(server, f"/api/v1/benchmarks/cgtest/leaderboard?split=rl&format={fmt}")
        assert text.encode() == body, (fmt, text[:200], body[:200])
        detailed = operation.sync_detailed("cgtest", client=anonymous, split=Split.RL)
        assert detailed.headers["content-type"].startswith(content_type), detailed.headers
    text = breakdown_csv.sync("cgtest", client=anonymous, by=Facet.SOURCE, split=Split.RL)
    headers, body = fetch(server, "/api/v1/benchmarks/cgtest/breakdown?by=source&split=rl&format=csv")
    assert isinstance(text, str) and text.encode() == body, (text[:200], body[:200])

def promtool():
    path = shutil.which("promtool")
    if path is None:
        pytest.fail("promtool is not installed: .ci/test installs Debian's prometheus package")
    return path


def test_metrics_pass_promtool_and_negotiate(server):
    fetch(server, "/api/v1/benchmarks")  # a request, so that the counters have samples
    headers, text = fetch(server, "/metrics")
    assert headers["Content-Type"].startswith("text/plain; version=0.0.4"), headers["Content-Type"]
    checked = subprocess.run([promtool(), "check", "metrics"], input=text, capture_output=True, timeout=60)
    assert checked.returncode == 0, f"promtool check metrics:\n{checked.stdout.decode()}{checked.stderr.decode()}"
    assert b"# TYPE chronograph_http_requests_total counter" in text
    assert b"# EOF" not in text

    headers, text = fetch(server, "/metrics",
                          {"Accept": "application/openmetrics-text;version=1.0.0,text/plain;version=0.0.4;q=0.5"})
    assert headers["Content-Type"].startswith("application/openmetrics-text"), headers["Content-Type"]
    assert text.rstrip().endswith(b"# EOF")
    assert b"# TYPE chronograph_http_requests counter" in text

    # Weights count: text preferred over OpenMetrics gets text.
    headers, _ = fetch(server, "/metrics", {"Accept": "text/plain;q=0.5,application/openmetrics-text;q=0.1"})
    assert headers["Content-Type"].startswith("text/plain"), headers["Content-Type"]
