"""point_bench.Driver on highway-env: the adapter's mapping, the evaluator and the command set.

These tests import `point_bench` and `highway_env` unconditionally: without
either, collection fails (CI must not pass silently).

- Mapping tests step a real `highway-v0` and compare the adapter's
  observation and action with values computed by hand from highway-env's
  vehicle model.
- Evaluator tests drive two pure-Python stand-ins (a scripted controller
  that is told each criterion, and a lane keeper) through the evaluator.
- Driver tests run `point_bench.Driver` (llm "rules"): the overtake
  scenario and the 30-command set x 3 seeds. The command-set rates are
  printed and, when `POINT_HIGHWAY_REPORT` is set, written there as JSON.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from collections.abc import Callable
from typing import Any

import highway_env  # type: ignore[import-untyped]  # noqa: F401  (must be installed: no skip)
import numpy as np
import point_bench
import pytest
from point_bench.adapters import highway_env as he

REPO = Path(__file__).resolve().parents[2]
COMMANDS = REPO / "data" / "highway_env" / "commands.json"

# The command set with the real Driver (llm "rules") measured 55/90 = 0.61 success
# (seeds 0, 1, 2: 0.60, 0.63, 0.60) and no collision. The floor leaves room for
# about ten runs of drift, no more: a regression past it must fail the test.
SUCCESS_FLOOR = 0.50
COLLISION_CEILING = 0.10


# --- helpers ---------------------------------------------------------------------------


def _env(lanes: int = 4, hw_lane: int | None = 3, vehicles: int = 6, **extra: Any) -> Any:
    env = he.make_env(lanes_count=lanes, vehicles_count=vehicles, initial_lane_id=hw_lane, **extra)
    return env


def _lane_y(obs: dict[str, Any], lane_id: int, x: float) -> float:
    for lane in obs["lanes"]:
        if lane["id"] == lane_id:
            (x0, y0), (x1, y1) = lane["centerline"][0], lane["centerline"][-1]
            return float(y0 + (y1 - y0) * (x - x0) / (x1 - x0))
    raise KeyError(lane_id)


def _current_lane(obs: dict[str, Any]) -> dict[str, Any]:
    ego = obs["ego"]
    lane: dict[str, Any] = min(
        obs["lanes"], key=lambda lane: abs(_lane_y(obs, lane["id"], ego["x"]) - ego["y"])
    )
    return lane


class ScriptedStandIn:
    """Test helper, not the product: a proportional controller told the command's criterion.

    It works only on the observation dict (right-handed frame), so its success
    also checks the adapter's signs end to end.
    """

    def __init__(self, command: dict[str, Any] | None) -> None:
        self.command = command
        self.ticks: list[dict[str, Any]] = []
        self.kind = "none"
        self.target_lane = 0
        self.v_target = 0.0
        self.gap_target = 0.0

    def reset(self, obs: dict[str, Any]) -> dict[str, Any]:
        ego = obs["ego"]
        lane = _current_lane(obs)
        self.target_lane = int(lane["id"])
        self.v_target = float(ego["speed"])
        criterion = (self.command or {}).get("success", {"kind": "none"})
        self.kind = criterion["kind"]
        if self.kind == "lane":
            self.target_lane = int(criterion["target_lane"])
        elif self.kind == "speed":
            self.v_target = float(
                criterion.get("target_mps", ego["speed"] + criterion.get("delta_mps", 0.0))
            )
        elif self.kind == "overtake":
            self.target_lane = int(lane["left"])
            self.v_target = float(lane["speed_limit"])
        elif self.kind == "pull_over":
            self.target_lane = 0
        elif self.kind == "gap":
            self.gap_target = float(criterion["target_m"])
        return {"behaviours": [self.kind]}

    def _leader(self, obs: dict[str, Any], lane_id: int) -> tuple[float, dict[str, Any]] | None:
        ego = obs["ego"]
        y = _lane_y(obs, lane_id, ego["x"])
        best: tuple[float, dict[str, Any]] | None = None
        for v in obs["vehicles"]:
            dx = v["x"] - ego["x"]
            if dx > 0 and abs(v["y"] - y) < 2.5 and (best is None or dx < best[0]):
                best = (dx - (v["length"] + ego["length"]) / 2, v)
        return best

    def step(self, obs: dict[str, Any]) -> tuple[float, float]:
        ego = obs["ego"]
        err = _lane_y(obs, self.target_lane, ego["x"]) - ego["y"]
        heading_ref = max(-0.12, min(0.12, 0.15 * err))
        steering = max(-0.3, min(0.3, heading_ref - ego["heading"]))
        v = float(ego["speed"])
        settled = abs(err) < 0.5
        acc = max(-3.0, min(2.0, self.v_target - v))
        if self.kind == "pull_over" and settled:
            acc = -2.5 if v > 0.2 else -v
        for lane_id in {self.target_lane, int(_current_lane(obs)["id"])}:
            lead = self._leader(obs, lane_id)
            if lead is not None:
                gap, vehicle = lead
                if self.kind == "gap":
                    acc = max(-4.0, min(2.0, 0.25 * (gap - self.gap_target) + 0.9 * (vehicle["speed"] - v)))
                else:
                    a = 0.3 * (gap - (8.0 + 1.5 * v)) + 0.8 * (vehicle["speed"] - v)
                    acc = min(acc, max(-5.0, a))
        self.ticks.append(
            {"step": len(self.ticks), "time": obs["time"], "planner": "scripted", "status": "ok", "intervened": False}
        )
        return acc, steering

    def trace(self) -> list[dict[str, Any]]:
        return self.ticks


class LaneKeeperStandIn(ScriptedStandIn):
    """Test helper: keeps its lane and follows, whatever the instruction says."""

    def __init__(self, command: dict[str, Any] | None = None) -> None:
        super().__init__(None)


def _scripted_for(command: dict[str, Any]) -> Callable[[str], ScriptedStandIn]:
    def factory(_instruction: str) -> ScriptedStandIn:
        return ScriptedStandIn(command)

    return factory


def _driver(instruction: str) -> Any:
    return point_bench.Driver(
        instruction=instruction, schedule=None, llm="rules", model=None, method="ours", latency=0.0
    )


# --- mapping -------------------------------------------------------------------------


def test_lane_index_conventions() -> None:
    assert [he.lane_from_right(i, 4) for i in range(4)] == [3, 2, 1, 0]
    assert [he.lane_from_left(i, 3) for i in range(3)] == [2, 1, 0]
    with pytest.raises(ValueError):
        he.lane_from_right(4, 4)


def test_lanes_neighbours_and_speed_limits() -> None:
    env = _env(lanes=4, hw_lane=3)
    env.reset(seed=0)
    adapter = he.HighwayEnvAdapter(env)
    adapter.reset()
    lanes = {lane["id"]: lane for lane in adapter.lanes}
    assert sorted(lanes) == [0, 1, 2, 3]
    for k in range(4):
        lane = lanes[k]
        # highway-env lane i (from the left) lies at y_hw = 4 i; ours is k = 3 - i, y = -4 i.
        assert lane["centerline"] == [[0.0, -4.0 * (3 - k)], [10000.0, -4.0 * (3 - k)]]
        assert lane["width"] == 4.0
        assert lane["speed_limit"] == 30.0
        assert lane["direction"] == "forward"
        assert lane["successors"] == [] and lane["predecessors"] == []
        assert lane["left"] == (k + 1 if k < 3 else None)
        assert lane["right"] == (k - 1 if k > 0 else None)
    # The ego started in highway-env's lane 3 (rightmost): ours 0.
    assert adapter.ego_lane() == 0
    override = he.HighwayEnvAdapter(env, speed_limit=25.0)
    override.reset()
    assert {lane["speed_limit"] for lane in override.lanes} == {25.0}
    env.close()


def test_observation_flips_y_and_matches_the_road() -> None:
    env = _env(lanes=3, hw_lane=2, vehicles=8)
    kin, _ = env.reset(seed=1)
    adapter = he.HighwayEnvAdapter(env)
    adapter.reset()
    obs = adapter.observation(kin)
    u = env.unwrapped
    ego = u.vehicle
    assert obs["time"] == 0.0
    e = obs["ego"]
    assert e["x"] == pytest.approx(ego.position[0], abs=1e-3)
    assert e["y"] == pytest.approx(-8.0, abs=1e-4)  # highway-env's rightmost lane of 3: y_hw = 8
    assert e["heading"] == pytest.approx(0.0, abs=1e-7)
    assert e["speed"] == pytest.approx(25.0, abs=1e-4)
    assert (e["length"], e["width"], e["wheelbase"], e["rear_axle_to_center"]) == (5.0, 2.0, 5.0, 2.5)
    assert e["reference"] == "center"
    assert obs["vehicles"], "highway-env spawned no visible traffic"
    by_id = {adapter.vehicle_id(v): v for v in u.road.vehicles if v is not ego}
    for v in obs["vehicles"]:
        hw = by_id[v["id"]]
        assert v["x"] == pytest.approx(hw.position[0], abs=1e-3)
        assert v["y"] == pytest.approx(-hw.position[1], abs=1e-3)
        assert v["heading"] == pytest.approx(-hw.heading, abs=1e-6)
        assert v["speed"] == pytest.approx(hw.speed, abs=1e-3)
        assert (v["length"], v["width"], v["kind"]) == (5.0, 2.0, "vehicle")
    ids_before = {v["id"]: v for v in obs["vehicles"]}
    kin, *_ = env.step(adapter.action(0.0, 0.0))
    obs = adapter.observation(kin)
    assert obs["time"] == pytest.approx(0.1)
    for v in obs["vehicles"]:
        if v["id"] in ids_before:  # the same vehicle moved forward about 2 m in 0.1 s
            assert 0.0 < v["x"] - ids_before[v["id"]]["x"] < 4.0
    env.close()


def test_steering_sign_and_yaw_rate_against_the_bicycle_model() -> None:
    env = _env(lanes=3, hw_lane=1)
    kin, _ = env.reset(seed=0)
    adapter = he.HighwayEnvAdapter(env)
    adapter.reset()
    obs0 = adapter.observation(kin)
    delta = 0.1  # rad, positive = turn left in the right-handed frame
    kin, *_ = env.step(adapter.action(0.0, delta))
    obs = adapter.observation(kin)
    # By hand: highway-env integrates 3 frames of 1/30 s with delta_hw = -delta.
    v, dt = 25.0, 1.0 / 30.0
    beta_hw = math.atan(0.5 * math.tan(-delta))
    x, y, h = obs0["ego"]["x"], -obs0["ego"]["y"], 0.0
    for _ in range(3):
        x += v * math.cos(h + beta_hw) * dt
        y += v * math.sin(h + beta_hw) * dt
        h += v * math.sin(beta_hw) / 2.5 * dt
    assert obs["ego"]["x"] == pytest.approx(x, abs=1e-3)
    assert obs["ego"]["y"] == pytest.approx(-y, abs=1e-4)
    assert obs["ego"]["heading"] == pytest.approx(-h, abs=1e-5)
    assert obs["ego"]["heading"] > 0.0 and obs["ego"]["y"] > obs0["ego"]["y"]  # it turned left
    beta = math.atan(0.5 * math.tan(delta))
    assert obs["ego"]["yaw_rate"] == pytest.approx(v * math.sin(beta) / 2.5, rel=1e-5)
    assert obs["ego"]["yaw_rate"] > 0.0
    env.close()


def test_action_mapping_and_clipping() -> None:
    env = _env()
    env.reset(seed=0)
    adapter = he.HighwayEnvAdapter(env)
    adapter.reset()
    np.testing.assert_allclose(adapter.action(2.5, math.pi / 8), [0.5, -0.5], atol=1e-6)
    np.testing.assert_allclose(adapter.action(-5.0, -math.pi / 4), [-1.0, 1.0], atol=1e-6)
    assert adapter.clipped == 0
    np.testing.assert_allclose(adapter.action(10.0, 0.0), [1.0, 0.0], atol=1e-6)
    assert adapter.clipped == 1
    with pytest.raises(ValueError):
        adapter.action(float("nan"), 0.0)
    env.close()
    wide = _env(acceleration_range=(-8.0, 5.0))
    wide.reset(seed=0)
    adapter = he.HighwayEnvAdapter(wide)
    adapter.reset()
    np.testing.assert_allclose(adapter.action(-1.5, 0.0), [0.0, 0.0], atol=1e-6)  # centre of [-8, 5]
    np.testing.assert_allclose(adapter.action(-7.3, 0.0), [-1.0 + 2.0 * 0.7 / 13.0, 0.0], atol=1e-6)
    assert adapter.clipped == 0
    wide.close()


def test_configurations_the_mapping_does_not_cover_are_refused() -> None:
    for bad in (
        {"simulation_frequency": 15},  # highway-env would integrate 1/15 s per 0.1 s step
        {"policy_frequency": 1},
        {"observation": {"type": "Kinematics", "absolute": False, "normalize": False}},
        {"action": {"type": "DiscreteMetaAction"}},
    ):
        env = _env(**bad)
        env.reset(seed=0)
        with pytest.raises(ValueError):
            he.HighwayEnvAdapter(env)
        env.close()


def test_scripted_lead_and_free_lane_set_up() -> None:
    setup = {"lanes_count": 3, "ego_lane": 1, "free_lanes": [2], "lead": {"gap_m": 30.0, "speed_mps": 15.0}}
    episode = he.setup_command_env(setup, seed=0)
    obs = episode.adapter.observation(episode.kinematics)
    ego = obs["ego"]
    ahead = [v for v in obs["vehicles"] if v["x"] > ego["x"] and abs(v["y"] - ego["y"]) < 2.0]
    nearest = min(ahead, key=lambda v: v["x"])
    assert nearest["x"] - ego["x"] == pytest.approx(35.0, abs=1e-3)  # 30 m gap + half lengths
    assert nearest["speed"] == pytest.approx(15.0, abs=1e-4)
    left_y = _lane_y(obs, 2, ego["x"])
    assert not [v for v in obs["vehicles"] if abs(v["y"] - left_y) < 2.0 and -30 <= v["x"] - ego["x"] <= 120]
    episode.env.close()


# --- the command set and the evaluator -------------------------------------------------


def test_command_set_file() -> None:
    commands = he.load_commands(COMMANDS)
    assert len(commands) == 30
    assert len({c["instruction"] for c in commands}) == 30
    categories = {c["category"] for c in commands}
    assert categories == {
        "lane_change_left",
        "lane_change_right",
        "overtake",
        "pull_over",
        "speed_absolute",
        "speed_relative",
        "follow",
    }
    for c in commands:
        s = c["setup"]
        assert 0 <= s["ego_lane"] < s["lanes_count"]
        assert 10 <= s["duration"] <= 25 and s["vehicles_count"] <= 12
        crit = c["success"]
        if crit["kind"] == "lane":
            assert 0 <= crit["target_lane"] < s["lanes_count"]
            step = 1 if c["category"] == "lane_change_left" else -1
            assert crit["target_lane"] == s["ego_lane"] + step
        if crit["kind"] == "speed":
            target = crit.get("target_mps", s["ego_speed"] + crit.get("delta_mps", 0.0))
            assert 0 < target <= he.HIGHWAY_SPEED_LIMIT


def test_evaluator_tells_a_scripted_controller_from_a_lane_keeper() -> None:
    commands = he.load_commands(COMMANDS)
    firsts = [next(c for c in commands if c["category"] == cat) for cat in dict.fromkeys(c["category"] for c in commands)]
    scripted = [he.run_command(c, 0, _scripted_for(c)) for c in firsts]
    keeper = [he.run_command(c, 0, lambda _i: LaneKeeperStandIn()) for c in firsts]
    assert all(r["error"] is None and not r["crashed"] for r in scripted + keeper)
    assert [r["id"] for r in scripted if not r["success"]] == []
    # Keeping the lane at the initial speed satisfies none of the first commands.
    assert [r["id"] for r in keeper if r["success"]] == []
    overtake = next(r for r in scripted if r["category"] == "overtake")
    assert overtake["lane_changes"] >= 1 and overtake["final_ahead_of_initial_leader"] > 0
    assert all(r["steps"] == round(c["setup"]["duration"] * 10) for r, c in zip(scripted, firsts))


def test_evaluator_criteria_by_hand() -> None:
    def ticks(**columns: list[Any]) -> list[dict[str, Any]]:
        n = len(next(iter(columns.values())))
        return [
            {"time": k / 10, "crashed": False, "on_road": True, **{key: col[k] for key, col in columns.items()}}
            for k in range(n)
        ]

    lane_ticks = ticks(lane=[0] * 10 + [1] * 21, offsets=[{0: 0.0, 1: -0.5}] * 31, speed=[25.0] * 31)
    assert he.evaluate({"kind": "lane", "target_lane": 1, "hold_s": 2.0}, lane_ticks, initial_speed=25, duration=3.0)[0]
    assert not he.evaluate({"kind": "lane", "target_lane": 1, "hold_s": 2.5}, lane_ticks, initial_speed=25, duration=3.0)[0]
    assert not he.evaluate({"kind": "lane", "target_lane": 1, "hold_s": 2.0}, lane_ticks, initial_speed=25, duration=4.0)[0]
    speed_ticks = ticks(lane=[0] * 31, offsets=[{0: 0.0}] * 31, speed=[20.0 + k * 0.1 for k in range(31)])
    assert he.evaluate({"kind": "speed", "delta_mps": 2.0, "tolerance_mps": 1.0, "hold_s": 1.0}, speed_ticks, initial_speed=20.0, duration=3.0)[0]
    assert not he.evaluate({"kind": "speed", "target_mps": 23.0, "tolerance_mps": 0.5, "hold_s": 1.0}, speed_ticks, initial_speed=20.0, duration=3.0)[0]
    crashed = [dict(t, crashed=(k == 5)) for k, t in enumerate(speed_ticks)]
    ok, reason, _ = he.evaluate({"kind": "speed", "delta_mps": 2.0, "tolerance_mps": 1.0, "hold_s": 1.0}, crashed, initial_speed=20.0, duration=3.0)
    assert not ok and reason == "crash"
    gap_ticks = ticks(lane=[0] * 31, lead_lane=[0] * 31, offsets=[{0: 0.0}] * 31, speed=[20.0] * 31, gap=[30.0] * 31)
    assert he.evaluate({"kind": "gap", "target_m": 28.0, "tolerance_m": 5.0}, gap_ticks, initial_speed=20.0, duration=3.0)[0]
    assert not he.evaluate({"kind": "gap", "target_m": 20.0, "tolerance_m": 5.0}, gap_ticks, initial_speed=20.0, duration=3.0)[0]
    over = ticks(lane=[1] * 31, offsets=[{1: 0.0}] * 31, speed=[25.0] * 31, lead_ahead=[-10.0] * 30 + [0.5])
    assert he.evaluate({"kind": "overtake"}, over, initial_speed=25.0, duration=3.0)[0]
    stop = ticks(lane=[0] * 31, offsets=[{0: 0.0}] * 31, speed=[5.0] * 20 + [0.5] * 11)
    assert he.evaluate({"kind": "pull_over", "hold_s": 1.0}, stop, initial_speed=20.0, duration=3.0)[0]
    assert not he.evaluate({"kind": "pull_over", "hold_s": 1.5}, stop, initial_speed=20.0, duration=3.0)[0]


# --- the real Driver ---------------------------------------------------------------------


OVERTAKE = {
    "id": "test-overtake",
    "category": "overtake",
    "instruction": "this car ahead is too slow, get past it",
    "setup": {
        **he.DEFAULT_SETUP,
        "env": "highway-v0",
        "lanes_count": 3,
        "ego_lane": 1,
        "ego_speed": 25.0,
        "vehicles_count": 8,
        "duration": 20.0,
        "free_lanes": [2],  # the lane to the left of the slow car is free
        "lead": {"gap_m": 30.0, "speed_mps": 15.0},
    },
    "success": {"kind": "overtake", "margin_m": 0.0},
}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_driver_overtakes_the_slow_car_ahead(seed: int) -> None:
    result = he.run_command(OVERTAKE, seed, _driver)
    shown = ("success", "reason", "lane_changes", "crashed", "measured", "final_ahead_of_initial_leader")
    print(json.dumps({k: result[k] for k in shown} | {"behaviours": result["interpretation"].get("behaviours")}))
    assert result["error"] is None, result["error"]
    assert result["initial_leader"] is not None and result["initial_leader"]["distance"] == pytest.approx(35.0, abs=0.01)
    assert not result["crashed"]
    assert result["lane_changes"] >= 1, "the ego never changed lanes"
    assert result["final_ahead_of_initial_leader"] is not None
    assert result["final_ahead_of_initial_leader"] > 0.0, "the ego did not end ahead of the slow car"
    assert result["success"], result["reason"]


def test_driver_command_set_rates() -> None:
    commands = he.load_commands(COMMANDS)
    seeds = (0, 1, 2)
    summary = he.run_command_set(COMMANDS, seeds=seeds, llm="rules")
    report = {k: v for k, v in summary.items() if k != "results"}
    report["runs_detail"] = [
        {k: r[k] for k in ("id", "seed", "success", "crashed", "reason", "error", "measured")}
        | {"behaviours": r["interpretation"].get("behaviours")}
        for r in summary["results"]
    ]
    print(json.dumps({k: v for k, v in report.items() if k != "runs_detail"}, indent=1))
    target = os.environ.get("POINT_HIGHWAY_REPORT")
    if target:
        Path(target).write_text(json.dumps(report, indent=1), encoding="utf-8")
    # The set ran completely: every command x seed, no driver error, full length unless crashed.
    assert summary["runs"] == len(commands) * len(seeds) == 90
    assert [(r["id"], r["seed"]) for r in summary["results"]] == [(c["id"], s) for c in commands for s in seeds]
    assert [r["error"] for r in summary["results"] if r["error"]] == []
    for r, c in zip(summary["results"], [c for c in commands for _ in seeds]):
        assert r["crashed"] or r["steps"] == round(c["setup"]["duration"] * 10), r["id"]
        assert r["trace"]["ticks"] == r["steps"], r["id"]
    assert summary["collision_rate"] <= COLLISION_CEILING
    assert summary["success_rate"] > SUCCESS_FLOOR
