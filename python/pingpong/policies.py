"""Policies written against the environment's observation in numpy: baselines and examples
of the `act(obs) -> action` contract (`reset()` starts a trial)."""

from __future__ import annotations

import json
import math

import numpy as np


class NumpyBlocker:
    """The paper's blocker against the observation: the bat follows the latest estimate's
    (x, z) in the hitting plane (`policy.hit_plane_y`), its face toward the opponent tilted up
    by `policy.blocker_pitch_deg`; no prediction, no swing. Each new estimate gives a joint
    target by the rig's IK (`Simulator.solve_pose`) and a jerk-limited trajectory to it from
    where the last one is now (`Simulator.plan_motion`). For `action="joint"`."""

    X_RANGE = (-0.6, 0.6)
    Z_RANGE = (0.05, 0.6)

    def __init__(self, env):
        sim = env.simulator
        cfg = json.loads(sim.config_json)["policy"]
        pitch = math.radians(cfg["blocker_pitch_deg"])
        self.sim = sim
        self.plane_y = cfg["hit_plane_y"]
        self.normal = [0.0, math.cos(pitch), math.sin(pitch)]
        self.reset()

    def reset(self):
        self.motion, self.t0, self.last_t_in = None, 0.0, None

    def act(self, obs) -> np.ndarray:
        now = obs["time"][0]
        t_in = obs["time"][0] - obs["estimate_age"][0]
        if obs["has_estimate"] and t_in != self.last_t_in:  # a new estimate: a new target
            self.last_t_in = t_in
            x, _, z = obs["estimate"]
            p = [float(np.clip(x, *self.X_RANGE)), self.plane_y, float(np.clip(z, *self.Z_RANGE))]
            target = self.sim.solve_pose(p, self.normal)[0]
            if self.motion is None:
                start = (obs["q"], np.zeros_like(obs["q"]), np.zeros_like(obs["q"]))
            else:
                start = self.motion.at(now - self.t0)
            try:
                self.motion, self.t0 = self.sim.plan_motion(*start, target), now
            except ValueError:  # no trajectory (e.g. already there): keep the current one
                pass
        if self.motion is None:
            ready = np.asarray(self.sim.ready_q)
            return np.concatenate([ready, np.zeros_like(ready)])
        q, qd, _ = self.motion.at(now - self.t0)
        return np.concatenate([q, qd])
