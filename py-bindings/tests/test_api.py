"""The wheel's API against hand-computed expectations and the CLI."""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import point_bench as pb
from conftest import without_timing

OVERTAKE_CTX = {"lane_count": 2, "ego_lane": 0, "speed_limit": 30.0, "ego_speed": 20.0, "horizon": 40.0}


def test_the_shipped_overtake_schedule_checks_clean_and_round_trips(repo):
    text = (repo / "data/schedules/overtake.dsl").read_text()
    s = pb.Schedule.parse(text)
    assert s.behaviours == ["change_left", "accelerate", "change_right"]
    assert s.steps == ["go_left", "pass", "back"]
    assert [d for d in pb.check(text, OVERTAKE_CTX) if d.severity == "error"] == []
    # JSON and text are two spellings of one schedule.
    again = pb.Schedule.parse(s.to_json())
    assert again.to_text() == s.to_text()
    assert pb.Schedule.parse(s.to_dict()).to_json() == s.to_json()


def test_a_speed_over_the_limit_is_found_where_it_is():
    text = (Path(__file__).resolve().parents[2] / "data/schedules/overtake.dsl").read_text()
    found = pb.check(text, dict(OVERTAKE_CTX, speed_limit=20.0))
    over = [d for d in found if "above the speed limit" in d.message]
    # 25 m/s in go_left, 28 m/s in pass and in back's hold: three findings.
    assert [d.pointer for d in over] == [
        "/steps/0/plan/target_speed",
        "/steps/1/plan/target_speed",
        "/steps/2/start/hold/target_speed",
    ]
    assert all(d.severity == "error" and d.span is not None for d in over)
    # The span points at the offending value in the source text.
    line, column = over[0].line_column
    assert text.splitlines()[line - 1][column - 1:].startswith("25 m/s")


def test_a_malformed_schedule_is_a_value_error_with_its_diagnostic():
    with pytest.raises(pb.ScheduleError) as e:
        pb.Schedule.parse("schedule version 1\nbehaviours [fly]\n")
    assert isinstance(e.value, ValueError) and isinstance(e.value, pb.Error)
    (d,) = e.value.diagnostics
    assert d.code == "E001" and d.pointer == "/behaviours/0"
    assert d.line_column == (2, 13)
    assert "unknown behaviour `fly`" in str(e.value)
    # check() reports the same finding instead of raising.
    (c,) = pb.check("schedule version 1\nbehaviours [fly]\n")
    assert c.to_dict()["code"] == "E001"
    with pytest.raises(ValueError):
        pb.check(42)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="context.lane_count"):
        pb.check("{}", {"lane_count": "three"})


def test_the_schema_is_the_cli_s(repo):
    exe = os.environ.get("POINT_BENCH")
    assert exe, "POINT_BENCH must name the point-bench binary (scripts/test.sh sets it)"
    cli = json.loads(subprocess.run([exe, "schema"], check=True, capture_output=True, text=True).stdout)
    assert pb.schema() == cli
    assert "steps" in cli["properties"]


def test_rules_interpret_with_a_context_and_unknown_backends_fail_typed():
    ctx = {"lane_count": 3, "ego_lane": 1, "speed_limit": 20.0}
    i = pb.interpret("Please change to the left lane.", ctx, llm="rules")
    assert i.behaviours == ["change_left"] and not i.fallback
    assert i.usage["calls"] == 1 and i.usage["prompt_tokens"] == 0
    assert i.schedule is not None and i.schedule["behaviours"] == ["change_left"]
    assert i.intents[0]["intent"] == "change_left"
    slow = pb.interpret("Slow down to 36 km/h.", ctx, llm="rules")
    assert slow.behaviours == ["decelerate"]
    assert slow.intents[0]["target_speed_mps"] == pytest.approx(10.0)
    with pytest.raises(ValueError, match="llm"):
        pb.interpret("x", ctx, llm="no-such-backend")
    with pytest.raises(pb.BackendError, match="does not exist"):
        pb.interpret("x", ctx, llm="replay:/nonexistent/cache.jsonl")


def test_scenarios_load_from_every_format_and_broken_files_say_where(repo, shared_data, tmp_path):
    native = pb.load_scenario(repo / "data/point/scenarios/S0001.json")
    assert native.name == "S0001" and not native.imported
    assert native.duration == pytest.approx(45.0) and native.agent_count == 13
    assert "pharmacy" in native.places
    cr = sorted((shared_data / "commonroad").glob("USA_US101-*.xml"))[0]
    s = pb.load_scenario(cr)
    assert s.imported and s.metadata["source"].startswith("commonroad")
    assert s.agent_count > 0 and s.lane_count > 0
    broken = tmp_path / "broken.xml"
    broken.write_text("<commonRoad><lanelet id='1'>")
    with pytest.raises(pb.ScenarioError) as e:
        pb.load_scenario(broken)
    assert isinstance(e.value, ValueError) and "broken.xml" in str(e.value)
    with pytest.raises(FileNotFoundError):
        pb.load_scenario(tmp_path / "missing.json")
    bad_native = tmp_path / "bad.json"
    bad_native.write_text('{"version": 2, "name": 3}')
    with pytest.raises(pb.ScenarioError, match="bad.json"):
        pb.load_scenario(bad_native)


