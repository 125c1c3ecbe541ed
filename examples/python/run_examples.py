"""Runs the examples against a live server and checks what they print: CI's end-to-end test of
the Python clients. Starts `chronograph serve` (the binary built by cargo) on free ports over a
temporary database with a conformance case imported, then:

- check_server.py: reflection lists every service, health is SERVING;
- reward_client.py: the rewards of the case's rl completions equal expected-rl.jsonl;
- verl_reward.py: compute_score gives the same rewards;
- submit_http.py: the eval row equals expected-row.json (its graph means as a team's eval row
  publishes them);
- eval_loop.py: fetching every eval item with its prompt and media and submitting the stub
  model's completions (--submit) gives the same row as submitting those completions directly,
  with the run conditions in the model info; without --submit it writes the predictions file
  and submits nothing; with no answers it exits non-zero and submits nothing.

    python3 -m pip install ./python                      # chronograph_client, which the examples use
    python3 examples/python/run_examples.py target/debug/chronograph
"""

import json
import math
import os
import pathlib
import shlex
import shutil
import subprocess
import sys
import tempfile
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[2]
CASE = ROOT / "tests" / "conformance" / "case-101"
HERE = pathlib.Path(__file__).resolve().parent


def close(a, b, path=""):
    if isinstance(a, dict):
        return all(close(v, b.get(k), f"{path}.{k}") for k, v in a.items())
    if isinstance(a, (int, float)) and not isinstance(a, bool):
        return b is not None and abs(a - b) <= 1e-9
    return a == b


def get(base, path):
    with urllib.request.urlopen(base + path) as reply:
        return json.load(reply)


