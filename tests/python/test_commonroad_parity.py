"""Parity of point's CommonRoad importer with the CommonRoad project's own reader.

For every CommonRoad XML file in $POINT_SHARED_DATA/commonroad, the file is
read twice: by commonroad-io (``CommonRoadFileReader(path).open()``, the
reference) and by ``point-bench inspect PATH --raw`` (point's importer, the
file as written: its own points and time base, not resampled). Compared:

- the time step size ``dt`` (equal);
- lanelets: the same ids; per lanelet the centerline (``center_vertices``), the
  left and right bounds (same point count, every point within 1 cm), the
  predecessors, successors and the adjacent-left/right links;
- obstacles (dynamic + static): the same ids; per obstacle the position at
  its first, middle and last state (the file's own time steps) within 1 cm of
  ``obstacle.state_at_time(t).position`` (the shape's ``center`` where the
  file gives the position as a shape, as DEU_A9-3_1_T-1 does).

Environment:
  POINT_SHARED_DATA  shared data root (default: <repo>/../shared/data); the
                     tests fail, never skip, when its commonroad/ is missing
  POINT_BENCH        the point-bench binary (default:
                     $CARGO_TARGET_DIR/debug/point-bench, else
                     ~/.cache/point/target/debug/point-bench)
"""

from __future__ import annotations

import functools
import json
import math
import os
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
TOL_M = 0.01  # 1 cm
# The shared data set holds 53 CommonRoad files (commonroad/SOURCE.md); fewer
# means the data went missing, which must not pass as a smaller green run.
MIN_FILES = 53
# Mismatches listed in one failure message (the total is always given).
MAX_LISTED = 25

# Checks made, reported by conftest.py at the end of the run.
CHECKS = {"files": 0, "comparisons": 0}


def data_dir() -> Path:
    root = os.environ.get("POINT_SHARED_DATA") or str(REPO.parent / "shared" / "data")
    return Path(root) / "commonroad"


def bench_path() -> Path:
    if os.environ.get("POINT_BENCH"):
        return Path(os.environ["POINT_BENCH"])
    if os.environ.get("CARGO_TARGET_DIR"):
        return Path(os.environ["CARGO_TARGET_DIR"]) / "debug" / "point-bench"
    return Path.home() / ".cache" / "point" / "target" / "debug" / "point-bench"


def xml_files() -> list[Path]:
    d = data_dir()
    return sorted(d.glob("*.xml")) if d.is_dir() else []


FILES = xml_files()


def test_data_set_present():
    if not (data_dir().is_dir() and len(FILES) >= MIN_FILES):
        pytest.fail(_missing_data_message(), pytrace=False)


@functools.lru_cache(maxsize=1)
def _bench() -> str:
    exe = bench_path()
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        pytest.fail(
            f"point-bench binary {exe} is missing or not executable "
            "(build it with `cargo build -p point-bench --locked`, "
            "or set POINT_BENCH)",
            pytrace=False,
        )
    return str(exe)


