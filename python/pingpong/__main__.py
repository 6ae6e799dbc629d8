"""`python -m pingpong evaluate MODULE:CLASS ...`: a Python policy through the batch harness
(what `pingpong batch --policy python:MODULE:CLASS` runs)."""

from __future__ import annotations

import argparse
import json
import sys

from .evaluate import evaluate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pingpong")
    sub = ap.add_subparsers(dest="command", required=True)
    ev = sub.add_parser("evaluate", help="play a Python policy MODULE:CLASS over a batch of trials")
    ev.add_argument("policy", help="MODULE:CLASS, e.g. pingpong.policies:NumpyBlocker")
    ev.add_argument("--trials", type=int, default=100)
    ev.add_argument("--seed", type=int, default=1)
    ev.add_argument("--out", default="out/batch")
    ev.add_argument("--config")
    ev.add_argument("--robot")
    ev.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ev.add_argument("--perception")
    ev.add_argument("--decision-hz", type=int, default=200)
    ev.add_argument("--rerun", metavar="FILE.rrd")
    ev.add_argument("--rerun-trials", default="0", metavar="LIST")
    a = ap.parse_args(argv)
    try:
        trials = []
        for part in a.rerun_trials.split(","):
            lo, _, hi = part.strip().partition("-")
            trials.extend(range(int(lo), int(hi or lo) + 1))
        summary = evaluate(
            a.policy,
            trials=a.trials,
            seed=a.seed,
            out=a.out,
            rerun=a.rerun,
            rerun_trials=trials,
            progress=sys.stderr.isatty(),
            config=a.config,
            sets=a.sets,
            perception=a.perception,
            robot=a.robot,
            decision_hz=a.decision_hz,
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"{summary['policy']}: {summary['returns']}/{summary['trials']} legal returns "
        f"(95 % CI {summary['ci95'][0]:.2f}-{summary['ci95'][1]:.2f}); wrote {a.out}/summary.json and trials.csv"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
