"""pingpong: a closed-loop simulator for robotic table tennis driven by event-camera perception.

`TableTennisEnv` and `VectorEnv` step the product's own trial loop (physics, event cameras, a
tracker under STARE with its latency, the policy, the 200 Hz command latch) from Python;
`BuiltinPolicy` plays the built-in policies on their observations; `Simulator` is the configured
rig they share; `evaluate` plays a Python policy through the batch harness.
"""

import gymnasium as _gym

from ._core import (
    COMMAND_PERIOD_US,
    POLICY_PERIOD_US,
    BuiltinPolicy,
    Simulator,
    Trial,
    perception_presets,
    robots,
    trial_seed,
)
from .env import TableTennisEnv, config_sets, make_simulator
from .evaluate import evaluate
from .vector import VectorEnv

__all__ = [
    "COMMAND_PERIOD_US",
    "POLICY_PERIOD_US",
    "BuiltinPolicy",
    "Simulator",
    "TableTennisEnv",
    "Trial",
    "VectorEnv",
    "config_sets",
    "evaluate",
    "make_simulator",
    "perception_presets",
    "robots",
    "trial_seed",
]

_gym.register(id="pingpong/TableTennis-v0", entry_point="pingpong.env:TableTennisEnv")
