"""Learning a residual on the real closed loop: the cross-entropy method (CEM) on the
`"residual"` action space (a correction of planner-kf's hit plans: hit time, hit point, face
tilt, bat speed), with event perception and the tracker's latency.

The weak start is a miscalibrated planner: `policy.bat_restitution = 0.5`, a planner that
believes its bat is deader than it is (the rig's bat returns with ~0.85), so it swings too hard
and its returns fly long. CEM, from the zero residual, learns the correction on the loop
itself, without being told what is wrong.

    python3 python/examples/learn_residual.py              # the full budget (a few minutes)
    python3 python/examples/learn_residual.py --quick      # the test's budget (~1.5 minutes)

Each generation samples `population` residuals around the mean, plays each on the same trials
(common random numbers: the comparison is of policies, not of balls; fresh trials every
generation), scores them by legal returns with the shaped reward breaking ties, and refits
the mean and spread to the best `elite`. The zero residual and the learned one are then
compared on held-out trials (another batch seed), with 95 % Wilson intervals. Writes
OUT/curve.json and, with matplotlib, OUT/curve.png.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import pingpong

MISCALIBRATION = ["policy.bat_restitution=0.5"]
# the residual [dt_ms, dx, dy, dz, tilt, dspeed]: the search's initial spread, within the space
SIGMA0 = np.array([3.0, 0.01, 0.01, 0.01, 0.05, 1.0])


class Residual:
    """The constant residual `a` (the learned policy: one correction for every plan)."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=np.float64)

    def act(self, obs):
        return self.a


def make_env(sets=MISCALIBRATION):
    return pingpong.TableTennisEnv(action="residual", reward="shaped", sets=sets)


def play(env, a, seed: int, trials: int, first: int = 0) -> tuple[float, int]:
    """The mean shaped reward and the legal returns of residual `a` on trials first .. first +
    trials - 1 of the batch seeded `seed`."""
    policy = Residual(np.clip(a, env.action_space.low, env.action_space.high))
    rewards, returns = [], 0
    for i in range(first, first + trials):
        obs, _ = env.reset(seed=seed, options={"trial": i})
        total = 0.0
        while True:
            obs, r, terminated, truncated, info = env.step(policy.act(obs))
            total += r
            if terminated or truncated:
                break
        rewards.append(total)
        returns += info["outcome"] == "legal_return"
    return float(np.mean(rewards)), returns


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def cem(env, generations: int, population: int, elite: int, trials: int, seed: int, log=print):
    """CEM from the zero residual: the final mean and the learning curve (per generation, the
    mean's legal returns and shaped reward on that generation's trials)."""
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    mean, sigma = np.zeros(6), SIGMA0.copy()
    curve = []
    for g in range(generations):
        first = g * trials
        cands = np.clip(mean + sigma * rng.standard_normal((population, 6)), low, high)
        scores = []
        for c in cands:
            reward, returns = play(env, c, seed, trials, first)
            scores.append(returns + 0.25 * reward)
        best = cands[np.argsort(scores)[-elite:]]
        reward, returns = play(env, mean, seed, trials, first)
        curve.append({"generation": g, "returns": returns, "trials": trials, "reward": reward, "mean": mean.tolist()})
        log(f"generation {g}: mean residual {np.round(mean, 3).tolist()} returns {returns}/{trials}, "
            f"elite fitness {np.mean(np.sort(scores)[-elite:]):.2f}")
        mean, sigma = best.mean(axis=0), np.maximum(best.std(axis=0), 0.1 * SIGMA0)
    return mean, curve


BUDGETS = {  # generations, population, elite, trials per candidate, held-out trials
    "quick": (4, 10, 3, 10, 60),
    "full": (8, 12, 4, 20, 200),
}


def run(budget: str = "full", seed: int = 1, log=print) -> dict:
    generations, population, elite, trials, held_out = BUDGETS[budget]
    env = make_env()
    t0 = time.time()
    learned, curve = cem(env, generations, population, elite, trials, seed, log)
    test_seed = seed + 1000  # held-out balls
    _, k0 = play(env, np.zeros(6), test_seed, held_out)
    _, k1 = play(env, learned, test_seed, held_out)
    return {
        "budget": budget,
        "miscalibration": MISCALIBRATION,
        "learned": learned.tolist(),
        "initial": {"returns": k0, "trials": held_out, "ci95": wilson(k0, held_out)},
        "final": {"returns": k1, "trials": held_out, "ci95": wilson(k1, held_out)},
        "curve": curve,
        "wall_s": time.time() - t0,
    }


def plot(result: dict, path: Path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    curve = result["curve"]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot([c["generation"] for c in curve], [c["returns"] / c["trials"] for c in curve], "o-",
            label=f"CEM mean residual ({curve[0]['trials']} trials a generation)")
    for name, style in (("initial", "tab:red"), ("final", "tab:green")):
        r = result[name]
        lo, hi = r["ci95"]
        ax.axhspan(lo, hi, color=style, alpha=0.2,
                   label=f"{'zero' if name == 'initial' else 'learned'} residual, held out: {r['returns']}/{r['trials']}")
    ax.set_xlabel("CEM generation")
    ax.set_ylabel("legal returns")
    ax.set_ylim(0, 1)
    ax.set_title("planner-kf assuming bat restitution 0.5, events perception", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the test's short budget")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="out/learn_residual")
    a = ap.parse_args(argv)
    result = run("quick" if a.quick else "full", a.seed, log=lambda s: print(s, file=sys.stderr))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "curve.json").write_text(json.dumps(result, indent=2) + "\n")
    if not plot(result, out / "curve.png"):
        print("(matplotlib not installed: no curve.png)", file=sys.stderr)
    i, f = result["initial"], result["final"]
    print(f"zero residual {i['returns']}/{i['trials']} (95 % CI {i['ci95'][0]:.2f}-{i['ci95'][1]:.2f}), "
          f"learned {f['returns']}/{f['trials']} ({f['ci95'][0]:.2f}-{f['ci95'][1]:.2f}) in {result['wall_s']:.0f} s; "
          f"residual {np.round(result['learned'], 3).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
