"""The exceptions of point_bench.

Every error point_bench raises is a :class:`Error`. Bad input (a malformed
schedule, scenario, observation or argument) is also a :class:`ValueError`,
so ``except ValueError`` catches it as for any Python library. Messages are
those of the ``point-bench`` CLI.
"""

from typing import Any, List


class Error(Exception):
    """Base class of every point_bench error."""


class InvalidInput(Error, ValueError):
    """Bad input: an argument, an observation, a schedule or a scenario."""


class ScheduleError(InvalidInput):
    """A schedule that does not parse or does not pass the checker.

    ``diagnostics`` holds the checker's findings (:class:`point_bench.Diagnostic`).
    """

    diagnostics: List[Any]

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.diagnostics = []


class ScenarioError(InvalidInput):
    """A scenario file that cannot be read or converted; the message names
    the file, the element or row, and the reason."""


class BackendError(Error):
    """An LLM backend that cannot be set up (a missing model, a replay
    cache that does not exist, a local server that does not start)."""


class BenchError(Error):
    """A benchmark invocation that failed: the output folder cannot be
    written, its results belong to another dataset, or the dataset is not
    found."""


__all__ = ["Error", "InvalidInput", "ScheduleError", "ScenarioError", "BackendError", "BenchError"]
