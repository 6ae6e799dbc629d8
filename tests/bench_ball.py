"""Benchmark (not a test): the ball over the table, pingpong against MuJoCo at its best, in
simulated seconds per wall second, measured in the same run, one thread each.

- MuJoCo: its own fluid model (`fluidshape="ellipsoid"` with the default coefficients, which
  include a Magnus lift term), a sphere on a box table, stepped natively by `mujoco.rollout`
  at the same 1 ms step: REPEATS drops in one call, no Python in the loop.
- pingpong in-process: `Simulator.ball_rollout` of the Python package (the rollout behind
  `pingpong ball`, quadratic drag, Magnus, spin decay and the bounce model), one call per drop.
- pingpong CLI: `pingpong ball --state-file` with its CSV written, the start-up removed by also
  timing a 0.01 s rollout.

The ball is dropped from 0.3 m with a slow drift and bounces on the table; each side runs
REPEATS drops of SEG simulated seconds. The two models are not the same physics (MuJoCo's
ellipsoid fluid model and soft contacts against pingpong's drag/Magnus and impulse bounce); the
accuracy cross-check is tests/mujoco_crosscheck.py.

Usage: python3 tests/bench_ball.py   (needs `pip install ./python` for the in-process figure)
"""
import json
import subprocess
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

ROOT = Path(__file__).resolve().parent.parent
BIN = ROOT / "target" / "release" / "pingpong"
STATE = [0.0, -0.5, 0.3, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0]
SEG, REPEATS, DT = 6.0, 10, 0.001
KEYS = ["pos_x", "pos_y", "pos_z", "vel_x", "vel_y", "vel_z", "w_vel_x", "w_vel_y", "w_vel_z"]

MJCF = f"""<mujoco model="ball_table">
  <option timestep="{DT}" density="1.204" viscosity="1.8e-5"/>
  <worldbody>
    <geom name="table" type="box" size="0.7625 1.37 0.05" pos="0 0 -0.05" solref="-20000 -8"/>
    <body name="ball"><freejoint/>
      <geom name="ball" type="sphere" size="0.02" mass="0.0027" fluidshape="ellipsoid" solref="-20000 -8"/>
    </body>
  </worldbody>
</mujoco>"""


def best(f, repeats=3):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def mujoco_seconds():
    m = mujoco.MjModel.from_xml_string(MJCF)
    d = mujoco.MjData(m)
    d.qpos[:] = [*STATE[:3], 1, 0, 0, 0]
    d.qvel[:] = STATE[3:]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)
    initial = np.tile(s0, (REPEATS, 1))
    n = int(round(SEG / DT))
    state, _ = rollout.rollout(m, d, initial, nstep=n)
    bounces = int(np.sum(np.diff(np.sign(np.diff(state[0, :, 3]))) > 0))  # z minima
    return best(lambda: rollout.rollout(m, d, initial, nstep=n)), bounces


def rust_cli_seconds(tmp):
    out, states = Path(tmp) / "ball.csv", Path(tmp) / "states.json"
    states.write_text(json.dumps([{"id": i, **dict(zip(KEYS, STATE))} for i in range(REPEATS)]))

    def run(duration):
        subprocess.run([str(BIN), "ball", "--state-file", str(states), "--duration", str(duration),
                        "--out", str(out)], check=True, capture_output=True)

    short = best(lambda: run(0.01), 5)
    return best(lambda: run(SEG)) - short, short


def main():
    sim_s = SEG * REPEATS
    mj, mj_bounces = mujoco_seconds()
    rows = [("MuJoCo mujoco.rollout (native)", mj, f"{mj_bounces} bounces in the first drop")]
    try:
        import pingpong

        sim = pingpong.Simulator()
        first = sim.ball_rollout(STATE, SEG, DT)
        rs_bounces = int(np.sum(np.diff(np.sign(np.diff(first[:, 3]))) > 0))
        ip = best(lambda: [sim.ball_rollout(STATE, SEG, DT) for _ in range(REPEATS)])
        rows.append(("pingpong in-process (Simulator.ball_rollout)", ip, f"{rs_bounces} bounces in the first drop"))
    except ImportError:
        print("(the Python package is not installed: no in-process figure; pip install ./python)")
    with tempfile.TemporaryDirectory() as tmp:
        cli, short = rust_cli_seconds(tmp)
    rows.append(("pingpong ball CLI, CSV written", cli, f"start-up {short * 1e3:.1f} ms subtracted"))
    print(f"simulated {sim_s:g} s ({REPEATS} drops of {SEG:g} s), dt {DT * 1e3:g} ms, one thread each")
    for name, secs, note in rows:
        print(f"{name:46s} {sim_s / secs:9.0f}x real time  ({secs / sim_s * 1e3:7.3f} ms per simulated s ... {note})"
              .replace(" ... ", "; "))
    print(f"pingpong in-process / MuJoCo: {mj / rows[1][1]:.2f}x" if len(rows) == 3 else "")
    print(f"pingpong CLI / MuJoCo:        {mj / cli:.2f}x")


if __name__ == "__main__":
    main()
