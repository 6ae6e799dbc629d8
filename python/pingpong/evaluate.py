"""`evaluate`: a Python policy through the product's batch harness. The policy plays trials
0 .. n-1 of the batch seeded `seed` in a `TableTennisEnv`, and the batch is written as
`pingpong batch` writes it (summary.json, trials.csv, a rerun replay), so it joins sweeps and
Fig. 5c-style comparisons."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path
from typing import Any, Iterable

from . import _core
from .env import TableTennisEnv


def load_policy(spec: str, env: TableTennisEnv):
    """`MODULE:CLASS` (the module importable, e.g. on PYTHONPATH or a file's folder):
    an instance of CLASS, called with the environment if it takes an argument."""
    module, _, name = spec.partition(":")
    if not module or not name:
        raise ValueError(f"policy {spec!r}: expected MODULE:CLASS, e.g. pingpong.policies:NumpyBlocker")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"policy {spec!r}: {e}") from e
    try:
        return cls(env)
    except TypeError:
        return cls()


def evaluate(
    policy,
    trials: int = 20,
    seed: int = 1,
    out: str | Path = "out/python",
    rerun: str | Path | None = None,
    rerun_trials: Iterable[int] = (0,),
    progress: bool = False,
    **env_kwargs: Any,
) -> dict:
    """Plays `policy` (an object with `act(obs) -> action` and optionally `reset()`, or a
    `MODULE:CLASS` string) for `trials` trials of the batch seeded `seed`, in a
    `TableTennisEnv(**env_kwargs)`; writes `out/summary.json` and `out/trials.csv` (and with
    `rerun`, a replay of `rerun_trials`), and returns the summary."""
    if not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials={trials!r}: expected an int >= 1")
    env = TableTennisEnv(**env_kwargs)
    name = policy if isinstance(policy, str) else f"python:{type(policy).__module__}:{type(policy).__qualname__}"
    if isinstance(policy, str):
        policy = load_policy(policy, env)
        name = f"python:{name}"
    if not callable(getattr(policy, "act", None)):
        raise ValueError(f"policy {name}: has no act(obs) method")
    replayed = set(rerun_trials) if rerun is not None else set()
    bad = sorted(k for k in replayed if not (isinstance(k, int) and 0 <= k < trials))
    if bad:
        raise ValueError(f"rerun_trials {bad}: each must be a trial number in 0 ..= {trials - 1}")
    env.trace_trials = replayed
    records = []
    for i in range(trials):
        obs, _ = env.reset(seed=seed, options={"trial": i})
        if hasattr(policy, "reset"):
            policy.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy.act(obs))
            done = terminated or truncated
        records.append(env.last_record)
        if progress:
            print(f"trial {i + 1}/{trials}: {records[-1].outcome}", file=sys.stderr)
    text = _core.write_batch(
        env.simulator, seed, records, str(out), name, None if rerun is None else str(rerun)
    )
    return json.loads(text)
