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


G = 9.81
BALL_RADIUS = 0.02
BLADE_HALF_THICKNESS = 0.006


class HitPolicy:
    """A parametric hitting policy for `action="hit"`, on the mirror law: the ball's crossing of
    the hitting plane predicted by planner-kf's own predictor (`BallPredictor`: the product's
    estimator and flight model, fed each new estimate of the observation), an outgoing velocity
    that lands it on the target (`policy.target_xy`) after a flight of `flight_s` (gravity
    only), and the face normal and bat speed that turn the incoming velocity into it for a bat
    of restitution `restitution` (v_out = v_in + (1 + e) (s - n.v_in) n, so
    n = (v_out - v_in) / |v_out - v_in| and s = |v_out - v_in| / (1 + e) + n.v_in). Its
    parameters theta = (dt_ms, dz_m, flight_s, restitution): the hit time shifted by dt_ms and
    the bat centre dz_m above the predicted ball (behind it by the ball's radius and half the
    blade) correct the predictor's bias, the other two the return. `THETA0` is a weak start."""

    THETA0 = np.array([0.0, 0.0, 1.0, 0.3])
    PARAMETERS = ("dt_ms", "dz_m", "flight_s", "restitution")

    # estimates backing the fit before a plan (planner-kf's `policy.commit_estimates` default)
    MIN_ESTIMATES = 3
    # No new plan within this long of the planned hit (s): the hitter restarts its swing from
    # where the arm is, and a late restart leaves too little time for the requested speed (it
    # then swings at 60, 30 or 0 % of it). Measured, seed 2, 20 trials, THETA_FAIR: replanning to
    # the end returns 0, committing 100 ms before 0, 150 ms 7, 200 ms 13, 250 ms 12.
    COMMIT_S = 0.2
    # a fair parameter set: a 0.5 s return, the planner's bat restitution
    THETA_FAIR = np.array([0.0, 0.0, 0.5, 0.85])

    def __init__(self, env, theta=None):
        from ._core import BallPredictor

        sim = env.simulator
        cfg = json.loads(sim.config_json)["policy"]
        self.predictor = BallPredictor()
        self.y_plane = cfg["hit_plane_y"]
        self.target = np.array([*sim.target_xy, BALL_RADIUS])
        self.theta = np.asarray(self.THETA0 if theta is None else theta, dtype=np.float64)
        self.low, self.high = env.action_space.low, env.action_space.high
        # t_hit = 0 asks for nothing new (the rest: any value in bounds)
        self.hold = self.low.copy()
        self.hold[0] = 0.0
        self.reset()

    def reset(self):
        self.last, self.last_action = None, self.hold
        self.predictor.reset()

    def act(self, obs) -> np.ndarray:
        now = obs["time"][0]
        if self.last is not None and self.last[0] - now < self.COMMIT_S:
            return self.last_action  # committed: the swing is under way
        if not obs["has_estimate"]:
            return self.last_action
        t_in, t_out = now - obs["estimate_age"][0], now - obs["estimate_age"][1]
        if not self.predictor.update(t_in, t_out, obs["estimate"]):
            return self.last_action  # no new estimate (or an outlier): the same hit
        if self.predictor.measurements < self.MIN_ESTIMATES:
            return self.last_action
        pred = self.predictor.crossing(self.y_plane)
        if pred is None or pred[0] <= now or pred[2][1] > -0.5:
            return self.last_action  # not coming to the plane (yet)
        t_hit, ball, v_in = pred
        if self.last is not None and abs(t_hit - self.last[0]) < 3e-3 and np.abs(ball - self.last[1]).max() < 0.015:
            return self.last_action  # the same hit, to within 3 ms and 1.5 cm: no replan
        self.last = (t_hit, ball)
        dt_ms, dz, flight, e = self.theta
        flight, e = max(flight, 0.05), max(e, 0.05)
        d = self.target - ball
        v_out = np.array([d[0] / flight, d[1] / flight, d[2] / flight + 0.5 * G * flight])
        dv = v_out - v_in
        n = dv / np.linalg.norm(dv)
        speed = np.linalg.norm(dv) / (1 + e) + n @ v_in
        bat = ball + np.array([0.0, 0.0, dz]) - (BALL_RADIUS + BLADE_HALF_THICKNESS) * n
        a = np.concatenate([[t_hit + dt_ms * 1e-3], bat, n, [speed]])
        self.last_action = np.clip(a, self.low, self.high)
        return self.last_action
