"""`VectorEnv`: n trials of the closed loop stepped together in Rust (one call per batched step,
the GIL released, the trials in parallel on `threads` threads), on Gymnasium's `VectorEnv` API
with next-step autoreset. Environment j plays trials j, j + n, j + 2n, ... of the batch seeded by
`reset(seed=S)`; the results do not depend on `threads`."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv as _GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import ACTIONS, REWARDS, action_space, check_choice, make_simulator, observation_space, reward_of


class VectorEnv(_GymVectorEnv):
    """`num_envs` copies of `TableTennisEnv` (same parameters) in one native batch."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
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
        threads: int = 1,
    ):
        check_choice("action", action, ACTIONS)
        check_choice("reward", reward, REWARDS)
        for name, v in (("num_envs", num_envs), ("threads", threads)):
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name}={v!r}: expected an int >= 1")
        self.simulator = make_simulator(config, sets, perception, robot)
        self.num_envs = int(num_envs)
        self.reward_kind = reward
        self._batch = _core.TrialBatch(
            self.simulator,
            self.num_envs,
            0,
            threads=int(threads),
            action=action,
            observe=observe,
            decision_hz=int(decision_hz),
            history=history,
            policy=policy,
        )
        self.single_action_space = action_space(self.simulator, action)
        self.single_observation_space = observation_space(self.simulator, history)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._seed = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"options: unknown keys {sorted(options)}: VectorEnv.reset takes none")
        if seed is not None:
            if not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed={seed!r}: expected an int >= 0")
            self._seed = int(seed)
        obs = self._batch.reset(self._seed)
        return obs, {"trial": np.asarray(self._batch.trials, dtype=np.int64)}

    def step(self, actions):
        a = np.ascontiguousarray(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1))
        obs, status = self._batch.step(a)
        done = status["terminated"] | status["truncated"]
        reward = reward_of(self.reward_kind, status["legal_return"], status["closest_m"],
                           status["landing_error_m"], done)
        info = {"trial": status["trial"].astype(np.int64)}
        return obs, reward, status["terminated"], status["truncated"], info

    def records(self) -> list[dict]:
        """The records (rows of trials.csv) of the trials the environments are playing."""
        return self._batch.records()
