"""Shared fixtures of the wheel's tests: the repository's data and the
shared third-party data (``POINT_SHARED_DATA``, else ``../shared/data``
beside the repository). Nothing here skips: a missing piece fails."""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shared_data() -> Path:
    d = Path(os.environ.get("POINT_SHARED_DATA", REPO.parent / "shared" / "data"))
    if not (d / "commonroad").is_dir():
        pytest.fail(f"the shared data is not at {d}: set POINT_SHARED_DATA")
    return d


def without_timing(records):
    """Records with their wall-clock fields dropped, for comparisons."""
    out = []
    for r in records:
        r = dict(r)
        r.pop("timing", None)
        out.append(r)
    return out
