"""The planner's trajectories (rsruckig, a pure-Rust port of Ruckig) against the official Ruckig
(its Python bindings, pip `ruckig==0.19.4`) on the same inputs.

`pingpong trajectory` plans what the planner plans for a swing: from any current state within
the limits to a target position and velocity (target acceleration 0), time-optimal or with a
minimum duration, per-joint velocity / acceleration / jerk limits. Both must agree on the
duration to 1e-9 s and on the state along the way to 1e-9 (rad, rad/s, rad/s^2): the same
algorithm in the same floating point. Position limits are left out: the free Ruckig ignores
them (a Ruckig Pro feature), the planner passes the URDF's.
"""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from ruckig import InputParameter, Result, Ruckig, Trajectory

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "pingpong"
pytestmark = pytest.mark.skipif(
    not BIN.exists(), reason=f"{BIN} missing: build it first (cargo build --release -p experiments --bins)")

# The RM65-class arm's limits (robots/rm65_bat.urdf) and the planner's acceleration / jerk.
V_MAX = [3.141593, 3.141593, 3.926991, 3.926991, 3.926991, 3.926991]
A_MAX = [25.0] * 6
J_MAX = [500.0] * 6
TIMES = np.linspace(0.0, 1.0, 41)


def requests(n, seed):
    rng = np.random.default_rng(seed)
    for k in range(n):
        v, a = np.array(V_MAX), np.array(A_MAX)
        req = {
            "current_position": rng.uniform(-2.0, 2.0, 6).tolist(),
            "current_velocity": (rng.uniform(-0.8, 0.8, 6) * v).tolist(),
            "current_acceleration": (rng.uniform(-0.8, 0.8, 6) * a).tolist(),
            "target_position": rng.uniform(-2.0, 2.0, 6).tolist(),
            "target_velocity": (rng.uniform(-0.8, 0.8, 6) * v).tolist(),
            "max_velocity": V_MAX,
            "max_acceleration": A_MAX,
            "max_jerk": J_MAX,
        }
        if k % 2:
            req["minimum_duration"] = float(rng.uniform(0.2, 1.5))
        yield req


def official(req):
    inp = InputParameter(6)
    for key in ("current_position", "current_velocity", "current_acceleration", "target_position",
                "target_velocity", "max_velocity", "max_acceleration", "max_jerk"):
        setattr(inp, key, req[key])
    inp.target_acceleration = [0.0] * 6
    if "minimum_duration" in req:
        inp.minimum_duration = req["minimum_duration"]
    traj = Trajectory(6)
    result = Ruckig(6).calculate(inp, traj)
    assert result in (Result.Working, Result.Finished), result
    return traj


def ours(req):
    out = subprocess.run([str(BIN), "trajectory", "--input", "-"], input=json.dumps(dict(req, times=TIMES.tolist())),
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("seed", [1, 2])
def test_the_port_plans_what_the_official_ruckig_plans(seed):
    worst_t = worst_x = 0.0
    for req in requests(60, seed):
        ref, got = official(req), ours(req)
        worst_t = max(worst_t, abs(ref.duration - got["duration"]))
        if "minimum_duration" in req:
            assert got["duration"] >= req["minimum_duration"] - 1e-9
        for s in got["samples"]:
            p, v, a = (np.array(x) for x in ref.at_time(min(s["t"], ref.duration)))
            for mine, theirs in ((s["position"], p), (s["velocity"], v), (s["acceleration"], a)):
                worst_x = max(worst_x, float(np.max(np.abs(np.array(mine) - theirs))))
    print(f"seed {seed}: worst duration difference {worst_t:.3g} s, worst state difference {worst_x:.3g}")
    assert worst_t < 1e-9
    assert worst_x < 1e-9


def test_a_bad_request_names_the_field():
    req = next(requests(1, 3))
    req["max_jerk"] = [500.0] * 5
    out = subprocess.run([str(BIN), "trajectory", "--input", "-"], input=json.dumps(req), capture_output=True, text=True)
    assert out.returncode == 2
    assert "max_jerk has 5 values" in out.stderr
