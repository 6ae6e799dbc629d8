"""Type stubs of the native module `pingpong._core` (the Rust binding over the product's loop)."""

from os import PathLike
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

POLICY_PERIOD_US: int
COMMAND_PERIOD_US: int

Observation = dict[str, Any]

class Simulator:
    """A configured rig, loaded as the CLI loads its configuration; ValueError names the key."""

    def __init__(
        self,
        config: str | PathLike[str] | None = None,
        sets: list[str] = ...,
        perception: str | None = None,
        robot: str | None = None,
    ) -> None: ...
    @property
    def config_json(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_limits(self) -> tuple[list[float], list[float], list[float]]:
        """(lower, upper, velocity) per joint, rad and rad/s."""
    @property
    def ready_q(self) -> list[float]: ...
    @property
    def horizon_s(self) -> float: ...
    @property
    def target_xy(self) -> tuple[float, float]: ...
    @property
    def events(self) -> bool: ...
    def solve_pose(self, position: list[float], normal: list[float]) -> tuple[list[float], bool]:
        """Joint positions putting the bat's centre at `position` facing `normal`: (q, reachable)."""
    def plan_motion(
        self,
        q: list[float],
        qd: list[float],
        qdd: list[float],
        target_q: list[float],
        target_qd: list[float] | None = None,
        min_duration_s: float = 0.0,
    ) -> Motion:
        """A jerk-limited Ruckig trajectory with the built-in policies' limits."""

class Motion:
    @property
    def duration_s(self) -> float: ...
    def at(self, t: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(q, qd, qdd) t seconds after the start."""

class BallPredictor:
    """planner-kf's ball predictor: the product's estimator (a least-squares flight per segment,
    gated against outliers, carried through the bounce) and flight model (gravity, drag, the
    table's bounce)."""

    def __init__(self, stamp: str = "capture") -> None:
        """`stamp="capture"` places each estimate at its capture time (latency compensated);
        `"arrival"` at its arrival (the naive ablation). Anything else: ValueError."""
    def reset(self) -> None:
        """Forgets every estimate (a new trial)."""
    def update(self, t_in: float, t_out: float, xyz: Sequence[float]) -> bool:
        """Adds an estimate captured at t_in, published at t_out (s) at xyz (m); whether it
        changed the fit (False if not newer than the last, or an outlier). Non-finite values or
        t_out < t_in: ValueError."""
    @property
    def measurements(self) -> int:
        """Estimates of the current flight segment backing the fit."""
    def fit(self) -> tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
        """(t, position, velocity) at the newest estimate's time, or None before a fit."""
    def crossing(
        self, y_plane: float, horizon_s: float = 1.5
    ) -> tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
        """The fitted flight flown on to its first crossing of y = y_plane within horizon_s:
        (t, position, velocity), or None."""

class Record:
    """A finished trial's record (and trace), for `write_batch` and `write_replay`."""

    @property
    def trial(self) -> int: ...
    @property
    def outcome(self) -> str: ...
    @property
    def traced(self) -> bool: ...

class Trial:
    """One closed-loop trial, stepped one decision period at a time."""

    def __init__(
        self,
        simulator: Simulator,
        seed: int,
        index: int,
        action: str = "joint",
        observe: str = "estimate",
        decision_hz: int = 200,
        history: int = 8,
        policy: str | None = None,
        trace: bool = False,
    ) -> None: ...
    def step(self, action: npt.NDArray[np.float64] | None = None) -> None: ...
    def run_to_end(self) -> None:
        """The trial to its end in one native call (the built-in policy's loop)."""
    def observation(self) -> Observation: ...
    def record(self) -> dict[str, Any]:
        """The trial's row of trials.csv, as of now."""
    def take_record(self) -> Record: ...
    def scene(self) -> tuple[list[float], list[float], list[float], list[list[float]]]: ...
    def event_windows(self) -> list[npt.NDArray[np.int64]]:
        """Per camera, the (N, 4) rows [t_us, x, y, on] its tracker had for the latest estimate."""
    @property
    def index(self) -> int: ...
    @property
    def time_s(self) -> float: ...
    @property
    def done(self) -> bool: ...
    @property
    def terminated(self) -> bool: ...
    @property
    def truncated(self) -> bool: ...
    @property
    def outcome(self) -> str | None: ...
    @property
    def legal_return(self) -> bool: ...
    @property
    def closest_m(self) -> float: ...
    @property
    def landing_error_m(self) -> float | None: ...
    @property
    def failed(self) -> bool: ...

class TrialBatch:
    """n trials stepped together, in parallel, with next-step autoreset."""

    def __init__(
        self,
        simulator: Simulator,
        num_envs: int,
        seed: int,
        threads: int = 1,
        action: str = "joint",
        observe: str = "estimate",
        decision_hz: int = 200,
        history: int = 8,
        policy: str | None = None,
    ) -> None: ...
    def reset(self, seed: int) -> Observation: ...
    def step(self, actions: npt.NDArray[np.float64]) -> tuple[Observation, dict[str, npt.NDArray[Any]]]: ...
    def records(self) -> list[dict[str, Any]]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def trials(self) -> list[int]: ...

class BuiltinPolicy:
    """A built-in policy acting on a TableTennisEnv observation (action="joint")."""

    def __init__(self, simulator: Simulator, name: str | None = None) -> None: ...
    def reset(self) -> None: ...
    def act(self, obs: Observation) -> npt.NDArray[np.float64]: ...
    @property
    def name(self) -> str: ...

def trial_seed(seed: int, index: int) -> int: ...
def perception_presets() -> list[str]: ...
def robots() -> list[str]: ...
def check_settings(
    action: str = "joint", observe: str = "estimate", decision_hz: int = 200, history: int = 8, policy: str | None = None
) -> None: ...
def write_batch(
    simulator: Simulator, seed: int, records: list[Record], out: str, policy: str, rerun: str | None = None
) -> str: ...
def write_replay(simulator: Simulator, records: list[Record], path: str) -> None: ...
