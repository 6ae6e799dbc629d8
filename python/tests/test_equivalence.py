"""The environment is the product: stepped with the built-in policies it gives, trial by trial,
what `pingpong batch` gives on the same seed."""

from __future__ import annotations

import numpy as np
import pytest

import pingpong
from conftest import ROOT, run_batch, wilson

SEED = 7
TRIALS = 20


def play(env: pingpong.TableTennisEnv, policy, trials: int, seed: int) -> list[dict]:
    """Plays `trials` trials of the batch seeded `seed`; the records at their ends."""
    records = []
    for i in range(trials):
        obs, info = env.reset(seed=seed) if i == 0 else env.reset()
        assert info["trial"] == i
        if policy is not None:
            policy.reset()
        while True:
            a = policy.act(obs) if policy is not None else np.zeros(0)
            obs, reward, terminated, truncated, info = env.step(a)
            if terminated or truncated:
                break
        records.append(info["record"])
    return records


def same_rows(env_records: list[dict], batch_rows: list[dict], skip=()) -> None:
    assert len(env_records) == len(batch_rows)
    for rec, row in zip(env_records, batch_rows):
        for k, v in row.items():
            if k in skip:
                continue
            got = rec[k]
            want = None if v == "" else (v if k == "outcome" else float(v))
            assert (got if got is None or k == "outcome" else float(got)) == want, (rec["trial"], k, got, v)


@pytest.fixture(scope="module")
def batch_rows(tmp_path_factory):
    return run_batch(tmp_path_factory.mktemp("b"), "--trials", str(TRIALS), "--seed", str(SEED), "--threads", "2")


def test_builtin_action_replays_the_batch_row_for_row(batch_rows):
    """action="builtin": the configured planner-kf plays inside the loop; every column of every
    trial's trials.csv row is the batch's."""
    env = pingpong.TableTennisEnv(action="builtin")
    same_rows(play(env, None, TRIALS, SEED), batch_rows)


def test_a_zero_residual_is_planner_kf_and_a_biased_one_costs_returns(batch_rows):
    """action="residual": all zeros replays the batch row for row (the planner's unreachable
    plans counted too); the bat 8 cm too high on every plan returns fewer balls."""
    env = pingpong.TableTennisEnv(action="residual")
    zero = np.zeros(6)

    class Fixed:
        def __init__(self, a):
            self.a = a

        def act(self, obs):
            return self.a

        def reset(self):
            pass

    same_rows(play(env, Fixed(zero), TRIALS, SEED), batch_rows)
    high = play(env, Fixed(np.array([0.0, 0.0, 0.0, 0.08, 0.0, 0.0])), TRIALS, SEED)
    base = sum(r["outcome"] == "legal_return" for r in batch_rows)
    ours = sum(r["outcome"] == "legal_return" for r in high)
    assert ours <= base - 5, (base, ours)


def test_planner_kf_from_python_gives_the_batch_outcomes(batch_rows):
    """planner-kf exposed to Python, acting on the observation alone at every 500 us tick
    (decision_hz=2000) with joint actions: the same trials as the batch (the seated policy
    does not count the planner's unreachable plans)."""
    env = pingpong.TableTennisEnv(action="joint", decision_hz=2000)
    policy = pingpong.BuiltinPolicy(env.simulator, "planner-kf")
    records = play(env, policy, TRIALS, SEED)
    assert [r["outcome"] for r in records] == [r["outcome"] for r in batch_rows]
    same_rows(records, batch_rows, skip={"unreachable_plans"})
    # the seed's batch is not trivial: both kinds of outcome occur
    outcomes = {r["outcome"] for r in records}
    assert "legal_return" in outcomes and len(outcomes) > 1, outcomes


def test_numpy_blocker_matches_the_rust_blocker_within_sampling_error(tmp_path):
    """The paper's blocker in a few numpy lines (pingpong.policies.NumpyBlocker) against the
    Rust paper-blocker, on the paper scenario's table variant (where a blocker's returns land
    legally): their legal-return and bat-contact Wilson intervals overlap over 100 trials."""
    from pingpong.policies import NumpyBlocker

    n, paper = 100, str(ROOT / "experiments" / "configs" / "paper-table.toml")
    blocker = 'policy.name="paper-blocker"'
    rows = run_batch(tmp_path, "--trials", str(n), "--seed", "3", "--config", paper, "--set", blocker, "--threads", "2")
    env = pingpong.TableTennisEnv(config=paper, sets=[blocker], action="joint")
    records = play(env, NumpyBlocker(env), n, 3)
    for what, count in (
        ("legal returns", lambda rs: sum(r["outcome"] == "legal_return" for r in rs)),
        ("contacts", lambda rs: sum(r["contact_t_s"] not in ("", None) for r in rs)),
    ):
        rust, ours = count(rows), count(records)
        (lo_r, hi_r), (lo_o, hi_o) = wilson(rust, n), wilson(ours, n)
        assert lo_r <= hi_o and lo_o <= hi_r, (what, rust, ours)
        # the comparison is not of two zeros: both policies do block balls
        assert rust >= 10 and ours >= 10, (what, rust, ours)