def test_a_run_returns_physical_trajectories_and_its_trace(repo):
    sc = pb.load_scenario(repo / "data/point/scenarios/S0001.json")
    r = pb.run(sc, "Slow down to 10 m/s.", llm="rules", intents=["decelerate"], target_speed=10.0)
    steps = r.record["steps"]
    assert r.ego.shape == (steps + 1, 7) and r.ego.dtype == np.float64
    # 0.1 s steps; the rear axle moves by speed x time.
    assert np.allclose(np.diff(r.ego[:, 0]), 0.1)
    dx = np.hypot(np.diff(r.ego[:, 1]), np.diff(r.ego[:, 2]))
    assert np.allclose(dx, 0.1 * r.ego[:-1, 4], atol=0.05)
    # The ego slows to the target speed, and the verdict is judged.
    assert abs(r.ego[:, 4].min() - 10.0) < 1.0
    assert r.record["predicted"] == ["decelerate"]
    assert isinstance(r.realization["realized"], bool)
    assert r.agents.shape == (steps + 1, len(r.agent_ids), 4)
    # Every closed-loop tick is in the trace, and the schedule's steps too.
    assert len(r.trace["ticks"]) == steps
    assert r.trace["schedule"]["events"][0]["event"] == "entered"
    assert 0.0 <= r.scores["score"] <= 1.0
    with pytest.raises(ValueError, match="intents"):
        pb.run(sc, "Slow down.", llm="oracle")
    with pytest.raises(ValueError, match="method"):
        pb.run(sc, "Slow down.", method="no-such-method", llm="rules")


def test_bench_gives_the_cli_s_records_for_any_thread_count(tmp_path):
    exe = os.environ.get("POINT_BENCH")
    assert exe, "POINT_BENCH must name the point-bench binary (scripts/test.sh sets it)"
    args = dict(methods=["ours", "idm"], llm="oracle,rules", limit=4)
    one = pb.bench("smoke", jobs=1, out=tmp_path / "one", **args)
    two = pb.bench("smoke", jobs=2, out=tmp_path / "two", **args)
    assert len(one) == 4 * 3
    assert without_timing(one) == without_timing(two)
    cli_out = tmp_path / "cli"
    subprocess.run(
        [exe, "run", "--split", "smoke", "--methods", "ours,idm", "--llm", "oracle,rules",
         "--limit", "4", "-j", "2", "--quiet", "--out", str(cli_out)],
        check=True, capture_output=True,
    )
    cli = [json.loads(line) for line in (cli_out / "results.jsonl").read_text().splitlines()]
    assert without_timing(cli) == without_timing(one)
    summary = json.loads((tmp_path / "one" / "summary.json").read_text())
    assert summary["methods"]


def test_ctrl_c_stops_a_bench_keeps_its_runs_and_resumes(tmp_path):
    out = tmp_path / "out"
    timer = threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        pb.bench("dev", methods="ours,pdm-closed", llm="rules", jobs=2, out=out, limit=40)
    stopped = time.monotonic() - t0
    timer.cancel()
    # Runs under way finish (each well under 5 s); nothing new starts.
    assert stopped < 15.0, stopped
    kept = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert 0 < len(kept) < 80
    done = pb.bench("dev", methods="ours,pdm-closed", llm="rules", jobs=2, out=out, limit=40)
    assert len(done) == 80
    by_key = {r["key"]: r for r in without_timing(done)}
    for r in without_timing(kept):
        assert by_key[r["key"]] == r


def test_the_dataset_lookup_honours_the_argument_and_the_environment(tmp_path, monkeypatch):
    assert (Path(pb.data_dir()) / "instructions.jsonl").is_file()
    assert Path(pb.data_dir(tmp_path)) == tmp_path
    monkeypatch.setenv("POINT_DATA", str(tmp_path / "nowhere"))
    assert Path(pb.data_dir()) == tmp_path / "nowhere"
    with pytest.raises(pb.Error, match="nowhere"):
        pb.bench("smoke", methods="idm", limit=1, out=tmp_path / "o")


def lane(i, y, left, right):
    return {"id": i, "centerline": [[0.0, y], [1000.0, y]], "width": 3.5, "speed_limit": 20.0,
            "left": left, "right": right}


def test_the_driver_changes_lane_on_a_hand_integrated_bicycle():
    # Three lanes at y = 0, 3.5, 7 (right to left); the ego in the middle.
    lanes = [lane(0, 0.0, 1, None), lane(1, 3.5, 2, 0), lane(2, 7.0, None, 1)]
    x, y, h, v, steer = 10.0, 3.5, 0.0, 15.0, 0.0
    L = 3.089  # wheelbase; x, y at the rear axle
    d = pb.Driver("Please change to the left lane.", llm="rules")
    obs = {"time": 0.0, "ego": {"x": x, "y": y, "heading": h, "speed": v, "reference": "rear_axle"},
           "lanes": lanes}
    interp = d.reset(obs)
    assert interp is not None and interp.behaviours == ["change_left"]
    for k in range(100):
        yaw_rate = v * np.tan(steer) / L
        obs = {"time": 0.1 * k, "ego": {"x": x, "y": y, "heading": h, "speed": v,
                                        "yaw_rate": yaw_rate, "reference": "rear_axle"}}
        a, steer = d.step(obs)
        x += v * np.cos(h) * 0.1
        y += v * np.sin(h) * 0.1
        h += v * np.tan(steer) / L * 0.1
        v = max(0.0, v + a * 0.1)
    assert abs(y - 7.0) < 0.35 and abs(h) < 0.03
    trace = d.trace()
    assert len(trace) == 100 and any(t["planner"] == "change_left" for t in trace)
    assert all(set(t) >= {"step", "time", "planner", "status", "intervened", "control"} for t in trace)
    with pytest.raises(ValueError, match=r"observation\.ego\.speed"):
        d.step({"time": 10.0, "ego": {"x": 0, "y": 0, "heading": 0, "speed": "fast"}})
    with pytest.raises(pb.Error, match="reset"):
        pb.Driver().step(obs)