def load(path: Path):
    """(commonroad-io scenario, point-bench --raw JSON) for one file."""
    from commonroad.common.file_reader import CommonRoadFileReader

    exe = _bench()  # first, so a missing binary fails before any reading
    with warnings.catch_warnings():
        # The reader logs notices (2018b intersections' successorLeft etc. are
        # "of deprecated format, thus mapped to outgoingLeft") and could warn;
        # what this test judges is the comparison below.
        warnings.simplefilter("ignore")
        scenario, _problems = CommonRoadFileReader(str(path)).open()
    proc = subprocess.run(
        [exe, "inspect", str(path), "--raw"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, (
        f"point-bench inspect {path.name} --raw exited {proc.returncode}:\n{proc.stderr}"
    )
    lines = [line for line in proc.stdout.splitlines() if line.strip()]
    assert lines, f"point-bench inspect {path.name} --raw printed nothing"
    return scenario, json.loads(lines[-1])


def _fail_on(problems: list[str], what: str, path: Path):
    if problems:
        listed = "\n  ".join(problems[:MAX_LISTED])
        more = f"\n  ... and {len(problems) - MAX_LISTED} more" if len(problems) > MAX_LISTED else ""
        pytest.fail(
            f"{path.name}: {len(problems)} {what} mismatch(es), "
            f"point-bench vs commonroad-io:\n  {listed}{more}",
            pytrace=False,
        )


def _compare_polyline(name: str, ours, theirs, problems: list[str]):
    theirs = np.asarray(theirs, dtype=float).tolist()
    CHECKS["comparisons"] += 1
    if len(ours) != len(theirs):
        problems.append(f"{name}: {len(ours)} points vs {len(theirs)}")
        return
    for i, ((x, y), (cx, cy)) in enumerate(zip(ours, theirs)):
        CHECKS["comparisons"] += 1
        d = math.hypot(x - cx, y - cy)
        if not d <= TOL_M:
            problems.append(f"{name}[{i}]: ({x!r}, {y!r}) vs ({cx!r}, {cy!r}), {d:.4f} m apart")


def _xy(position) -> tuple[float, float]:
    """A commonroad-io state position as (x, y): a point, or a shape's center."""
    if isinstance(position, np.ndarray):
        return float(position[0]), float(position[1])
    center = getattr(position, "center", None)
    if center is None:
        raise TypeError(f"no point or center in position {position!r}")
    if hasattr(center, "x") and hasattr(center, "y"):  # shapely Point
        return float(center.x), float(center.y)
    return float(center[0]), float(center[1])


def _adjacent(lanelet, side: str):
    """commonroad-io's adjacent link in point's form: [id, same direction] or None."""
    ref = getattr(lanelet, f"adj_{side}")
    if ref is None:
        return None
    return [int(ref), bool(getattr(lanelet, f"adj_{side}_same_direction"))]


def _missing_data_message() -> str:
    d = data_dir()
    if not d.is_dir():
        return (
            f"CommonRoad data directory {d} does not exist "
            "(set POINT_SHARED_DATA to the shared data root that holds commonroad/)"
        )
    return f"{d} holds {len(FILES)} CommonRoad XML files, expected at least {MIN_FILES}"


# One file's readings, shared by the tests of that file (module scope: pytest
# runs all tests of one file before the next, so each file is read once).
# Without data, each test runs once on a stand-in and fails naming the path:
# an empty parameter list would only skip.
@pytest.fixture(
    scope="module",
    params=[pytest.param(p, id=p.name) for p in FILES] or [pytest.param(None, id="no-data")],
)
def scenario_file(request):
    path = request.param
    if path is None:
        pytest.fail(_missing_data_message(), pytrace=False)
    scenario, ours = load(path)
    CHECKS["files"] += 1
    return path, scenario, ours


def test_dt(scenario_file):
    path, scenario, ours = scenario_file
    CHECKS["comparisons"] += 1
    if ours["dt"] != scenario.dt:
        pytest.fail(
            f"{path.name}: dt {ours['dt']!r} (point-bench) vs {float(scenario.dt)!r} (commonroad-io)",
            pytrace=False,
        )


def test_lanelets(scenario_file):
    path, scenario, ours = scenario_file
    net = scenario.lanelet_network
    theirs = {lanelet.lanelet_id: lanelet for lanelet in net.lanelets}
    mine = {lanelet["id"]: lanelet for lanelet in ours["lanelets"]}
    CHECKS["comparisons"] += 2
    assert len(ours["lanelets"]) == len(net.lanelets), (
        f"{path.name}: {len(ours['lanelets'])} lanelets (point-bench) "
        f"vs {len(net.lanelets)} (commonroad-io)"
    )
    assert mine.keys() == theirs.keys(), (
        f"{path.name}: lanelet ids only in point-bench {sorted(mine.keys() - theirs.keys())}, "
        f"only in commonroad-io {sorted(theirs.keys() - mine.keys())}"
    )
    problems: list[str] = []
    for lid, ref in theirs.items():
        lane = mine[lid]
        _compare_polyline(f"lanelet {lid} center", lane["center"], ref.center_vertices, problems)
        _compare_polyline(f"lanelet {lid} left", lane["left"], ref.left_vertices, problems)
        _compare_polyline(f"lanelet {lid} right", lane["right"], ref.right_vertices, problems)
        for key, value in (
            ("predecessors", sorted(int(i) for i in ref.predecessor)),
            ("successors", sorted(int(i) for i in ref.successor)),
        ):
            CHECKS["comparisons"] += 1
            if sorted(lane[key]) != value:
                problems.append(f"lanelet {lid} {key}: {sorted(lane[key])} vs {value}")
        for side in ("left", "right"):
            CHECKS["comparisons"] += 1
            if lane[f"adjacent_{side}"] != _adjacent(ref, side):
                problems.append(
                    f"lanelet {lid} adjacent_{side}: {lane[f'adjacent_{side}']} "
                    f"vs {_adjacent(ref, side)}"
                )
    _fail_on(problems, "lanelet", path)


def test_obstacles(scenario_file):
    path, scenario, ours = scenario_file
    theirs = {o.obstacle_id: o for o in [*scenario.dynamic_obstacles, *scenario.static_obstacles]}
    mine = {o["id"]: o for o in ours["obstacles"]}
    CHECKS["comparisons"] += 2
    assert len(ours["obstacles"]) == len(theirs), (
        f"{path.name}: {len(ours['obstacles'])} obstacles (point-bench) vs {len(theirs)} "
        f"(commonroad-io: {len(scenario.dynamic_obstacles)} dynamic + "
        f"{len(scenario.static_obstacles)} static)"
    )
    assert mine.keys() == theirs.keys(), (
        f"{path.name}: obstacle ids only in point-bench {sorted(mine.keys() - theirs.keys())}, "
        f"only in commonroad-io {sorted(theirs.keys() - mine.keys())}"
    )
    problems: list[str] = []
    for oid, ob in mine.items():
        states = sorted(ob["states"], key=lambda s: s["time_step"])
        CHECKS["comparisons"] += 1
        if not states:
            problems.append(f"obstacle {oid}: no states in point-bench's reading")
            continue
        # First, middle and last, once each (an obstacle may have one state).
        picks = {s["time_step"]: s for s in (states[0], states[len(states) // 2], states[-1])}
        for state in picks.values():
            t = state["time_step"]
            CHECKS["comparisons"] += 1
            ref = theirs[oid].state_at_time(t)
            if ref is None:
                problems.append(f"obstacle {oid} time step {t}: commonroad-io has no state")
                continue
            cx, cy = _xy(ref.position)
            d = math.hypot(state["x"] - cx, state["y"] - cy)
            if not d <= TOL_M:
                problems.append(
                    f"obstacle {oid} time step {t}: ({state['x']!r}, {state['y']!r}) "
                    f"vs ({cx!r}, {cy!r}), {d:.4f} m apart"
                )
    _fail_on(problems, "obstacle position", path)
