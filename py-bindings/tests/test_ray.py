"""The Ray runner gives the in-process runner's records, and resumes."""

import json

import pytest
import ray

import point_bench as pb
import point_bench.ray as pray
from conftest import without_timing


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False)
    yield
    ray.shutdown()


ARGS = dict(limit=6)


def test_ray_shards_merge_into_the_in_process_records(cluster, tmp_path):
    local = pb.bench("smoke", methods=["ours", "idm"], llm=["oracle", "rules"], jobs=2,
                     out=tmp_path / "local", **ARGS)
    merged = pray.run("smoke", ["ours", "idm"], ["oracle", "rules"], out=tmp_path / "ray",
                      shards=3, **ARGS)
    assert len(merged) == 6 * 3
    assert without_timing(merged) == without_timing(local)
    # The same files as the in-process runner.
    on_disk = [json.loads(line) for line in (tmp_path / "ray" / "results.jsonl").read_text().splitlines()]
    assert without_timing(on_disk) == without_timing(local)
    a = json.loads((tmp_path / "ray" / "summary.json").read_text())
    b = json.loads((tmp_path / "local" / "summary.json").read_text())
    a.pop("timing", None), b.pop("timing", None)
    a.pop("provenance", None), b.pop("provenance", None)
    assert a == b


def test_ray_resumes_a_partial_results_file(cluster, tmp_path):
    full = pb.bench("smoke", methods=["ours"], llm=["rules"], jobs=2, out=tmp_path / "full", **ARGS)
    out = tmp_path / "partial"
    out.mkdir()
    lines = (tmp_path / "full" / "results.jsonl").read_text().splitlines()
    # Two finished runs, and a line cut short by a crash.
    (out / "results.jsonl").write_text(lines[0] + "\n" + lines[1] + "\n" + lines[2][:40])
    merged = pray.run("smoke", ["ours"], ["rules"], out=out, shards=2, **ARGS)
    assert without_timing(merged) == without_timing(full)
    # The two finished runs were kept as they were (timing included).
    kept = {r["key"]: r for r in merged}
    for line in lines[:2]:
        r = json.loads(line)
        assert kept[r["key"]] == r
