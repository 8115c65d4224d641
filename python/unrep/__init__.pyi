from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas

__version__: str

#: A Python controller's factory: called with the resolved scenario (a dict,
#: as the external node's start message carries it), it returns an object
#: whose ``step(time, measurement)`` answers with a command (docs/python.md).
ControllerFactory = Callable[[Dict[str, Any]], Any]

class ScenarioError(ValueError):
    """A scenario, hull or override that cannot run (the CLI's exit 2):
    the message names the file, the field, the value and the rule."""

class ControllerError(RuntimeError):
    """A Python controller raised (its exception is the __cause__), or
    answered what is no command: the message names ship, step and time."""

class Scenario:
    @staticmethod
    def load(path: str, profile: Optional[str] = None, seed: Optional[int] = None) -> Scenario: ...
    def with_(self, overrides: Optional[Mapping[str, float]] = None, **kwargs: float) -> Scenario: ...
    def keys(self) -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def profile(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def ships(self) -> List[str]: ...
    @property
    def overrides(self) -> List[Tuple[str, float]]: ...

class Run:
    @property
    def summary(self) -> Dict[str, Any]: ...
    @property
    def state_hash(self) -> str: ...
    @property
    def ships(self) -> List[str]: ...
    def series(self, ship: Optional[str] = None) -> Dict[str, np.ndarray]: ...
    def to_pandas(self, ship: Optional[str] = None) -> pandas.DataFrame: ...

class Log:
    channels: Dict[str, Dict[str, np.ndarray]]
    texts: Dict[str, Dict[str, np.ndarray]]
    truncated: bool
    def __getitem__(self, topic: str) -> Dict[str, np.ndarray]: ...
    def __contains__(self, topic: str) -> bool: ...
    def topics(self) -> List[str]: ...

def run(
    scenario: Scenario,
    seed: Optional[int] = None,
    profile: Optional[str] = None,
    controller: Any = None,
    ship: Optional[str] = None,
) -> Run: ...
def read_log(path: str) -> Log: ...

class Table:
    data: Dict[str, Any]
    rows: np.ndarray
    def to_pandas(self) -> pandas.DataFrame: ...
    def __len__(self) -> int: ...

def campaign(
    scenario: Scenario,
    controllers: Sequence[Union[str, ControllerFactory]] = ...,
    seeds: Iterable[int] = ...,
    progress: Union[bool, Callable[[int, int], None]] = True,
) -> Table: ...
def sweep(
    scenario: Scenario,
    vary: Union[str, Sequence[str]],
    controllers: Sequence[Union[str, ControllerFactory]] = ...,
    seeds: Iterable[int] = ...,
    progress: Union[bool, Callable[[int, int], None]] = True,
) -> Table: ...
def envelope(
    scenario: Scenario,
    seeds: Optional[Iterable[int]] = None,
    step_deg: float = 15.0,
    max_kn: float = 60.0,
    tol_kn: float = 0.5,
    controller: Optional[str] = None,
    progress: Union[bool, Callable[[int, int], None]] = True,
) -> Table: ...
def derive(hull: str, profile: str = "thesis-1996") -> Dict[str, Any]: ...
def maneuver(
    hull: str,
    kind: str = "turning",
    angle_deg: float = 35.0,
    speed_kn: Optional[float] = None,
    profile: str = "thesis-1996",
) -> Tuple[Dict[str, Any], Optional[Dict[str, np.ndarray]]]: ...
