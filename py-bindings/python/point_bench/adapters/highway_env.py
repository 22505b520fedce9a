"""`point_bench.Driver` on `highway-env`, and a LaMPilot-style evaluator.

This module lets the point Driver drive the ego vehicle of ``highway-env``
(PyPI ``highway-env`` 1.12, gymnasium 1.x) and scores it on the command set in
``data/highway_env/commands.json`` (see ``data/highway_env/README.md``).

Pieces
------
- :func:`highway_config` / :func:`make_env`: a ``highway-v0`` configuration
  with the observation and action types this adapter maps, a 10 Hz policy
  and a 30 Hz simulation.
- :class:`HighwayEnvAdapter`: highway-env's Kinematics observation plus its
  road network -> the Driver's observation dict; the Driver's
  ``(acceleration, steering)`` -> a ``ContinuousAction``.
- :func:`setup_command_env`, :func:`run_command`, :func:`run_command_set`:
  the command-set evaluator (success and collision rates over commands x
  seeds).

Frames and units
----------------
highway-env draws on a screen: its frame is **y-down** (x east, y south),
its headings grow clockwise on the map, and its lateral lane coordinate is
positive to the **right** of the travel direction. The Driver's frame is
right-handed (x forward/east, y left/north, heading counter-clockwise from
+x). The adapter flips y::

    x_ours = x_hw            y_ours = -y_hw
    heading_ours = -heading_hw            yaw_rate_ours = -yaw_rate_hw
    steering_hw = -steering_ours          (positive ours = turn left)

Everything is SI: metres, seconds, radians, m/s, m/s^2. Positions are box
centres (``"reference": "center"``).

Lane indices
------------
highway-env counts the lanes of a road from the **left** (index 0 is the
leftmost lane, the one with the smallest y_hw). point counts them from the
**right** (0 is the rightmost lane), as do the command set and every
``lane`` this module reports. :func:`lane_from_right` and
:func:`lane_from_left` convert (the same formula both ways). The observation's
lane ``id``\\ s are numbered per road so that, on ``highway-v0``'s single
road, a lane's id *is* its index from the right.

Vehicle model
-------------
highway-env's ``Vehicle`` is a kinematic bicycle with slip at its centre
(``beta = atan(tan(delta) / 2)``, ``yaw_rate = v sin(beta) / (LENGTH / 2)``),
``LENGTH`` 5 m and ``WIDTH`` 2 m: a bicycle of wheelbase 5 m referenced at
its centre, 2.5 m ahead of the rear axle. The ego is therefore described as
``length 5, width 2, wheelbase 5, rear_axle_to_center 2.5``. Its
``ContinuousAction`` is (acceleration, steering *angle*), each mapped from
[-1, 1] onto ``acceleration_range`` (default (-5, 5) m/s^2) and
``steering_range`` (default (-pi/4, pi/4) rad); commands outside those
ranges are clipped (and counted, see :attr:`HighwayEnvAdapter.clipped`).
The Driver's safety layer brakes at about -7.3 m/s^2 when it predicts a
collision; with the default range highway-env applies -5 m/s^2 then
(``highway_config(acceleration_range=...)`` widens it; the command set keeps
the default).

Time
----
The Driver is stepped every 0.1 s of simulated time: ``policy_frequency`` is
10 Hz (highway-env's default is 1 Hz). ``simulation_frequency`` is 30 Hz, so
each policy step integrates three 1/30 s frames with the action held.
highway-env runs ``simulation_frequency // policy_frequency`` frames per
step, so the simulation frequency must be a multiple of 10: its default of
15 Hz would integrate a single 1/15 s frame while the clock advances by
0.1 s. :class:`HighwayEnvAdapter` refuses such a configuration.

What comes from the observation and what from env internals
-----------------------------------------------------------
From the Kinematics observation (``absolute``, not normalised, features
``presence, x, y, vx, vy, heading``, vehicles behind included): every
vehicle's position, heading and speed (the speed is the velocity projected
on the heading, so it keeps its sign). From env internals, because the
observation lacks them:

- lane geometry, widths, speed limits, neighbours and successors
  (``road.network``); ``StraightLane``\\ s are sampled at their end points,
  other lanes every ``curve_step`` (2 m) at most;
- vehicle identities (rows are matched to ``road.vehicles`` by position)
  and box sizes (``LENGTH``, ``WIDTH``);
- the ego's yaw rate, from its held steering angle and speed by the model
  above (exact for highway-env's bicycle), and the simulation time
  (``env.time``).

Speed limits
------------
``highway-v0`` builds every lane with ``speed_limit`` 30 m/s (108 km/h); its
traffic starts at 0.7-0.8 of that (21-24 m/s) and the ego at 25 m/s. The
adapter reports each lane's own limit, or ``speed_limit`` for every lane when
that override is given.
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import highway_env  # type: ignore[import-untyped]  # noqa: F401  (registers highway-v0)
import numpy as np
import numpy.typing as npt
from highway_env.road.lane import StraightLane  # type: ignore[import-untyped]
from highway_env.vehicle.behavior import IDMVehicle  # type: ignore[import-untyped]

__all__ = [
    "CRITERION_KINDS",
    "DEFAULT_SETUP",
    "EGO_LENGTH",
    "EGO_REAR_AXLE_TO_CENTER",
    "EGO_WHEELBASE",
    "EGO_WIDTH",
    "HIGHWAY_SPEED_LIMIT",
    "KINEMATICS_FEATURES",
    "POLICY_FREQUENCY",
    "SIMULATION_FREQUENCY",
    "TICK",
    "DriverLike",
    "Episode",
    "HighwayEnvAdapter",
    "evaluate",
    "flip_heading",
    "highway_config",
    "lane_from_left",
    "lane_from_right",
    "load_commands",
    "make_env",
    "run_command",
    "run_command_set",
    "setup_command_env",
]

POLICY_FREQUENCY = 10
"""Driver ticks per simulated second [Hz] (highway-env's default is 1)."""
SIMULATION_FREQUENCY = 30
"""Integration frames per simulated second [Hz]; a multiple of POLICY_FREQUENCY."""
TICK = 1.0 / POLICY_FREQUENCY
"""Seconds of simulated time between two Driver steps."""
HIGHWAY_SPEED_LIMIT = 30.0
"""The speed limit of every ``highway-v0`` lane [m/s]."""
KINEMATICS_FEATURES = ("presence", "x", "y", "vx", "vy", "heading")
"""The Kinematics observation columns the adapter reads, in this order."""
OBSERVED_VEHICLES = 24
"""Rows of the Kinematics observation: the ego plus this many minus one others."""
EGO_LENGTH = 5.0
"""highway-env's ``Vehicle.LENGTH`` [m]."""
EGO_WIDTH = 2.0
"""highway-env's ``Vehicle.WIDTH`` [m]."""
EGO_WHEELBASE = 5.0
"""Equivalent wheelbase of highway-env's centre-slip bicycle [m]."""
EGO_REAR_AXLE_TO_CENTER = 2.5
"""Distance from the equivalent rear axle to the box centre [m]."""

CRITERION_KINDS = ("lane", "speed", "gap", "overtake", "pull_over")
"""The success-criterion kinds of the command set (see data/highway_env/README.md)."""

DEFAULT_SETUP: dict[str, Any] = {
    "env": "highway-v0",
    "lanes_count": 3,
    "ego_lane": 0,
    "ego_speed": 25.0,
    "vehicles_count": 8,
    "duration": 15.0,
    "lead": None,
    "free_lanes": [],
    "clear_behind_m": 30.0,
    "clear_ahead_m": 120.0,
}
"""The set-up a command gets for every key it leaves out."""

_POSITION_MATCH_M = 0.05
"""Largest distance between an observation row and the vehicle it is matched to [m]."""


def lane_from_right(hw_index: int, lanes_count: int) -> int:
    """The lane index counted from the right (point) of highway-env's index.

    Args:
        hw_index: highway-env's lane index on a road (0 = leftmost).
        lanes_count: the number of lanes of that road.

    Returns:
        The same lane counted from the right (0 = rightmost).
    """
    if not 0 <= hw_index < lanes_count:
        raise ValueError(f"lane {hw_index} is not on a road of {lanes_count} lanes")
    return lanes_count - 1 - hw_index


def lane_from_left(index_from_right: int, lanes_count: int) -> int:
    """highway-env's lane index (0 = leftmost) of a lane counted from the right.

    Args:
        index_from_right: point's lane index (0 = rightmost).
        lanes_count: the number of lanes of the road.

    Returns:
        highway-env's index of the same lane.
    """
    return lane_from_right(index_from_right, lanes_count)


def flip_heading(heading: float) -> float:
    """The heading in the other frame (y flipped), wrapped to (-pi, pi].

    Args:
        heading: a heading in one frame [rad].

    Returns:
        The heading of the same direction in the y-flipped frame [rad].
    """
    h = -heading
    return math.atan2(math.sin(h), math.cos(h))


def highway_config(
    *,
    lanes_count: int = 4,
    vehicles_count: int = 8,
    duration: float = 40.0,
    initial_lane_id: int | None = None,
    simulation_frequency: int = SIMULATION_FREQUENCY,
    observed_vehicles: int = OBSERVED_VEHICLES,
    acceleration_range: tuple[float, float] | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """A ``highway-v0`` configuration this adapter can map.

    Args:
        lanes_count: lanes of the road.
        vehicles_count: other vehicles (IDM traffic, spawned ahead of the ego).
        duration: highway-env's episode limit [s] (the evaluator runs its own clock).
        initial_lane_id: the ego's lane **in highway-env's convention**
            (0 = leftmost), or None for a random one.
        simulation_frequency: integration frames per second [Hz]; a multiple of 10.
        observed_vehicles: rows of the Kinematics observation (ego included).
        acceleration_range: the ``ContinuousAction``'s acceleration range
            [m/s^2]; None keeps highway-env's (-5, 5).
        **extra: further highway-env keys, applied last.

    Returns:
        The configuration dict for ``gymnasium.make(..., config=...)``.
    """
    config: dict[str, Any] = {
        "observation": {
            "type": "Kinematics",
            "features": list(KINEMATICS_FEATURES),
            "vehicles_count": observed_vehicles,
            "absolute": True,
            "normalize": False,
            "clip": False,
            "see_behind": True,
            "order": "sorted",
        },
        "action": {"type": "ContinuousAction"},
        "policy_frequency": POLICY_FREQUENCY,
        "simulation_frequency": simulation_frequency,
        "lanes_count": lanes_count,
        "vehicles_count": vehicles_count,
        "duration": duration,
        "initial_lane_id": initial_lane_id,
    }
    if acceleration_range is not None:
        config["action"]["acceleration_range"] = [float(v) for v in acceleration_range]
    config.update(extra)
    return config


def make_env(env_id: str = "highway-v0", **config: Any) -> gym.Env[Any, Any]:
    """A highway-env environment with :func:`highway_config`'s settings.

    Args:
        env_id: the gymnasium id (``highway-v0`` and its relatives).
        **config: keyword arguments of :func:`highway_config`.

    Returns:
        The environment (not reset).
    """
    env: gym.Env[Any, Any] = gym.make(env_id, config=highway_config(**config))
    return env


def _f(value: Any) -> float:
    return float(value)


class HighwayEnvAdapter:
    """Maps a highway-env environment to the Driver's observation and back.

    Create it on a configured environment and call :meth:`reset` after every
    ``env.reset`` (and after editing the road, e.g. adding a vehicle): the
    lane list and the vehicle ids are built there.

    Args:
        env: a highway-env environment (wrapped or not) with a Kinematics
            observation (absolute, not normalised, with the features of
            :data:`KINEMATICS_FEATURES`) and a ``ContinuousAction`` action with
            both axes, ``policy_frequency`` 10 and a simulation frequency that
            is a multiple of it.
        speed_limit: a speed limit [m/s] reported for every lane instead of
            the lanes' own.
        curve_step: the longest centerline segment of a non-straight lane [m].

    Raises:
        ValueError: the environment is configured in a way the mapping does not cover.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        speed_limit: float | None = None,
        curve_step: float = 2.0,
    ) -> None:
        self.env = env
        self.speed_limit = speed_limit
        self.curve_step = curve_step
        self.clipped = 0
        """How many actions were clipped to the action ranges so far."""
        self._lanes: list[dict[str, Any]] = []
        self._lane_ids: dict[tuple[Any, Any, int], int] = {}
        self._vehicle_ids: dict[int, int] = {}
        self._vehicle_refs: list[Any] = []
        self._columns: list[int] = []
        self._check_config()

    @property
    def unwrapped(self) -> Any:
        """The highway-env environment under the gymnasium wrappers."""
        return self.env.unwrapped

    def _check_config(self) -> None:
        config = self.unwrapped.config
        policy = int(config["policy_frequency"])
        simulation = int(config["simulation_frequency"])
        if policy != POLICY_FREQUENCY:
            raise ValueError(f"policy_frequency must be {POLICY_FREQUENCY} Hz, not {policy}")
        if simulation % policy != 0:
            raise ValueError(
                f"simulation_frequency {simulation} Hz is not a multiple of the "
                f"policy frequency {policy} Hz: highway-env would advance the clock "
                "by 0.1 s while integrating less"
            )
        obs = config["observation"]
        if obs.get("type") != "Kinematics":
            raise ValueError(f"observation type must be Kinematics, not {obs.get('type')}")
        if not obs.get("absolute", False) or obs.get("normalize", True):
            raise ValueError("the Kinematics observation must be absolute and not normalised")
        features = list(obs.get("features") or [])
        missing = [f for f in KINEMATICS_FEATURES if f not in features]
        if missing:
            raise ValueError(f"the Kinematics observation lacks features {missing}")
        action = config["action"]
        if action.get("type") != "ContinuousAction":
            raise ValueError(f"action type must be ContinuousAction, not {action.get('type')}")
        if not action.get("longitudinal", True) or not action.get("lateral", True):
            raise ValueError("the ContinuousAction must have both axes")
        self._columns = [features.index(f) for f in KINEMATICS_FEATURES]

    # --- reset: lanes and ids -------------------------------------------------

    def reset(self) -> None:
        """Rebuild the lane list and the vehicle ids from the current road."""
        road = self.unwrapped.road
        self._lane_ids = {}
        next_id = 0
        for start, ends in road.network.graph.items():
            for end, lanes in ends.items():
                count = len(lanes)
                for i in range(count):
                    # Numbered from the right within each road (highway-env's lane
                    # 0 of a road is its leftmost): on highway-v0 the id is the
                    # lane's index from the right.
                    self._lane_ids[(start, end, i)] = next_id + (count - 1 - i)
                next_id += count
        self._lanes = sorted(
            (self._lane_dict(index) for index in self._lane_ids), key=lambda d: int(d["id"])
        )
        self._vehicle_ids = {}
        self._vehicle_refs = []
        ego = self.unwrapped.vehicle
        for vehicle in list(road.vehicles) + list(road.objects):
            if vehicle is not ego:
                self.vehicle_id(vehicle)
        self.clipped = 0

    def lane_id(self, lane_index: tuple[Any, Any, int]) -> int:
        """The observation's lane id of a highway-env lane index ``(from, to, i)``."""
        return self._lane_ids[(lane_index[0], lane_index[1], int(lane_index[2]))]

    def lane_indices(self) -> list[tuple[Any, Any, int]]:
        """Every highway-env lane index ``(from, to, i)`` of the road network."""
        return list(self._lane_ids)

    def lane_index_of(self, lane_id: int) -> tuple[Any, Any, int]:
        """The highway-env lane index ``(from, to, i)`` of an observation lane id."""
        for index, known in self._lane_ids.items():
            if known == lane_id:
                return index
        raise KeyError(f"no lane with id {lane_id}")

    def vehicle_id(self, vehicle: Any) -> int:
        """The observation id of a road vehicle (stable for the episode, from 1)."""
        key = id(vehicle)
        if key not in self._vehicle_ids:
            self._vehicle_ids[key] = len(self._vehicle_refs) + 1
            self._vehicle_refs.append(vehicle)  # keeps id(vehicle) from being reused
        return self._vehicle_ids[key]

    @property
    def lanes(self) -> list[dict[str, Any]]:
        """The observation's lane list (built by :meth:`reset`)."""
        return self._lanes

    def ego_lane(self) -> int:
        """The lane id of the ego's current (closest) lane."""
        return self.lane_id(self.unwrapped.vehicle.lane_index)

    def _lane_dict(self, index: tuple[Any, Any, int]) -> dict[str, Any]:
        network = self.unwrapped.road.network
        lane = network.get_lane(index)
        if isinstance(lane, StraightLane):
            points = [lane.position(0.0, 0.0), lane.position(lane.length, 0.0)]
        else:
            n = max(1, math.ceil(lane.length / self.curve_step))
            points = [lane.position(lane.length * k / n, 0.0) for k in range(n + 1)]
        left: int | None = None
        right: int | None = None
        for side in network.side_lanes(index):
            other = network.get_lane(side)
            s0 = min(max(lane.length / 2.0, 0.0), other.length)
            s_here, lateral = lane.local_coordinates(other.position(s0, 0.0))
            same_direction = math.cos(other.heading_at(s0) - lane.heading_at(s_here)) > 0.0
            if not same_direction:
                continue
            # highway-env's lateral coordinate is positive to the right.
            if lateral > 0.0:
                right = self.lane_id(side)
            elif lateral < 0.0:
                left = self.lane_id(side)
        end_point = np.asarray(lane.position(lane.length, 0.0))
        start_point = np.asarray(lane.position(0.0, 0.0))
        successors: list[int] = []
        predecessors: list[int] = []
        for other_index in self._lane_ids:
            if other_index == index:
                continue
            other = network.get_lane(other_index)
            other_start = np.asarray(other.position(0.0, 0.0))
            other_end = np.asarray(other.position(other.length, 0.0))
            if np.linalg.norm(other_start - end_point) < 1.0 and (
                math.cos(other.heading_at(0.0) - lane.heading_at(lane.length)) > 0.5
            ):
                successors.append(self.lane_id(other_index))
            if np.linalg.norm(other_end - start_point) < 1.0 and (
                math.cos(other.heading_at(other.length) - lane.heading_at(0.0)) > 0.5
            ):
                predecessors.append(self.lane_id(other_index))
        limit = self.speed_limit if self.speed_limit is not None else lane.speed_limit
        return {
            "id": self.lane_id(index),
            "centerline": [[_f(p[0]), -_f(p[1])] for p in points],
            "direction": "forward",
            "width": _f(lane.width_at(0.0)),
            "speed_limit": _f(limit if limit is not None else HIGHWAY_SPEED_LIMIT),
            "left": left,
            "right": right,
            "successors": sorted(successors),
            "predecessors": sorted(predecessors),
        }

    # --- observation ----------------------------------------------------------

    def observation(self, kinematics: npt.NDArray[Any]) -> dict[str, Any]:
        """The Driver's observation dict of a Kinematics observation.

        Args:
            kinematics: the array returned by ``env.reset``/``env.step``
                (one row per vehicle, the ego first).

        Returns:
            The observation dict (right-handed frame, SI units; see the module docs).
        """
        u = self.unwrapped
        rows = np.asarray(kinematics, dtype=np.float64)[:, self._columns]
        ego_row = rows[0]
        ego = u.vehicle
        heading_hw = _f(ego_row[5])
        speed = _f(ego_row[3] * math.cos(heading_hw) + ego_row[4] * math.sin(heading_hw))
        # Yaw rate of highway-env's bicycle under the held steering angle.
        delta_hw = _f(ego.action.get("steering", 0.0)) if isinstance(ego.action, dict) else 0.0
        beta = math.atan(0.5 * math.tan(delta_hw))
        yaw_rate_hw = _f(ego.speed) * math.sin(beta) / (_f(ego.LENGTH) / 2.0)
        observation: dict[str, Any] = {
            "time": _f(u.time),
            "ego": {
                "x": _f(ego_row[1]),
                "y": -_f(ego_row[2]),
                "heading": flip_heading(heading_hw),
                "speed": speed,
                "yaw_rate": -yaw_rate_hw,
                "reference": "center",
                "length": _f(ego.LENGTH),
                "width": _f(ego.WIDTH),
                "wheelbase": EGO_WHEELBASE,
                "rear_axle_to_center": EGO_REAR_AXLE_TO_CENTER,
            },
            "lanes": self._lanes,
            "vehicles": self._vehicles(rows[1:]),
            "places": [],
        }
        return observation

    def _vehicles(self, rows: npt.NDArray[np.float64]) -> list[dict[str, Any]]:
        road = self.unwrapped.road
        ego = self.unwrapped.vehicle
        candidates = [v for v in list(road.vehicles) + list(road.objects) if v is not ego]
        positions = (
            np.array([np.asarray(v.position, dtype=np.float64) for v in candidates])
            if candidates
            else np.zeros((0, 2))
        )
        out: list[dict[str, Any]] = []
        for row in rows:
            if row[0] < 0.5:  # presence
                continue
            x, y, vx, vy, heading = (_f(v) for v in row[1:6])
            vehicle: Any = None
            if len(candidates):
                distances = np.hypot(positions[:, 0] - x, positions[:, 1] - y)
                k = int(np.argmin(distances))
                if distances[k] <= _POSITION_MATCH_M:
                    vehicle = candidates[k]
            if vehicle is None:
                raise RuntimeError(f"no road vehicle at the observed position ({x}, {y})")
            out.append(
                {
                    "id": self.vehicle_id(vehicle),
                    "x": x,
                    "y": -y,
                    "heading": flip_heading(heading),
                    "speed": vx * math.cos(heading) + vy * math.sin(heading),
                    "length": _f(getattr(vehicle, "LENGTH", EGO_LENGTH)),
                    "width": _f(getattr(vehicle, "WIDTH", EGO_WIDTH)),
                    "kind": "vehicle",
                }
            )
        return out

    # --- action ---------------------------------------------------------------

    def action(self, acceleration: float, steering: float) -> npt.NDArray[np.float32]:
        """The ``ContinuousAction`` of a Driver command.

        Args:
            acceleration: longitudinal acceleration [m/s^2].
            steering: front steering angle [rad], positive to the left (right-handed frame).

        Returns:
            ``[a, s]`` in [-1, 1]^2, clipped (a clip is counted in :attr:`clipped`).

        Raises:
            ValueError: a command is not finite.
        """
        if not (math.isfinite(acceleration) and math.isfinite(steering)):
            raise ValueError(f"non-finite command ({acceleration}, {steering})")
        action_type = self.unwrapped.action_type
        a_lo, a_hi = (float(v) for v in action_type.acceleration_range)
        s_lo, s_hi = (float(v) for v in action_type.steering_range)
        steering_hw = -steering
        raw = np.array(
            [
                -1.0 + 2.0 * (acceleration - a_lo) / (a_hi - a_lo),
                -1.0 + 2.0 * (steering_hw - s_lo) / (s_hi - s_lo),
            ]
        )
        clipped = np.clip(raw, -1.0, 1.0)
        if np.any(np.abs(clipped - raw) > 1e-9):
            self.clipped += 1
        out: npt.NDArray[np.float32] = clipped.astype(np.float32)
        return out


# --- the command-set evaluator ------------------------------------------------


class DriverLike(Protocol):
    """What the evaluator needs of a driver (``point_bench.Driver`` has it)."""

    def reset(self, observation: dict[str, Any]) -> Any:
        """Start an episode from its first observation; returns the interpretation."""
        ...

    def step(self, observation: dict[str, Any]) -> tuple[float, float]:
        """One 0.1 s tick: ``(acceleration [m/s^2], steering angle [rad, + left])``."""
        ...

    def trace(self) -> list[dict[str, Any]]:
        """The decision trace so far, one dict per tick."""
        ...


@dataclass
class Episode:
    """A command's environment, ready to drive.

    Attributes:
        env: the highway-env environment (reset, scene edited).
        adapter: its adapter (reset).
        kinematics: the Kinematics observation of the edited initial scene.
        setup: the command's set-up with the defaults filled in.
        lead: the scripted lead vehicle, if the set-up has one.
        initial_speed: the ego's speed at the start [m/s].
        removed: how many spawned vehicles the set-up removed to free lanes.
    """

    env: gym.Env[Any, Any]
    adapter: HighwayEnvAdapter
    kinematics: npt.NDArray[Any]
    setup: dict[str, Any]
    lead: Any = None
    initial_speed: float = 0.0
    removed: int = 0


def _road_s(lane: Any, position: Any) -> float:
    s, _ = lane.local_coordinates(np.asarray(position, dtype=np.float64))
    return _f(s)


def setup_command_env(
    setup: Mapping[str, Any], seed: int, *, speed_limit: float | None = None
) -> Episode:
    """Builds and resets the environment of a command's set-up.

    The ego starts in ``ego_lane`` (counted from the right) at ``ego_speed``;
    highway-env spawns ``vehicles_count`` IDM vehicles ahead of it. Vehicles
    in ``free_lanes`` within ``[-clear_behind_m, +clear_ahead_m]`` of the ego
    are removed, and a scripted ``lead`` (``gap_m`` bumper to bumper ahead in
    ``lane``, default the ego's, at ``speed_mps``, IDM without lane changes,
    cruising at that speed) is added, with its lane cleared from 10 m behind
    the ego to 30 m past the lead.

    Args:
        setup: the command's ``setup`` (missing keys from :data:`DEFAULT_SETUP`).
        seed: the environment seed (traffic placement, speeds, behaviours).
        speed_limit: an override of every lane's speed limit [m/s].

    Returns:
        The :class:`Episode`.
    """
    s = {**DEFAULT_SETUP, **dict(setup)}
    lanes_count = int(s["lanes_count"])
    ego_lane = int(s["ego_lane"])
    env = make_env(
        str(s["env"]),
        lanes_count=lanes_count,
        vehicles_count=int(s["vehicles_count"]),
        duration=float(s["duration"]) + 1.0,
        initial_lane_id=lane_from_left(ego_lane, lanes_count),
    )
    env.reset(seed=seed)
    u: Any = env.unwrapped
    road = u.road
    ego = u.vehicle
    if s.get("ego_speed") is not None:
        ego.speed = float(s["ego_speed"])
    start, end, _ = ego.lane_index
    ego_lane_obj = road.network.get_lane(ego.lane_index)
    ego_s = _road_s(ego_lane_obj, ego.position)

    def clear(lane_from_right_: int, lo: float, hi: float) -> int:
        hw = lane_from_left(lane_from_right_, lanes_count)
        lane = road.network.get_lane((start, end, hw))
        gone = 0
        for v in list(road.vehicles):
            if v is ego:
                continue
            if tuple(v.lane_index) == (start, end, hw) and lo <= _road_s(lane, v.position) <= hi:
                road.vehicles.remove(v)
                gone += 1
        return gone

    removed = 0
    for k in s.get("free_lanes") or []:
        removed += clear(
            int(k), ego_s - float(s["clear_behind_m"]), ego_s + float(s["clear_ahead_m"])
        )
    lead_vehicle: Any = None
    lead = s.get("lead")
    if lead:
        lead_lane = int(lead.get("lane", ego_lane))
        hw = lane_from_left(lead_lane, lanes_count)
        lane_index = (start, end, hw)
        lane = road.network.get_lane(lane_index)
        length = float(IDMVehicle.LENGTH)
        lead_s = ego_s + float(lead["gap_m"]) + (float(ego.LENGTH) + length) / 2.0
        removed += clear(lead_lane, ego_s - 10.0, lead_s + 30.0)
        speed = float(lead["speed_mps"])
        lead_vehicle = IDMVehicle(
            road,
            lane.position(lead_s, 0.0),
            heading=lane.heading_at(lead_s),
            speed=speed,
            target_lane_index=lane_index,
            target_speed=speed,
            enable_lane_change=False,
        )
        road.vehicles.append(lead_vehicle)
    kinematics = u.observation_type.observe()
    adapter = HighwayEnvAdapter(env, speed_limit=speed_limit)
    adapter.reset()
    return Episode(
        env=env,
        adapter=adapter,
        kinematics=kinematics,
        setup=s,
        lead=lead_vehicle,
        initial_speed=float(ego.speed),
        removed=removed,
    )


def load_commands(path: str | Path) -> list[dict[str, Any]]:
    """Reads and checks a command set (``.json`` with a ``commands`` list, or ``.jsonl``).

    Each command's ``setup`` is completed from the file's ``defaults`` (a
    ``.json`` file's top-level key), then from :data:`DEFAULT_SETUP`.

    Args:
        path: the file.

    Returns:
        The commands, in file order.

    Raises:
        ValueError: a command lacks a field, repeats an id or has an unknown criterion kind.
    """
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    doc: Any = None
    if p.suffix == ".jsonl":
        commands = [json.loads(line) for line in text.splitlines() if line.strip()]
    else:
        doc = json.loads(text)
        commands = doc["commands"] if isinstance(doc, dict) else doc
    defaults = doc.get("defaults", {}) if isinstance(doc, dict) else {}
    seen: set[str] = set()
    for c in commands:
        for key in ("id", "category", "instruction", "setup", "success"):
            if key not in c:
                raise ValueError(f"{p}: command {c.get('id', '?')} lacks {key!r}")
        if c["id"] in seen:
            raise ValueError(f"{p}: id {c['id']} repeats")
        seen.add(c["id"])
        kind = c["success"].get("kind")
        if kind not in CRITERION_KINDS:
            raise ValueError(f"{p}: command {c['id']} has criterion kind {kind!r}")
        if kind in ("gap", "overtake") and not c["setup"].get("lead"):
            raise ValueError(f"{p}: command {c['id']} ({kind}) needs a scripted lead")
    return [{**c, "setup": {**DEFAULT_SETUP, **defaults, **c["setup"]}} for c in commands]


def _in_window(ticks: Sequence[Mapping[str, Any]], hold_s: float) -> list[Mapping[str, Any]]:
    if not ticks:
        return []
    end = float(ticks[-1]["time"])
    return [t for t in ticks if float(t["time"]) >= end - hold_s - 1e-6]


def evaluate(
    criterion: Mapping[str, Any],
    ticks: Sequence[Mapping[str, Any]],
    *,
    initial_speed: float,
    duration: float,
) -> tuple[bool, str, dict[str, Any]]:
    """Scores one episode against a command's success criterion.

    ``ticks`` are the evaluator's per-tick records (see :func:`run_command`):
    ``time``, ``lane`` (from the right), ``offsets`` (lateral offset from
    each lane's centre, + left, by lane id), ``speed``, ``crashed``,
    ``on_road``, and with a lead ``lead_lane``, ``lead_ahead`` (ego rear to
    lead front, + when the ego is ahead) and ``gap`` (lead rear to ego front).
    A crash or leaving the road at any tick, or an episode shorter than
    ``duration``, fails every kind. The kinds are documented in
    ``data/highway_env/README.md``.

    Args:
        criterion: the command's ``success`` dict.
        ticks: the records, the first at time 0.
        initial_speed: the ego's speed at time 0 [m/s] (for relative speeds).
        duration: the episode's intended length [s].

    Returns:
        ``(success, reason, measured)``.
    """
    measured: dict[str, Any] = {}
    if not ticks:
        return False, "no ticks", measured
    last = ticks[-1]
    measured["final_lane"] = last["lane"]
    measured["final_speed"] = round(float(last["speed"]), 3)
    if any(t["crashed"] for t in ticks):
        return False, "crash", measured
    if not all(t["on_road"] for t in ticks):
        return False, "left the road", measured
    if float(last["time"]) < duration - 1e-6:
        return False, f"episode ended at {last['time']:.1f} s of {duration:.1f} s", measured
    kind = criterion["kind"]
    if kind == "lane":
        target = int(criterion["target_lane"])
        hold = float(criterion.get("hold_s", 2.0))
        max_offset = float(criterion.get("max_offset_m", 1.0))
        window = _in_window(ticks, hold)
        offsets = [abs(float(t["offsets"][target])) for t in window]
        measured.update(target_lane=target, max_offset_in_window=round(max(offsets), 3))
        ok = all(int(t["lane"]) == target for t in window) and max(offsets) <= max_offset
        reason = "ok" if ok else f"not held in lane {target} for the last {hold} s"
        return ok, reason, measured
    if kind == "speed":
        if "target_mps" in criterion:
            target_speed = float(criterion["target_mps"])
        else:
            target_speed = initial_speed + float(criterion["delta_mps"])
        tol = float(criterion.get("tolerance_mps", 2.0))
        hold = float(criterion.get("hold_s", 3.0))
        window = _in_window(ticks, hold)
        errors = [abs(float(t["speed"]) - target_speed) for t in window]
        measured.update(target_speed=round(target_speed, 3), max_error=round(max(errors), 3))
        ok = max(errors) <= tol
        reason = "ok" if ok else f"speed off {target_speed:.2f} m/s by up to {max(errors):.2f}"
        return ok, reason, measured
    if kind == "gap":
        target_gap = float(criterion["target_m"])
        tol = float(criterion.get("tolerance_m", 5.0))
        hold = float(criterion.get("hold_s", 3.0))
        window = _in_window(ticks, hold)
        same_lane = all(int(t["lane"]) == int(t["lead_lane"]) for t in window)
        errors = [abs(float(t["gap"]) - target_gap) for t in window]
        measured.update(
            target_gap=target_gap, final_gap=round(float(last["gap"]), 3), max_error=round(max(errors), 3)
        )
        ok = same_lane and max(errors) <= tol
        if not same_lane:
            reason = "not behind the lead at the end"
        else:
            reason = "ok" if ok else f"gap off {target_gap:.1f} m by up to {max(errors):.1f}"
        return ok, reason, measured
    if kind == "overtake":
        margin = float(criterion.get("margin_m", 0.0))
        ahead = float(last["lead_ahead"])
        measured.update(final_ahead_of_lead=round(ahead, 3))
        ok = ahead >= margin
        return ok, "ok" if ok else f"not ahead of the lead ({ahead:.1f} m)", measured
    if kind == "pull_over":
        target = int(criterion.get("target_lane", 0))
        max_speed = float(criterion.get("max_speed_mps", 1.0))
        hold = float(criterion.get("hold_s", 1.0))
        window = _in_window(ticks, hold)
        ok = all(int(t["lane"]) == target and float(t["speed"]) <= max_speed for t in window)
        measured.update(target_lane=target)
        reason = "ok" if ok else f"not stopped in lane {target} for the last {hold} s"
        return ok, reason, measured
    raise ValueError(f"unknown criterion kind {kind!r}")


def _tick_record(episode: Episode) -> dict[str, Any]:
    u: Any = episode.env.unwrapped
    adapter = episode.adapter
    ego = u.vehicle
    network = u.road.network
    position = np.asarray(ego.position, dtype=np.float64)
    offsets: dict[int, float] = {}
    for index in adapter.lane_indices():
        _, lateral = network.get_lane(index).local_coordinates(position)
        offsets[adapter.lane_id(index)] = -_f(lateral)
    speed = _f(ego.speed)
    record: dict[str, Any] = {
        "time": round(_f(u.time), 6),
        "lane": adapter.ego_lane(),
        "offsets": offsets,
        "speed": speed,
        "crashed": bool(ego.crashed),
        "on_road": bool(ego.on_road),
    }
    lead = episode.lead
    if lead is not None:
        lane = network.get_lane(lead.lane_index)
        lead_s = _road_s(lane, lead.position)
        ego_s = _road_s(lane, position)
        half = (_f(ego.LENGTH) + _f(lead.LENGTH)) / 2.0
        record["lead_lane"] = adapter.lane_id(lead.lane_index)
        record["gap"] = lead_s - ego_s - half
        record["lead_ahead"] = ego_s - lead_s - half
        record["lead_speed"] = _f(lead.speed)
    return record


def _leader_in(observation: Mapping[str, Any]) -> tuple[int, float] | None:
    """The id and centre distance of the nearest vehicle ahead in the ego's lane."""
    ego = observation["ego"]
    best: tuple[int, float] | None = None
    for v in observation["vehicles"]:
        dx = float(v["x"]) - float(ego["x"])
        if dx > 0.0 and abs(float(v["y"]) - float(ego["y"])) < 2.0:
            if best is None or dx < best[1]:
                best = (int(v["id"]), dx)
    return best


def _jsonable(value: Any) -> Any:
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return str(value)


def _interpretation(interp: Any) -> dict[str, Any]:
    return {
        "behaviours": [str(b) for b in (getattr(interp, "behaviours", None) or [])],
        "fallback": bool(getattr(interp, "fallback", False)),
        "diagnostics": [str(d) for d in (getattr(interp, "diagnostics", None) or [])],
        "schedule": _jsonable(getattr(interp, "schedule", None)),
    }


def _trace_summary(trace: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    ticks = list(trace)
    return {
        "ticks": len(ticks),
        "intervened": sum(1 for t in ticks if t.get("intervened")),
        "planners": dict(Counter(str(t.get("planner")) for t in ticks)),
        "statuses": dict(Counter(str(t.get("status")) for t in ticks)),
    }


def run_command(
    command: Mapping[str, Any],
    seed: int,
    driver_factory: Callable[[str], DriverLike],
    *,
    speed_limit: float | None = None,
    keep_ticks: bool = False,
) -> dict[str, Any]:
    """Drives one command for one seed and scores it.

    The driver is built by ``driver_factory(instruction)``, reset with the
    first observation, then stepped every 0.1 s of simulated time (starting
    at time 0) until ``duration`` or a crash. A driver exception ends the
    episode and is reported in ``error`` (the run then fails).

    Args:
        command: one entry of the command set.
        seed: the environment seed.
        driver_factory: builds a driver for an instruction.
        speed_limit: an override of every lane's speed limit [m/s].
        keep_ticks: also return the per-tick records (``ticks``).

    Returns:
        A JSON-able dict: ``id``, ``category``, ``instruction``, ``seed``,
        ``success``, ``reason``, ``crashed``, ``error``, ``measured``,
        ``lane_changes``, ``initial_lane``, ``initial_leader`` (id and
        centre distance of the vehicle directly ahead at the start, from
        the observation), ``final_ahead_of_initial_leader`` (ego x minus
        that vehicle's x at the end, centre to centre, from the observation),
        ``interpretation``, ``trace`` (a summary), ``steps``, ``sim_time``,
        ``clipped_actions`` and ``wall_s``.
    """
    episode = setup_command_env(command["setup"], seed, speed_limit=speed_limit)
    setup = episode.setup
    duration = float(setup["duration"])
    steps = int(round(duration * POLICY_FREQUENCY))
    adapter = episode.adapter
    observation = adapter.observation(episode.kinematics)
    leader = _leader_in(observation)
    ticks = [_tick_record(episode)]
    error: str | None = None
    interpretation: dict[str, Any] = {}
    trace: list[dict[str, Any]] = []
    started = time.perf_counter()
    done = 0
    driver: DriverLike | None = None
    try:
        driver = driver_factory(str(command["instruction"]))
        interpretation = _interpretation(driver.reset(observation))
        for _ in range(steps):
            acceleration, steering = driver.step(observation)
            kinematics, _, terminated, _, _ = episode.env.step(
                adapter.action(float(acceleration), float(steering))
            )
            observation = adapter.observation(kinematics)
            ticks.append(_tick_record(episode))
            done += 1
            if terminated:
                break
    except Exception as exc:  # noqa: BLE001 - a driver failure is a result, not a crash of the set
        error = f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - started
    if driver is not None:
        try:
            trace = list(driver.trace())
        except Exception as exc:  # noqa: BLE001
            error = error or f"trace: {type(exc).__name__}: {exc}"
    success, reason, measured = evaluate(
        command["success"], ticks, initial_speed=episode.initial_speed, duration=duration
    )
    if error is not None:
        success, reason = False, f"driver error: {error}"
    final_ahead: float | None = None
    if leader is not None:
        for v in observation["vehicles"]:
            if int(v["id"]) == leader[0]:
                final_ahead = float(observation["ego"]["x"]) - float(v["x"])
    lanes = [int(t["lane"]) for t in ticks]
    result: dict[str, Any] = {
        "id": command["id"],
        "category": command["category"],
        "instruction": command["instruction"],
        "seed": seed,
        "success": bool(success),
        "reason": reason,
        "crashed": any(bool(t["crashed"]) for t in ticks),
        "error": error,
        "measured": measured,
        "initial_lane": lanes[0],
        "lane_changes": sum(1 for a, b in zip(lanes, lanes[1:]) if a != b),
        "initial_leader": None if leader is None else {"id": leader[0], "distance": leader[1]},
        "final_ahead_of_initial_leader": final_ahead,
        "interpretation": interpretation,
        "trace": _trace_summary(trace),
        "steps": done,
        "sim_time": float(ticks[-1]["time"]),
        "clipped_actions": adapter.clipped,
        "wall_s": round(wall, 3),
    }
    if keep_ticks:
        result["ticks"] = ticks
    episode.env.close()
    return result


def _rates(results: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(results)
    return {
        "runs": n,
        "success_rate": (sum(1 for r in results if r["success"]) / n) if n else 0.0,
        "collision_rate": (sum(1 for r in results if r["crashed"]) / n) if n else 0.0,
    }


def run_command_set(
    path: str | Path,
    seeds: Sequence[int] = (0, 1, 2),
    llm: str = "rules",
    *,
    driver_factory: Callable[[str], DriverLike] | None = None,
    speed_limit: float | None = None,
    method: str = "ours",
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Runs every command of a set for every seed.

    Args:
        path: the command set (e.g. ``data/highway_env/commands.json``).
        seeds: environment seeds; LaMPilot-style reporting uses at least 3.
        llm: the Driver's interpreter backend (``rules``, ...), used when no
            ``driver_factory`` is given.
        driver_factory: builds a driver for an instruction; by default
            ``point_bench.Driver(instruction=..., llm=llm, method=method)``.
        speed_limit: an override of every lane's speed limit [m/s].
        method: the Driver's method, used when no ``driver_factory`` is given.
        progress: called with each run's result as it finishes.

    Returns:
        ``results`` (one per command x seed, commands outer), ``commands``,
        ``seeds``, ``runs``, ``success_rate``, ``collision_rate`` (over all
        runs), ``errors`` (runs whose driver raised), ``per_seed``,
        ``per_command`` and ``per_category`` rates, and ``wall_s``.
    """
    commands = load_commands(path)
    if not seeds:
        raise ValueError("at least one seed is needed")
    custom = driver_factory is not None
    if driver_factory is None:
        import point_bench

        # getattr: the extension's class, typed here by the protocol it meets.
        driver_class: Callable[..., DriverLike] = getattr(point_bench, "Driver")

        def factory(instruction: str) -> DriverLike:
            driver: DriverLike = driver_class(
                instruction=instruction,
                schedule=None,
                llm=llm,
                model=None,
                method=method,
                latency=0.0,
            )
            return driver

        driver_factory = factory
    started = time.perf_counter()
    results: list[dict[str, Any]] = []
    for command in commands:
        for seed in seeds:
            result = run_command(command, int(seed), driver_factory, speed_limit=speed_limit)
            results.append(result)
            if progress is not None:
                progress(result)
    per_seed = {str(s): _rates([r for r in results if r["seed"] == s]) for s in seeds}
    per_command = {
        str(c["id"]): _rates([r for r in results if r["id"] == c["id"]]) for c in commands
    }
    categories = sorted({str(c["category"]) for c in commands})
    per_category = {c: _rates([r for r in results if r["category"] == c]) for c in categories}
    summary: dict[str, Any] = {
        "path": str(path),
        "llm": llm if custom is False else "custom driver_factory",
        "commands": len(commands),
        "seeds": [int(s) for s in seeds],
        **_rates(results),
        "errors": sum(1 for r in results if r["error"] is not None),
        "per_seed": per_seed,
        "per_command": per_command,
        "per_category": per_category,
        "wall_s": round(time.perf_counter() - started, 3),
        "results": results,
    }
    return summary
