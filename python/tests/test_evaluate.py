"""A Python policy through the batch harness: `pingpong.evaluate` and `pingpong batch --policy
python:MODULE:CLASS` write what `pingpong batch` writes, and agree with each other byte for
byte."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest

import pingpong
from conftest import ROOT, pingpong_bin

PAPER = str(ROOT / "experiments" / "configs" / "paper.toml")
BLOCKER = 'policy.name="paper-blocker"'


def test_evaluate_writes_the_batch_outputs(tmp_path):
    out = tmp_path / "ev"
    s = pingpong.evaluate(
        "pingpong.policies:NumpyBlocker", trials=6, seed=3, out=out, rerun=out / "r.rrd", rerun_trials=[0, 4],
        config=PAPER, sets=[BLOCKER],
    )
    assert s["policy"] == "python:pingpong.policies:NumpyBlocker" and s["trials"] == 6 and s["complete"]
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert [int(r["trial"]) for r in rows] == list(range(6))
    assert sum(r["outcome"] == "legal_return" for r in rows) == s["returns"]
    assert sum(s["outcomes"].values()) == 6
    assert json.loads((out / "summary.json").read_text()) == s
    assert (out / "r.rrd").stat().st_size > 10_000
    # the seeds are the batch's: trial i of seed 3 everywhere
    assert [int(r["seed"]) for r in rows] == [pingpong.trial_seed(3, i) for i in range(6)]


def test_batch_policy_python_is_evaluate(tmp_path):
    args = ["--trials", "4", "--seed", "5", "--config", PAPER, "--set", BLOCKER]
    cli = subprocess.run(
        [str(pingpong_bin()), "batch", "--policy", "python:pingpong.policies:NumpyBlocker", *args, "--out", str(tmp_path / "cli")],
        capture_output=True, text=True,
    )
    assert cli.returncode == 0, cli.stderr
    pingpong.evaluate("pingpong.policies:NumpyBlocker", trials=4, seed=5, out=tmp_path / "py", config=PAPER, sets=[BLOCKER])
    for f in ("trials.csv", "summary.json"):
        assert (tmp_path / "cli" / f).read_bytes() == (tmp_path / "py" / f).read_bytes(), f


def test_bad_python_policies_are_bad_input(tmp_path):
    cli = subprocess.run(
        [str(pingpong_bin()), "batch", "--policy", "python:no_such_module:X", "--trials", "2", "--out", str(tmp_path / "x")],
        capture_output=True, text=True,
    )
    assert cli.returncode == 2 and "no_such_module" in cli.stderr, cli.stderr
    with pytest.raises(ValueError, match="expected MODULE:CLASS"):
        pingpong.evaluate("justamodule", trials=1, out=tmp_path / "y")
    with pytest.raises(ValueError, match=r"rerun_trials \[7\]"):
        pingpong.evaluate("pingpong.policies:NumpyBlocker", trials=2, out=tmp_path / "z", rerun=tmp_path / "r.rrd", rerun_trials=[7])
    assert not (tmp_path / "z").exists()
