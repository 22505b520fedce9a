"""Type stubs of the compiled module ``point_bench._native`` (see the
package docstring; everything here is re-exported by ``point_bench``)."""

import os
import pathlib
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
ScheduleSource = Union[str, Mapping[str, Any], "Schedule"]
ContextArg = Union[None, Mapping[str, Any], "Scenario"]
Names = Union[str, Sequence[str]]

class Diagnostic:
    """One finding of the checker."""

    code: str
    name: str
    severity: str
    message: str
    help: str
    pointer: str
    span: Optional[Tuple[int, int]]
    line_column: Optional[Tuple[int, int]]
    def to_dict(self) -> Dict[str, Any]: ...

class Schedule:
    """A schedule with its source text."""

    @staticmethod
    def parse(source: ScheduleSource) -> "Schedule": ...
    def to_json(self) -> str: ...
    def to_text(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def behaviours(self) -> List[str]: ...
    @property
    def intents(self) -> List[Dict[str, Any]]: ...
    @property
    def steps(self) -> List[str]: ...
    def check(self, context: ContextArg = None) -> List[Diagnostic]: ...

class Interpretation:
    """What an interpreter made of an instruction."""

    behaviours: List[str]
    intents: List[Dict[str, Any]]
    schedule: Optional[Dict[str, Any]]
    diagnostics: List[Dict[str, Any]]
    fallback: bool
    repaired: bool
    usage: Dict[str, int]
    record: Dict[str, Any]

class Scenario:
    """A scenario: native, or imported from CommonRoad, nuPlan or Argoverse 2."""

    @property
    def name(self) -> str: ...
    @property
    def duration(self) -> float: ...
    @property
    def agent_count(self) -> int: ...
    @property
    def lane_count(self) -> int: ...
    @property
    def places(self) -> List[str]: ...
    @property
    def imported(self) -> bool: ...
    @property
    def metadata(self) -> Dict[str, Any]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...

class RunResult:
    """One closed-loop run and everything it left."""

    record: Dict[str, Any]
    metrics: Dict[str, Any]
    realization: Dict[str, Any]
    scores: Dict[str, float]
    trace: Dict[str, Any]
    ego: npt.NDArray[np.float64]
    agents: npt.NDArray[np.float64]
    agent_ids: List[int]

class Driver:
    """point's stack driving an external simulator."""

    def __init__(
        self,
        instruction: Optional[str] = None,
        schedule: Optional[ScheduleSource] = None,
        llm: str = "rules",
        model: Optional[str] = None,
        method: str = "ours",
        latency: float = 0.0,
        intents: Optional[List[str]] = None,
        target_speed: Optional[float] = None,
        place: Optional[str] = None,
        horizon: float = 60.0,
    ) -> None: ...
    def reset(self, observation: Mapping[str, Any]) -> Optional[Interpretation]: ...
    def step(self, observation: Mapping[str, Any]) -> Tuple[float, float]: ...
    def trace(self) -> List[Dict[str, Any]]: ...
    @property
    def interpretation(self) -> Optional[Interpretation]: ...

def check(schedule: ScheduleSource, context: ContextArg = None) -> List[Diagnostic]: ...
def schema() -> Dict[str, Any]: ...
def interpret(
    instruction: str,
    context: ContextArg = None,
    llm: str = "rules",
    model: Optional[str] = None,
    data: Optional[PathLike] = None,
    with_context: bool = True,
) -> Interpretation: ...
def data_dir(data: Optional[PathLike] = None) -> pathlib.Path: ...
def load_scenario(
    path: PathLike, format: Optional[str] = None, ego_agent: Optional[int] = None
) -> Scenario: ...
def run(
    scenario: Union[Scenario, PathLike],
    instruction: str,
    method: str = "ours",
    llm: str = "oracle",
    latency: float = 0.0,
    intents: Optional[List[str]] = None,
    target_speed: Optional[float] = None,
    place: Optional[str] = None,
    model: Optional[str] = None,
    seed: int = 0,
) -> RunResult: ...
def bench(
    split: str = "test",
    methods: Optional[Names] = None,
    llm: Optional[Names] = None,
    jobs: Optional[int] = None,
    out: Optional[PathLike] = None,
    limit: Optional[int] = None,
    filters: Optional[List[str]] = None,
    seed: int = 0,
    latency: str = "0",
    data: Optional[PathLike] = None,
    model: Optional[str] = None,
    shard: Optional[Tuple[int, int]] = None,
    real_data: Optional[PathLike] = None,
    progress: bool = False,
) -> List[Dict[str, Any]]: ...
def merge(dirs: Sequence[PathLike], out: PathLike) -> List[Dict[str, Any]]: ...
