"""Type stubs of the hclbf extension (the Rust crate in python/src/lib.rs)."""

from typing import Any, Literal, Mapping, Optional, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

ArrayLike2 = Union[npt.NDArray[np.float64], Sequence[float]]
FilterName = Literal["none", "paper", "barrier", "clf-cbf"]
__version__: str  # the package version, as in pyproject.toml

PolicyName = Literal["goal", "adversarial", "adversarial-gradient", "random", "learned", "external"]

from ._status import Status as Status
from .episode import EpisodeWriter as EpisodeWriter, write_episode as write_episode

class Robot(TypedDict):
    radius: float  # m, the body around the tracked point
    speed: float  # m/s, the bound on every command
    tracking: float  # m, the bound on |arm - reference|

class Region(TypedDict, total=False):
    kind: Literal["keep-out", "keep-in", "goal"]
    box: list[float]  # [x0, x1, y0, y1], clipped to the workspace
    interval: list[float]  # [a, b] seconds
    goal: int  # goals only: index of the goal (F, a sequence's step, an until's, a patrol, a response)
    source: str  # the conjunct as printed STL
    relative: bool  # a later step of a sequence: the interval counts from the step before
    released_by: int  # the left side of an until: the goal whose reaching releases it

class FilterResult(TypedDict):
    nominal: npt.NDArray[np.float64]  # (2,) the nominal velocity (policy after admittance, or yours)
    command: npt.NDArray[np.float64]  # (2,) the filter's command
    next: npt.NDArray[np.float64]  # (2,) p + command * dt, as the filter checked it
    status: Status
    status_text: str  # the filter's words (infeasibility and fallback, escape)
    intervened: bool
    halvings: int
    saturated: bool  # the command was scaled onto the robot's speed bound
    v: float  # V(p) in the active phase
    phase: int
    goal: int

class StepResult(FilterResult):
    goal_point: npt.NDArray[np.float64]  # (2,) the goal point the scenario's policies steer to
    done: bool

class FilterSettings(TypedDict):
    kind: str
    k_alpha: float
    alpha: float
    dt: float
    u_max: float
    rho: float
    level: Union[str, float]  # "auto" or the fixed level
    levels: list[float]  # the level each phase's filter uses (empty for paper/none)

class PolicySettings(TypedDict, total=False):
    kind: str
    alpha: float  # the admittance the loop runs with (the actor's training alpha for learned)
    learned: dict[str, Any]  # learned only: path, pos_scale, vel_scale, admittance, actor {source, format, hash, spec}
    k: float
    d: float
    f_max: float
    admittance: float
    seed: int

class Scenario:
    @staticmethod
    def load(path: str) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def hash(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def workspace(self) -> tuple[tuple[float, float], tuple[float, float]]: ...
    @property
    def cell(self) -> float: ...
    @property
    def formula(self) -> str: ...
    @property
    def starts(self) -> npt.NDArray[np.float64]: ...
    @property
    def horizon(self) -> float: ...
    @property
    def robot(self) -> Robot: ...
    def regions(self) -> list[Region]: ...
    def random_starts(self, n: int, seed: int) -> npt.NDArray[np.float64]: ...
    def controller(
        self,
        filter: Optional[FilterName] = None,
        policy: Optional[PolicyName] = None,
        policy_path: Optional[str] = None,  # a learned actor (.safetensors/.onnx); implies "learned"
        **overrides: Union[float, int, str],
    ) -> Controller: ...

class Controller:
    @property
    def dt(self) -> float: ...
    @property
    def goal(self) -> int: ...
    @property
    def done(self) -> bool: ...
    @property
    def robot(self) -> Robot: ...
    def filter_settings(self) -> FilterSettings: ...
    def policy_settings(self) -> PolicySettings: ...
    def step(
        self,
        p: ArrayLike2,
        t: float,
        v: Optional[ArrayLike2] = None,
        nominal: Optional[ArrayLike2] = None,  # required for policy="external", refused otherwise
    ) -> StepResult: ...
    def observe(self, p: ArrayLike2, t: float) -> bool: ...
    def filter(self, p: ArrayLike2, u: ArrayLike2, t: float) -> FilterResult: ...
    def value(self, p: ArrayLike2, t: float) -> float: ...
    def reset(self) -> None: ...

def robustness(
    formula: str, signals: Mapping[str, Union[npt.NDArray[np.float64], Sequence[float]]], period: float
) -> npt.NDArray[np.float64]: ...

__all__: list[str]
