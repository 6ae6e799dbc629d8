"""Benchmark (not a test): MuJoCo ball + table vs the Rust `pingpong ball` rollout, in wall
seconds per simulated second, measured in the same run. Same MJCF, hand-applied aerodynamics
and timestep as tests/mujoco_crosscheck.py; the Rust start-up is removed by also timing a
0.01 s rollout. The ball is dropped from 0.3 m with a slow drift and bounces on the table;
both sides run REPEATS drops of SEG simulated seconds each (Rust through --state-file), because
after ~7.4 s the Rust ball's bounces die out and it sinks through the table top to the floor,
where it stops (cheap steps), so longer single drops would not measure bouncing.

Usage: python3 tests/bench_ball.py
"""
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mujoco_crosscheck import BIN, DT, MjBall, restitution, rust_ball  # noqa: E402

STATE = [0.0, -0.5, 0.3, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0]
SEG, REPEATS = 6.0, 10
KEYS = ["pos_x", "pos_y", "pos_z", "vel_x", "vel_y", "vel_z", "w_vel_x", "w_vel_y", "w_vel_z"]


def rust_seconds(duration, out, states):
    t = time.perf_counter()
    subprocess.run([str(BIN), "ball", "--state-file", str(states), "--duration", str(duration),
                    "--out", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t


def main():
    sim_s = SEG * REPEATS
    with tempfile.TemporaryDirectory() as tmp:
        out, states = Path(tmp) / "ball.csv", Path(tmp) / "states.json"
        states.write_text(json.dumps([{"id": i, **dict(zip(KEYS, STATE))} for i in range(REPEATS)]))
        c, rows = rust_ball(STATE, Path(tmp), 0.3)
        e = restitution(c, rows[np.argmin(rows[:, 6]), 6])
        short = min(rust_seconds(0.01, out, states) for _ in range(5))
        long_ = min(rust_seconds(SEG, out, states) for _ in range(3))
        vz = np.loadtxt(out, delimiter=",", comments="#", skiprows=5)[:, 7]
        bounces = int(np.sum((vz[1:] > 0) & (vz[:-1] < 0)))
    rust = (long_ - short) / sim_s

    n = int(round(SEG / DT))
    t = time.perf_counter()
    for _ in range(REPEATS):
        sim = MjBall(c, e, STATE)
        for _ in range(n):
            sim.step()
    mj = (time.perf_counter() - t) / sim_s

    print(f"simulated {sim_s:g} s; Rust dt 1 ms ({bounces} bounces in its CSV), MuJoCo dt {DT:g} s ({n * REPEATS} steps)")
    print(f"Rust  pingpong ball : {rust * 1e3:9.3f} ms per simulated s  ({1 / rust:9.0f}x real time; "
          f"start-up {short * 1e3:.1f} ms subtracted)")
    print(f"MuJoCo ball + table : {mj * 1e3:9.3f} ms per simulated s  ({1 / mj:9.1f}x real time; "
          f"{mj * DT * 1e6:.2f} us per step incl. Python aerodynamics)")
    print(f"ratio MuJoCo / Rust : {mj / rust:9.1f}")


if __name__ == "__main__":
    main()
