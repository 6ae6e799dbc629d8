"""pingpong: a closed-loop simulator for robotic table tennis driven by event-camera perception.

`TableTennisEnv` and `VectorEnv` step the product's own trial loop (physics, event cameras, a
tracker under STARE with its latency, the policy, the 200 Hz command latch) from Python;
`BuiltinPolicy` plays the built-in policies on their observations; `BallPredictor` is
planner-kf's ball predictor for Python policies; `Simulator` is the configured rig they share;
`evaluate` plays a Python policy through the batch harness.
`pingpong.tracker` is the external-tracker client (numpy only).

The names load on first use, so `import pingpong.tracker` needs neither the native module nor
Gymnasium (a tracker process runs from the source folder alone).
"""

from importlib import import_module as _import

_NAMES = {
    "COMMAND_PERIOD_US": "._core",
    "POLICY_PERIOD_US": "._core",
    "BallPredictor": "._core",
    "BuiltinPolicy": "._core",
    "Simulator": "._core",
    "Trial": "._core",
    "perception_presets": "._core",
    "robots": "._core",
    "trial_seed": "._core",
    "TableTennisEnv": ".env",
    "config_sets": ".env",
    "make_simulator": ".env",
    "VectorEnv": ".vector",
    "evaluate": ".evaluate",
}

__all__ = sorted(_NAMES)


def __getattr__(name):
    if name in _NAMES:
        value = getattr(_import(_NAMES[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pingpong' has no attribute {name!r}")


def __dir__():
    return __all__


try:  # the Gymnasium id, where Gymnasium is installed
    import gymnasium as _gym

    _gym.register(id="pingpong/TableTennis-v0", entry_point="pingpong.env:TableTennisEnv")
except ImportError:
    pass
