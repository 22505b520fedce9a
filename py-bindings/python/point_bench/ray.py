"""Running the POINT benchmark beyond one machine, with Ray.

:func:`run` splits the selected pairs into deterministic shards (the CLI's
``--shard i/N``), runs each shard as a Ray task, and merges the shards
into ``out`` exactly as ``point-bench merge`` does: the same
``results.jsonl``, ``summary.json`` and tables as one in-process run. A
partial ``results.jsonl`` in ``out`` is resumed: its finished runs are
handed to the tasks, which skip them.

Tasks receive plain values only (split name, method and backend specs,
paths, the text of finished records), never pyo3 objects, which do not
pickle. Every worker needs ``point_bench`` importable: install the wheel
there, or ship it with ``runtime_env={"py_modules": [path_to_wheel]}``.
Each worker finds the dataset by the usual lookup (``POINT_DATA``, the
package data, a checkout); pass ``data=`` only when that path exists on
every worker.

Locally::

    import point_bench.ray
    point_bench.ray.run("smoke", ["ours"], ["oracle", "rules"], out="ray-out")

On a cluster (``ray start --head`` on one machine, ``ray start
--address=HEAD:6379`` on the others), pass ``address="auto"``.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

Names = Union[str, Sequence[str]]


def _joined(v: Names) -> str:
    return v if isinstance(v, str) else ",".join(v)


def _shard_task(
    split: str,
    methods: str,
    llm: str,
    index: int,
    count: int,
    finished: List[str],
    options: Dict[str, Any],
) -> Tuple[str, str]:
    """One shard on a worker: resumes from ``finished``, runs the rest,
    and returns the shard's ``results.jsonl`` and ``run.json`` texts."""
    import point_bench

    with tempfile.TemporaryDirectory(prefix="point-ray-") as tmp:
        if finished:
            Path(tmp, "results.jsonl").write_text("".join(line + "\n" for line in finished))
        point_bench.bench(
            split,
            methods=methods,
            llm=llm,
            out=tmp,
            shard=(index, count),
            **options,
        )
        return (
            Path(tmp, "results.jsonl").read_text(),
            Path(tmp, "run.json").read_text(),
        )


def _finished(out: Path) -> List[str]:
    """The readable record lines of a partial ``results.jsonl``."""
    path = out / "results.jsonl"
    if not path.exists():
        return []
    lines = []
    for line in path.read_text().splitlines():
        try:
            json.loads(line)
        except ValueError:
            continue
        lines.append(line)
    return lines


def run(
    split: str = "test",
    methods: Names = ("ours",),
    llm: Names = ("oracle", "rules"),
    address: Optional[str] = None,
    out: Union[str, "os.PathLike[str]"] = "point-out",
    shards: Optional[int] = None,
    *,
    limit: Optional[int] = None,
    filters: Optional[List[str]] = None,
    seed: int = 0,
    latency: str = "0",
    data: Optional[str] = None,
    model: Optional[str] = None,
    jobs_per_task: int = 1,
    runtime_env: Optional[Dict[str, Any]] = None,
) -> List[Dict[str, Any]]:
    """Runs the benchmark as Ray tasks and merges into ``out``.

    ``address`` is passed to ``ray.init`` (``None``: a local cluster;
    ``"auto"``: the running cluster) unless Ray is already initialised.
    ``shards`` defaults to the cluster's CPU count divided by
    ``jobs_per_task`` (the worker threads of each task). Returns the
    merged records, as :func:`point_bench.bench` does.
    """
    import ray

    import point_bench

    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, runtime_env=runtime_env)
    cpus = int(ray.available_resources().get("CPU", 1))  # type: ignore[no-untyped-call]
    count = shards if shards is not None else max(1, cpus // max(1, jobs_per_task))
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    finished = _finished(out_dir)
    options: Dict[str, Any] = {
        "jobs": jobs_per_task,
        "limit": limit,
        "filters": filters,
        "seed": seed,
        "latency": latency,
        "data": data,
        "model": model,
    }
    task = ray.remote(num_cpus=jobs_per_task)(_shard_task)
    refs = [
        task.remote(split, _joined(methods), _joined(llm), i, count, finished, options)
        for i in range(1, count + 1)
    ]
    shard_root = out_dir / "shards"
    dirs = []
    for i, (results, provenance) in enumerate(ray.get(refs), start=1):
        d = shard_root / f"{i}-of-{count}"
        d.mkdir(parents=True, exist_ok=True)
        (d / "results.jsonl").write_text(results)
        (d / "run.json").write_text(provenance)
        dirs.append(str(d))
    return point_bench.merge(dirs, str(out_dir))


__all__ = ["run"]
