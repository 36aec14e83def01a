"""Running a study: plan the points, skip the finished ones, evaluate the rest on an
executor, journal each result as it arrives and consolidate the dataset.

:func:`run_study` starts (or continues) a study in a result directory;
:func:`resume_study` continues the study stored in a directory after a crash, a killed
worker or an interrupted run. A point whose analysis raises is recorded as failed with
the error as its reason and the study goes on; the progress bar (tqdm, on stderr) shows
the rate and the time left.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from eigengait.studies import storage
from eigengait.studies.analyses import Analysis, Point, ensure_registered, get_analysis
from eigengait.studies.executors import make_executor
from eigengait.studies.spec import Study, StudyError, load_study, parse_study

_WORKER_CACHE: dict[str, tuple[Study, Any, Any]] = {}


@dataclass(frozen=True)
class StudyResult:
    """What a run did: the result ``path``, the consolidated ``dataset``, how many points
    the study has, how many ran now (``ran``), were already done (``skipped``), are ok or
    failed in total, the executor and its worker count, and the wall time of this run."""

    path: Path
    dataset: Any
    n_points: int
    ran: int
    skipped: int
    n_ok: int
    n_failed: int
    executor: str
    workers: int
    wall_time: float
    dashboard: str | None = None

    def summary(self) -> dict:
        return {
            "path": str(self.path),
            "results": str(self.path / storage.RESULTS),
            "study": self.dataset.attrs["study"],
            "n_points": self.n_points,
            "ran": self.ran,
            "skipped": self.skipped,
            "ok": self.n_ok,
            "failed": self.n_failed,
            "executor": self.executor,
            "workers": self.workers,
            "wall_time": self.wall_time,
            **({"dashboard": self.dashboard} if self.dashboard else {}),
        }


def _prepared(text: str, entry: Analysis) -> tuple[Study, Any, Any]:
    """The parsed study, its built model and the analysis context, once per process."""
    ensure_registered(entry)
    key = f"{hash(text)}:{entry.name}"
    if key not in _WORKER_CACHE:
        from eigengait.robots.loading import build_model

        study = parse_study(text)
        system = build_model(study.model, {k: str(v) for k, v in study.options.items()})[0]
        _WORKER_CACHE[key] = (study, system, entry.context(system, study.settings))
    return _WORKER_CACHE[key]


def evaluate_point(text: str, entry: Analysis, index: int) -> dict:
    """Run the analysis of point ``index`` of the study ``text``; never raises for a
    failure of the point itself (it is returned as a failed record with its reason)."""
    study, system, context = _prepared(text, entry)
    values = study.point_values(index)
    merged = {**study.parameters, **values}
    params = dict(zip(system.parameter_names, map(float, system.parameter_vector()), strict=True))
    params.update({k: v for k, v in merged.items() if not k.startswith("state.")})
    state = {k.removeprefix("state."): v for k, v in merged.items() if k.startswith("state.")}
    point = Point(index, values, params, state, system, dict(study.settings), context)
    t0 = time.perf_counter()
    _slow_hook()
    record: dict[str, Any] = {"index": index, "status": "ok", "reason": "", "metrics": {}}
    try:
        metrics = entry.function(point)
        missing = [m for m in study.metrics if m not in metrics]
        if missing:
            raise StudyError(f"analysis {entry.name!r} returned no value for {missing}")
        record["metrics"] = {m: float(metrics[m]) for m in study.metrics}
    except Exception as err:  # a failed point is data: record it and go on
        record["status"] = "failed"
        record["reason"] = " ".join(f"{type(err).__name__}: {err}".split())[:500]
    record["pid"] = os.getpid()
    record["wall_time"] = time.perf_counter() - t0
    return record


def _slow_hook() -> None:
    """Fault-injection for the tests: ``EIGENGAIT_STUDY_SLOW=SECONDS`` makes every point
    take that much longer, so a test can act while a study runs."""
    delay = os.environ.get("EIGENGAIT_STUDY_SLOW")
    if delay:
        time.sleep(float(delay))


def run_study(
    study: Study | str | Path,
    out: str | Path,
    *,
    executor: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dashboard: bool = False,
    progress: bool = True,
    replace: bool = False,
    redo_damaged: bool = False,
) -> StudyResult:
    """Run ``study`` (a :class:`Study`, a study file or its text) into the directory
    ``out``; points already journalled there are skipped. ``replace``: if ``out`` holds
    a different study, delete it first (otherwise that is an error); the directory's lock
    is taken first, so a study another driver is running is never deleted.
    ``redo_damaged``: move damaged journal records to ``out/damaged/`` and compute their
    points again (otherwise a damaged record is an error naming its file). Returns a
    :class:`StudyResult` with the consolidated dataset.

    Nothing is created when the run cannot start (bad executor arguments, an unreachable
    scheduler, a script without a ``__main__`` guard)."""
    if not isinstance(study, Study):
        study = load_study(study)
    root = Path(out)
    t0 = time.perf_counter()
    ex = make_executor(
        executor, workers=workers, scheduler=scheduler, dask_local=dask_local, dashboard=dashboard
    )
    created = not root.exists()
    lock = storage.lock_directory(root)
    try:
        if replace and storage.holds_other_study(root, study):
            storage.clear_directory(root)
        return _run_locked(study, root, ex, progress, t0, redo_damaged)
    except BaseException:
        if created and root.is_dir() and storage.only_lock(root):
            shutil.rmtree(root, ignore_errors=True)
        raise
    finally:
        lock.close()


def _run_locked(
    study: Study, root: Path, ex, progress: bool, t0: float, redo_damaged: bool
) -> StudyResult:
    storage.check_manifest(root, study)
    storage.clean_journal(root)
    records = storage.read_records(root, study.metrics, study.n_points, redo_damaged=redo_damaged)
    n_todo = study.n_points - len(records)
    todo = (i for i in range(study.n_points) if i not in records)
    entry = get_analysis(study.analysis)
    fn = functools.partial(evaluate_point, study.text, entry)
    failed = sum(r["status"] != "ok" for r in records.values())
    n_workers = 1
    with ex if n_todo else contextlib.nullcontext():  # workers start before any file
        manifest = storage.init_directory(root, study, executor=ex.name)
        if n_todo:
            n_workers = ex.workers
            bar = tqdm(
                total=study.n_points,
                initial=len(records),
                desc=study.name,
                unit="pt",
                disable=not progress,
                smoothing=0.1,
            )
            with bar:
                for rec in ex.map_unordered(fn, todo):
                    storage.write_record(root, rec)
                    records[rec["index"]] = rec
                    failed += rec["status"] != "ok"
                    bar.update(1)
                    if failed:
                        bar.set_postfix(failed=failed, refresh=False)
    ds = storage.consolidate(root, study, manifest, records)
    return StudyResult(
        root,
        ds,
        study.n_points,
        n_todo,
        study.n_points - n_todo,
        int(ds.attrs["n_ok"]),
        int(ds.attrs["n_failed"]),
        ex.name,
        n_workers,
        time.perf_counter() - t0,
        getattr(ex, "dashboard_link", None),
    )


def resume_study(out: str | Path, **kwargs: Any) -> StudyResult:
    """Continue the study stored in ``out`` (its ``study.toml``), skipping every finished
    point, and rewrite ``results.zarr`` from the journal; keyword arguments as in
    :func:`run_study`."""
    root = Path(out)
    if not (root / "study.toml").is_file():
        raise StudyError(f"{root} is not a study result directory (no study.toml)")
    return run_study(load_study(root / "study.toml"), root, **kwargs)


def show_study(out: str | Path) -> dict:
    """State of a result directory: the study, how many points are done, ok and failed,
    the provenance, the first failures with their reasons and the damaged journal
    records (see :func:`~eigengait.studies.storage.read_journal`)."""
    root = Path(out)
    if not (root / "manifest.json").is_file() or not (root / "study.toml").is_file():
        raise StudyError(f"{root} is not a study result directory (no manifest.json)")
    study = load_study(root / "study.toml")
    manifest = storage.check_manifest(root, study)
    records, damaged = storage.read_journal(root, study.metrics, study.n_points)
    failures = [
        {"index": i, "reason": r["reason"]}
        for i, r in sorted(records.items())
        if r["status"] != "ok"
    ]
    return {
        "path": str(root),
        "study": manifest["name"],
        "dims": manifest["dims"],
        "shape": manifest["shape"],
        "metrics": manifest["metrics"],
        "n_points": manifest["n_points"],
        "done": len(records),
        "ok": len(records) - len(failures),
        "failed": len(failures),
        "complete": len(records) == manifest["n_points"],
        "consolidated": (root / storage.RESULTS).exists(),
        "failures": failures[:20],
        "damaged": [{"file": str(p), "problem": why} for p, why in damaged[:20]],
        "n_damaged": len(damaged),
        "provenance": {k: v for k, v in manifest["provenance"].items() if k != "study_file"},
    }


__all__ = ["StudyResult", "evaluate_point", "resume_study", "run_study", "show_study"]
