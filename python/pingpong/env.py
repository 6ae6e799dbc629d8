"""`TableTennisEnv`: one closed-loop trial of the pingpong simulator as a `gymnasium.Env`.

The environment is the product's own trial loop (the same `TrialState` `pingpong batch` runs),
stepped from Python: physics at 1 kHz, the event cameras, the tracker under STARE with its
latency, then the policy decision this environment hands to the agent, and the command latch at
200 Hz. Nothing here re-implements the loop.
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core

REWARDS = ("sparse", "shaped")
ACTIONS = ("joint", "hit", "residual", "builtin")
# the hit action's bounds after t_hit (the native side's): bat centre x, y, z (m), face normal
# nx, ny, nz, bat speed along the normal (m/s)
HIT_LOW = (-1.0, -2.6, -0.3, -1.0, -1.0, -1.0, 0.0)
HIT_HIGH = (1.0, -0.9, 1.0, 1.0, 1.0, 1.0, 8.0)
# the residual action's bounds (the native side's): dt_ms, dx, dy, dz (m), tilt (rad), dspeed (m/s)
RESIDUAL_HIGH = (30.0, 0.1, 0.1, 0.1, 0.5, 2.0)


def check_choice(name: str, value, allowed) -> None:
    """ValueError naming the argument unless `value` is one of `allowed`."""
    if value not in allowed:
        raise ValueError(f"{name}={value!r} is unknown: allowed {', '.join(map(repr, allowed))}")


def reward_of(kind: str, legal_return, closest_m, landing_error_m, done):
    """The reward of a step (scalars, or arrays over a vector environment's trials): see
    TableTennisEnv's `reward`. `landing_error_m` is NaN before a landing; `closest_m` is 0 once
    the bat met the ball."""
    legal = np.asarray(legal_return, dtype=np.float64)
    if kind == "sparse":
        return legal * done
    hit = np.asarray(closest_m) == 0.0
    landing = np.nan_to_num(landing_error_m, nan=3.0)
    return (legal + np.where(hit, 0.5 - np.minimum(landing, 3.0), -np.minimum(closest_m, 1.0))) * done


def config_sets(config: Mapping[str, Any], prefix: str = "") -> list[str]:
    """A nested dict of configuration keys as the CLI's `--set KEY=VALUE` overrides.

    >>> config_sets({"perception": {"latency": {"mean_ms": 40}}})
    ['perception.latency.mean_ms=40']
    """
    out = []
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.extend(config_sets(value, name + "."))
        else:
            # a JSON number, string, bool or list is the TOML value with the same meaning
            out.append(f"{name}={json.dumps(value)}")
    return out


def make_simulator(
    config: str | Mapping[str, Any] | None = None,
    sets: Sequence[str] = (),
    perception: str | None = None,
    robot: str | None = None,
) -> _core.Simulator:
    """The rig, configured as the CLI configures it: the embedded defaults, the `robot`, a TOML
    file (`config` as a path) or a dict of keys (`config` as a mapping), the `perception`
    preset, then the `sets` ("KEY=VALUE", as `--set`). Raises ValueError naming the key."""
    path = None
    extra: list[str] = []
    if isinstance(config, Mapping):
        extra = config_sets(config)
    elif config is not None:
        path = str(config)
    return _core.Simulator(path, extra + list(sets), perception, robot)


class TableTennisEnv(gym.Env):
    """One trial of robotic table tennis, seen through event perception with its latency.

    Parameters
    ----------
    config, sets, perception, robot:
        The configuration, as `make_simulator` takes it (the CLI's `--config`, `--set`,
        `--perception`, `--robot`).
    action:
        ``"joint"``: joint position and velocity targets [q (n), qd (n)], the command the arm's
        servo follows, bounded by the URDF's limits. ``"hit"``: a hit plan [t_hit (s since
        launch), bat centre x, y, z (m), face normal nx, ny, nz (any length), bat speed along
        the normal (m/s)], executed by the product's IK and Ruckig as planner-kf executes its
        own: a new plan replans the swing, after t_hit the arm returns to the ready pose; a
        t_hit not after now (or a zero normal) asks for nothing new. ``"residual"``: a correction of the built-in planner's hit plans
        (`policy`, default the configured ``planner-kf``; ``planner`` too) [dt_ms (the hit time,
        +-30), dx, dy, dz (the hit point, +-0.1 m), tilt (the face about the table's x axis,
        +-0.5 rad), dspeed (the bat speed, +-2 m/s)], taken by every plan after it; all zeros
        is planner-kf exactly. ``"builtin"``: no action (an empty array); the
        built-in policy plays.
    observe:
        ``"estimate"``: the latest estimate perception has published. ``"truth"``: the true
        ball at the latest physics instant in its place (ages from that instant), the ablation.
    decision_hz:
        200: a step is one command period (5 ms, ten 500 us policy ticks; the action is the
        command of the first tick, which the latch passes to the arm at once). 2000: a step is
        one policy tick (500 us; the latch takes the latest every 5 ms).
    history:
        K, the estimates in ``obs["history"]`` (rows [valid, x, y, z, age_in, age_out], oldest
        first, zero rows before the first).
    event_windows:
        Also return, in ``info["event_windows"]``, the events each camera's tracker was given in
        the cycle of the latest estimate: two (N, 4) int64 arrays of rows [t_us, x, y, on]
        (empty before the first estimate and with the oracle), for end-to-end perception
        learning.
    rerun:
        A path: every trial is written at its end as a rerun replay (.rrd), as
        ``pingpong batch --rerun`` writes one; ``{trial}`` in the path is the trial number.
    reward:
        ``"sparse"``: 1 at the step the referee calls a legal return, else 0. ``"shaped"``: at
        the trial's last step, 1 for a legal return; for a ball hit, plus 0.5 less the return's
        landing distance to the target (m, capped at 3, the table being 2.74 m long; 3 for a
        ball that never landed, e.g. in the net, or landed on the robot's side); for a ball missed, less the closest
        bat-ball distance (m, capped at 1).

    Trials: ``reset(seed=S)`` starts trial 0 of the batch seeded S (the launch, camera noise
    and latency draws of ``pingpong batch --seed S`` trial 0); each later ``reset()`` without a
    seed starts the next trial of that batch (1, 2, ...); ``options={"trial": i}`` picks trial
    i. ``info`` has ``trial``, ``seed`` (the batch seed), ``time_s`` and, at the end,
    ``outcome`` and ``record`` (the trial's row of ``trials.csv``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 200}
    # the picture: side and top views of the scene, then each camera's latest event window

    def __init__(
        self,
        config: str | Mapping[str, Any] | None = None,
        sets: Sequence[str] = (),
        perception: str | None = None,
        robot: str | None = None,
        action: str = "joint",
        observe: str = "estimate",
        decision_hz: int = 200,
        history: int = 8,
        reward: str = "sparse",
        policy: str | None = None,
        render_mode: str | None = None,
        rerun: str | None = None,
        event_windows: bool = False,
    ):
        check_choice("action", action, ACTIONS)
        check_choice("reward", reward, REWARDS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is unknown: allowed None, 'rgb_array'")
        if not isinstance(history, int) or isinstance(history, bool) or history < 0:
            raise ValueError(f"history={history!r}: expected an int >= 0")
        self.simulator = make_simulator(config, sets, perception, robot)
        self._settings = dict(
            action=action, observe=observe, decision_hz=int(decision_hz), history=history, policy=policy
        )
        self.reward_kind = reward
        self.render_mode = render_mode
        self.rerun = None if rerun is None else str(rerun)
        self.event_windows = bool(event_windows)
        # trials traced for a replay by evaluate() (rerun= traces them all)
        self.trace_trials: set[int] | None = None
        # the settings checked now, with the native side's messages
        _core.check_settings(**self._settings)
        self._trial: _core.Trial | None = None
        self.action_space = action_space(self.simulator, action)
        self.observation_space = observation_space(self.simulator, history)
        self._batch_seed = 0
        self._next_trial = 0

    # -- gymnasium API ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            if not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed={seed!r}: expected an int >= 0")
            self._batch_seed = int(seed)
            self._next_trial = 0
        options = dict(options or {})
        trial = options.pop("trial", None)
        if options:
            raise ValueError(f"options: unknown keys {sorted(options)}: allowed 'trial'")
        if trial is not None:
            if not isinstance(trial, (int, np.integer)) or trial < 0:
                raise ValueError(f"options['trial']={trial!r}: expected an int >= 0")
            self._next_trial = int(trial)
        index = self._next_trial
        self._next_trial += 1
        self._trial = None  # a failed reset leaves no half-made trial behind
        trace = self.rerun is not None or (self.trace_trials is not None and index in self.trace_trials)
        self._trial = _core.Trial(self.simulator, self._batch_seed, index, trace=trace, **self._settings)
        self.last_record = None
        return self._trial.observation(), self._info()

    def step(self, action):
        t = self._trial
        if t is None:
            raise RuntimeError("step() before reset()")
        a = np.asarray(action, dtype=np.float64)
        if a.ndim != 1:
            raise ValueError(f"action has shape {a.shape}: expected {self.action_space.shape}")
        t.step(np.ascontiguousarray(a))
        terminated, truncated = t.terminated, t.truncated
        reward = self._reward(t, terminated or truncated)
        obs, info = t.observation(), self._info()
        if terminated or truncated:
            # the trial's record (and trace) for evaluate() and the replay
            self.last_record = t.take_record()
            if self.rerun is not None:
                _core.write_replay(self.simulator, [self.last_record], self.rerun.format(trial=t.index))
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self._trial is None:
            return None
        from .render import scene_picture

        camera = json.loads(self.simulator.config_json)["camera"]
        return scene_picture(self._trial, (camera["width"], camera["height"]))

    # -- helpers ------------------------------------------------------------------------------

    @property
    def trial(self) -> _core.Trial | None:
        """The native trial being played (its record, outcome, closest distance)."""
        return self._trial

    def _reward(self, t: _core.Trial, done: bool) -> float:
        landing = math.nan if t.landing_error_m is None else t.landing_error_m
        return float(reward_of(self.reward_kind, t.legal_return, t.closest_m, landing, done))

    def _info(self) -> dict:
        t = self._trial
        info = {"trial": t.index, "seed": self._batch_seed, "time_s": t.time_s}
        if self.event_windows:
            info["event_windows"] = t.event_windows()
        if t.done:
            record = t.record()
            info["outcome"] = record["outcome"]
            info["record"] = record
        return info


def action_space(sim: _core.Simulator, action: str) -> spaces.Box:
    lower, upper, velocity = (np.asarray(x, dtype=np.float64) for x in sim.joint_limits)
    if action == "joint":
        return spaces.Box(np.concatenate([lower, -velocity]), np.concatenate([upper, velocity]), dtype=np.float64)
    if action == "hit":
        return spaces.Box(
            np.array((0.0, *HIT_LOW)), np.array((sim.horizon_s, *HIT_HIGH)), dtype=np.float64
        )
    if action == "residual":
        high = np.array(RESIDUAL_HIGH)
        return spaces.Box(-high, high, dtype=np.float64)
    return spaces.Box(0.0, 0.0, shape=(0,), dtype=np.float64)


def observation_space(sim: _core.Simulator, history: int) -> spaces.Dict:
    inf = math.inf
    n = sim.dof
    return spaces.Dict(
        {
            "estimate": spaces.Box(-inf, inf, shape=(3,), dtype=np.float64),
            "estimate_age": spaces.Box(0.0, inf, shape=(2,), dtype=np.float64),
            "has_estimate": spaces.Discrete(2),
            "history": spaces.Box(-inf, inf, shape=(history, 6), dtype=np.float64),
            "q": spaces.Box(-inf, inf, shape=(n,), dtype=np.float64),
            "qd": spaces.Box(-inf, inf, shape=(n,), dtype=np.float64),
            "time": spaces.Box(0.0, inf, shape=(1,), dtype=np.float64),
        }
    )
