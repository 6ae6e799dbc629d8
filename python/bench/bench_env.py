"""Environment throughput, in one run (a benchmark, not a test): env steps per wall second of
`TableTennisEnv` with the oracle and with event perception against the Rust batch loop on the
same trials (`pingpong batch --threads 1`: the Python boundary's cost is the ratio), the vector
environment at 1 and 2 threads, and Gymnasium's MuJoCo `Reacher-v5` as the familiar reference
(`pip install "gymnasium[mujoco]"`; skipped without it).

    python3 python/bench/bench_env.py [--trials N] [--seed S] [--repeat R]

A step is one 5 ms command period (decision_hz=200) with the built-in planner-kf playing
(action="builtin"), so both sides run the same trials and the same policy; steps/s x 5 ms is
the simulated-to-wall ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import pingpong

ROOT = Path(__file__).resolve().parents[2]
STEP_S = 0.005


def env_seconds(perception: str, trials: int, seed: int) -> tuple[float, int]:
    """(wall seconds, steps) of TableTennisEnv over `trials` trials, a Python step per 5 ms."""
    env = pingpong.TableTennisEnv(perception=perception, action="builtin")
    env.reset(seed=seed)  # the cameras' static images, rendered once per rig, outside the timing
    none = np.zeros(0)
    steps, t0 = 0, time.perf_counter()
    for i in range(trials):
        env.reset(seed=seed, options={"trial": i})
        while True:
            _, _, terminated, truncated, _ = env.step(none)
            steps += 1
            if terminated or truncated:
                break
    return time.perf_counter() - t0, steps


def native_seconds(perception: str, trials: int, seed: int) -> float:
    """Wall seconds of the same trials run to their ends inside Rust (one call per trial)."""
    sim = pingpong.Simulator(perception=perception)
    pingpong.Trial(sim, seed, 0, action="builtin").run_to_end()  # static images, as above
    t0 = time.perf_counter()
    for i in range(trials):
        pingpong.Trial(sim, seed, i, action="builtin").run_to_end()
    return time.perf_counter() - t0


def batch_seconds(perception: str, trials: int, seed: int) -> float:
    """`pingpong batch --threads 1` on the same trials: its own wall time (journal and CSV
    written as trials finish)."""
    binary = os.environ.get("PINGPONG_BIN", str(ROOT / "target" / "release" / "pingpong"))
    with tempfile.TemporaryDirectory() as out:
        p = subprocess.run(
            [binary, "batch", "--trials", str(trials), "--seed", str(seed), "--threads", "1",
             "--perception", perception, "--out", out],
            capture_output=True, text=True, check=True,
        )
    return float(re.search(r"wall ([\d.]+) s", p.stderr).group(1))


def vector_rate(perception: str, num_envs: int, threads: int, steps: int, seed: int) -> float:
    venv = pingpong.VectorEnv(num_envs, perception=perception, action="builtin", threads=threads)
    venv.reset(seed=seed)
    actions = np.zeros((num_envs, 0))
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(actions)
    return steps * num_envs / (time.perf_counter() - t0)


def reacher_rate(steps: int) -> float | None:
    try:
        import gymnasium as gym

        env = gym.make("Reacher-v5")
    except Exception:  # gymnasium[mujoco] not installed
        return None
    env.reset(seed=0)
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(1000)]
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, term, trunc, _ = env.step(acts[k % 1000])
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    rows = {}
    for perception in ("oracle", "events"):
        # the three interleaved, best of --repeat each: a slow spell of a shared machine then
        # slows all three, not one, and the ratios hold
        env_runs, native_runs, batch_runs = [], [], []
        for _ in range(a.repeat):
            env_runs.append(env_seconds(perception, a.trials, a.seed))
            native_runs.append(native_seconds(perception, a.trials, a.seed))
            batch_runs.append(batch_seconds(perception, a.trials, a.seed))
        env_s, steps = min(env_runs)
        native_s, batch_s = min(native_runs), min(batch_runs)
        env_rate, native_rate, batch_rate = steps / env_s, steps / native_s, steps / batch_s
        rows[perception] = {"steps": steps, "env_steps_per_s": env_rate, "native_steps_per_s": native_rate,
                            "batch_cli_steps_per_s": batch_rate, "boundary_cost": native_s and env_s / native_s - 1}
        print(f"{perception:7s} TableTennisEnv {env_rate:6.0f} steps/s ({env_rate * STEP_S:4.1f}x real time) | "
              f"the loop in Rust {native_rate:6.0f} | pingpong batch {batch_rate:6.0f} | "
              f"the Python boundary costs {100 * (env_s / native_s - 1):+.1f} %")
    for threads in (1, 2):
        v = vector_rate("events", 8, threads, 400, a.seed)
        rows[f"vector_events_{threads}_threads"] = v
        print(f"VectorEnv(8, events), {threads} thread(s): {v:8.0f} env steps/s")
    r = reacher_rate(20000)
    rows["reacher_v5_steps_per_s"] = r
    print("Gymnasium Reacher-v5 (MuJoCo):", "not installed" if r is None else f"{r:8.0f} steps/s")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
