"""point_bench: passenger-instruction-driven driving over verifiable planners.

The Python face of point (https://example.invalid/point): check and run
schedules in point's typed DSL, interpret instructions with any backend of
the ``point-bench`` CLI, load scenarios (native, CommonRoad, nuPlan,
Argoverse 2), run closed-loop episodes, run the POINT benchmark, and drive
an external simulator with :class:`Driver`.

Types are plain Python objects (dicts, lists) and arrays are NumPy. Long
calls release the GIL and stop on Ctrl-C; errors are
:class:`point_bench.errors.Error` subclasses (bad input is also a
``ValueError``).

The shipped dataset is found in this order: the ``data=`` argument, the
``POINT_DATA`` environment variable, package data installed with the
wheel (``point_bench/data/point``), then a repository checkout (the
working directory or a folder above it, then the checkout the wheel was
built from). See :func:`data_dir`.
"""

from . import errors
from ._native import (
    Diagnostic,
    Driver,
    Interpretation,
    RunResult,
    Scenario,
    Schedule,
    __version__,
    bench,
    check,
    data_dir,
    interpret,
    load_scenario,
    merge,
    run,
    schema,
)
from .errors import (
    BackendError,
    BenchError,
    Error,
    InvalidInput,
    ScenarioError,
    ScheduleError,
)

__all__ = [
    "BackendError",
    "BenchError",
    "Diagnostic",
    "Driver",
    "Error",
    "Interpretation",
    "InvalidInput",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Schedule",
    "ScheduleError",
    "__version__",
    "bench",
    "check",
    "data_dir",
    "errors",
    "interpret",
    "load_scenario",
    "merge",
    "run",
    "schema",
]