def main():
    try:
        import chronograph_client  # noqa: F401
    except ImportError:
        sys.exit("the examples use the chronograph_client package: python3 -m pip install ./python")
    binary = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "target" / "debug" / "chronograph").resolve()
    work = pathlib.Path(tempfile.mkdtemp(prefix="chronograph-examples-"))
    env = dict(os.environ, CHRONOGRAPH__DATABASE__PATH=str(work / "cg.db"), CHRONOGRAPH__MEDIA__ROOT=str(work / "media"),
               CHRONOGRAPH__SERVER__HTTP_ADDR="127.0.0.1:0", CHRONOGRAPH__SERVER__GRPC_ADDR="127.0.0.1:0",
               CHRONOGRAPH__LOG__LEVEL="warn",
               # The same completions are submitted twice, directly and by eval_loop.py, to check
               # that both paths give one row: quotas.eval_min_changed would refuse the second.
               CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED="0")
    (work / "defaults.toml").write_text("")  # the built-in defaults (a --config file must exist)
    cli = [str(binary), "--config", str(work / "defaults.toml")]
    subprocess.run(cli + ["import", "--allow-shared-scenes", str(CASE / "bundle")], env=env, check=True, capture_output=True)
    token = subprocess.run(cli + ["team", "create", "examples"], env=env, check=True, capture_output=True, text=True).stdout.strip()
    passed = False
    server = subprocess.Popen(cli + ["serve"], env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        http = server.stdout.readline().strip().removeprefix("listening on ")
        grpc = server.stdout.readline().strip().removeprefix("grpc on http://")
        env.update(CHRONOGRAPH_HTTP=http, CHRONOGRAPH_GRPC=grpc, CHRONOGRAPH_TOKEN=token)
        run = lambda *args: subprocess.run([sys.executable, *map(str, args)], env=env, cwd=HERE, check=True,
                                           capture_output=True, text=True).stdout
        failures = []

        print(run(HERE / "check_server.py").strip())

        expected = {e["item"]: e for e in map(json.loads, open(CASE / "expected-rl.jsonl"))}
        rollouts = [p for p in map(json.loads, open(CASE / "predictions-rl.jsonl")) if isinstance(p.get("output"), str)]
        batch = work / "rollouts.jsonl"
        batch.write_text("".join(json.dumps({"item": p["item"], "completion": p["output"]}) + "\n" for p in rollouts))
        rewards = [json.loads(line) for line in run(HERE / "reward_client.py", "cgtest", batch).splitlines()]
        if [r["item"] for r in rewards] != [p["item"] for p in rollouts]:
            failures.append("reward_client: rewards out of order")
        failures += [f"reward_client: {r['item']}: {r['reward']} != {expected[r['item']]['reward']}"
                     for r in rewards if not close(expected[r["item"]]["reward"], r["reward"])]
        print(f"reward_client: {len(rewards)} rewards equal expected-rl.jsonl")

        sys.path.insert(0, str(HERE))
        os.environ.update(CHRONOGRAPH_GRPC=grpc, CHRONOGRAPH_TOKEN=token)
        import verl_reward
        for p in rollouts[:10]:
            got = verl_reward.compute_score("cgtest", p["output"], p["item"], {})
            if not close(expected[p["item"]]["reward"], got["score"]):
                failures.append(f"verl_reward: {p['item']}: {got['score']}")
        print("verl_reward: compute_score gives the same rewards")

        coord_mode = (CASE / "coord_mode").read_text().strip()
        reply = json.loads(run(HERE / "submit_http.py", "cgtest", CASE / "predictions.jsonl", "examples model", "eval", coord_mode))
        expected_row = json.load(open(CASE / "expected-row.json"))
        # A team's eval row publishes its graph means at one decimal and no component means
        # (docs/security.md); the rest of the row is exact.
        graph = expected_row["graph"]
        expected_row["graph"] = {k: (math.floor(v * 10 + 0.5) / 10 if k in ("format", "graph") else v)
                                 for k, v in graph.items() if k in ("items", "format", "graph")}
        if not all(close(expected_row[k], reply["row"][k]) for k in ["cells", "tracks", "overall", "graph", "counts"]):
            failures.append("submit_http: the row differs from expected-row.json")
        print("submit_http: the row equals expected-row.json")

        outputs = [p for p in map(json.loads, open(CASE / "predictions.jsonl")) if isinstance(p.get("output"), str)]
        answers = work / "answers.jsonl"
        answers.write_text("".join(json.dumps(p) + "\n" for p in outputs))
        direct = json.loads(run(HERE / "submit_http.py", "cgtest", answers, "completions only", "eval", coord_mode))
        eval_loop = [HERE / "eval_loop.py", "cgtest", "--style", "graph", "--coord-mode", coord_mode]
        rows = lambda: len(get(http, "/api/v1/benchmarks/cgtest/leaderboard")["rows"])
        before = rows()

        # Without --submit: the predictions file is written, nothing is sent.
        dry_out = work / "eval-loop-dry.jsonl"
        dry = json.loads(run(*eval_loop, "--answers", answers, "--model", "eval loop dry", "--out", dry_out))
        written = [json.loads(line) for line in open(dry_out)]
        if dry["submitted"] or "row" in dry or rows() != before:
            failures.append("eval_loop: a run without --submit submitted")
        if written != [{"item": p["item"], "output": p["output"]} for p in outputs] or dry["out"] != str(dry_out):
            failures.append(f"eval_loop: {dry_out} does not hold the completions")
        # The command it prints works as printed: `chronograph submit ... --dry-run` checks the
        # file with the run conditions, and spends nothing.
        printed = shlex.split(dry["submit_command"])
        checked = subprocess.run([str(binary), *printed[1:], "--dry-run"], env=dict(env, CHRONOGRAPH_TOKEN=token),
                                 capture_output=True, text=True, timeout=120)
        if checked.returncode != 0 or "the submission is valid" not in checked.stdout or rows() != before:
            failures.append(f"eval_loop: its submit command failed (exit {checked.returncode}): "
                            f"{checked.stdout}{checked.stderr}")

        # No answers: refused, nothing written or sent.
        empty = work / "empty.jsonl"
        empty.write_text("")
        refused = subprocess.run([sys.executable, *map(str, eval_loop), "--answers", empty, "--model", "eval loop empty",
                                  "--out", work / "eval-loop-empty.jsonl", "--submit"],
                                 env=env, cwd=HERE, capture_output=True, text=True)
        if refused.returncode == 0 or (work / "eval-loop-empty.jsonl").exists() or rows() != before:
            failures.append(f"eval_loop: an empty run was not refused (exit {refused.returncode})")
        if "answered none" not in refused.stderr:
            failures.append(f"eval_loop: an empty run's message: {refused.stderr.strip()!r}")

        # With --submit: the same row as submitting the completions directly, the run conditions
        # in the model info.
        loop = json.loads(run(*eval_loop, "--answers", answers, "--model", "eval loop", "--out", work / "eval-loop.jsonl",
                              "--submit", "--params", "7B", "--reasoning-effort", "high"))
        if loop["predictions"] != len(outputs) or loop["items"] != sum(c["items"] for c in direct["row"]["counts"].values()):
            failures.append(f"eval_loop: {loop['items']} items, {loop['predictions']} predictions")
        if not all(close(direct["row"][k], loop["row"][k]) for k in ["cells", "tracks", "overall", "graph", "counts"]):
            failures.append("eval_loop: the row differs from the direct submission's")
        conditions = {"name": "eval loop", "prompt_style": "graph", "frames_protocol": "protocol", "params": "7B",
                      "reasoning_effort": "high"}
        model = get(http, f"/api/v1/submissions/{loop['id']}")["model"]
        if not close(conditions, model) or not model.get("prompt_version"):
            failures.append(f"eval_loop: the submission's model info is {model}")
        print(f"eval_loop: {loop['items']} items with prompts, {loop['predictions']} completions, the same row; "
              "no submission without --submit or with no answers; the run conditions recorded")

        if failures:
            sys.exit("\n".join(failures) + f"\n(the server's files are kept in {work})")
        print("examples: 5 passed, 0 failed")
        passed = True
    finally:
        server.terminate()
        server.wait(timeout=30)
    # A passing run leaves nothing behind; a failing one keeps its database for a look.
    if passed:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
