"""Durable storage of a study: a journal of finished points and the consolidated xarray
dataset in zarr.

A result directory holds

* ``study.toml``: the study file, verbatim (what ``study resume`` runs again);
* ``manifest.json``: the study's digest, shape and provenance, written once at the start;
* ``journal/SHARD/INDEX.json``: one record per finished point (status, reason, metrics).
  Each record is written to a temporary file in the same directory, flushed and
  ``fsync``-ed, then renamed onto its final name with :func:`os.replace`, which is atomic
  on POSIX: a crash leaves either no record or a complete one, never a torn one. The file
  name is the point index, so a point can never be stored twice: a re-run after a crash
  that happened between the rename and the driver noticing it rewrites the same file
  with the same content. Leftover temporary files (``*.tmp``) are ignored and removed on
  resume;
* ``results.zarr``: the dataset built from the journal by :func:`consolidate`; it is
  written to a temporary directory and renamed into place, so a crash while
  consolidating leaves the old dataset (or none) and the journal, from which it is
  rebuilt.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from eigengait.studies.spec import SAMPLE_DIM, Study, StudyError

FORMAT = 1
SHARD = 1000  # records per journal directory
STATUS_PENDING, STATUS_OK, STATUS_FAILED = 0, 1, 2
STATUS_MEANINGS = "pending ok failed"
RESULTS = "results.zarr"
#: attributes that describe one run rather than the study (differ between executors)
RUN_ATTRS = ("executor", "created", "consolidated")


def record_path(root: Path, index: int) -> Path:
    return root / "journal" / f"{index // SHARD:05d}" / f"{index:08d}.json"


def write_record(root: Path, record: Mapping[str, Any]) -> Path:
    """Write one point's record atomically and durably (see the module doc)."""
    path = record_path(root, int(record["index"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    data = json.dumps(record, sort_keys=True).encode()
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        half = len(data) // 2
        fh.write(data[:half])
        _crash_hook(int(record["index"]), fh)
        fh.write(data[half:])
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


def _crash_hook(index: int, fh) -> None:
    """Fault-injection for the tests: with ``EIGENGAIT_STUDY_KILL_AT=N`` the process kills
    itself with SIGKILL half-way through writing the record of point ``N``."""
    target = os.environ.get("EIGENGAIT_STUDY_KILL_AT")
    if target is not None and int(target) == index:
        import signal

        fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_records(root: Path) -> dict[int, dict]:
    """Every complete record of the journal by point index."""
    out: dict[int, dict] = {}
    for path in sorted((root / "journal").glob("*/*.json")):
        rec = json.loads(path.read_text())
        if int(rec["index"]) != int(path.stem):
            raise StudyError(f"journal record {path} holds point {rec['index']}")
        out[int(rec["index"])] = rec
    return out


def clean_journal(root: Path) -> int:
    """Remove temporary files of interrupted writes; returns how many."""
    stale = list((root / "journal").glob("*/*.tmp"))
    for path in stale:
        path.unlink(missing_ok=True)
    for path in root.glob(f".{RESULTS}.*"):
        shutil.rmtree(path, ignore_errors=True)
    return len(stale)


def lock_directory(root: Path):
    """Hold an exclusive lock on ``root`` while a driver runs in it (released when the
    process ends, however it ends); a second driver on the same directory is refused."""
    import fcntl

    root.mkdir(parents=True, exist_ok=True)
    fh = open(root / ".lock", "a+")  # noqa: SIM115 - held until the run ends
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise StudyError(f"{root} is in use by another running study driver") from None
    return fh


def init_directory(root: Path, study: Study, *, executor: str) -> dict:
    """Create ``root`` for ``study`` (or check that it holds this very study)."""
    root.mkdir(parents=True, exist_ok=True)
    manifest_path = root / "manifest.json"
    if manifest_path.is_file():
        manifest = json.loads(manifest_path.read_text())
        if manifest["digest"] != study.digest:
            raise StudyError(
                f"{root} holds results of a different study ({manifest['name']!r}); "
                "choose another --out directory"
            )
        return manifest
    manifest = {
        "format": FORMAT,
        "name": study.name,
        "digest": study.digest,
        "dims": list(study.dims),
        "shape": list(study.shape),
        "n_points": study.n_points,
        "metrics": list(study.metrics),
        "provenance": provenance(study),
        "executor": executor,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    _atomic_text(root / "study.toml", study.text)
    _atomic_text(manifest_path, json.dumps(manifest, indent=1))
    return manifest


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def provenance(study: Study) -> dict:
    """Versions of eigengait and its dependencies, the git revision (if the package is in
    a git checkout), the study file and its seed."""
    from importlib.metadata import PackageNotFoundError, version

    from eigengait import __version__

    versions = {"python": sys.version.split()[0]}
    for pkg in ("casadi", "numpy", "scipy", "xarray", "zarr", "dask", "distributed"):
        try:
            versions[pkg] = version(pkg)
        except PackageNotFoundError:
            versions[pkg] = "not installed"
    return {
        "eigengait_version": __version__,
        "versions": versions,
        "git_revision": git_revision(),
        "study_file": study.text,
        "study_digest": study.digest,
        "seed": -1 if study.seed is None else study.seed,
    }


def git_revision() -> str:
    """``git describe``-like revision of the eigengait checkout, or ``"unknown"``."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def build_dataset(study: Study, records: Mapping[int, Mapping], manifest: Mapping):
    """The xarray dataset of ``records``: one coordinate per grid parameter (or the
    ``sample`` dimension with the draws as coordinates), a variable per metric (NaN where
    not computed), ``status`` (0 pending, 1 ok, 2 failed) and ``reason``."""
    import xarray as xr

    shape, dims = study.shape, study.dims
    n = study.n_points
    status = np.zeros(n, dtype="i1")
    reasons = [""] * n
    values = {m: np.full(n, np.nan) for m in study.metrics}
    for i, rec in records.items():
        status[i] = STATUS_OK if rec["status"] == "ok" else STATUS_FAILED
        reasons[i] = rec.get("reason", "")
        for m in study.metrics:
            v = rec.get("metrics", {}).get(m)
            values[m][i] = np.nan if v is None else float(v)
    coords: dict[str, Any] = {v.name: (v.name, v.values) for v in study.grid}
    for v in study.varied:
        if v.random:
            coords[v.name] = (SAMPLE_DIM, v.values)
    if any(v.random for v in study.varied):
        coords[SAMPLE_DIM] = (SAMPLE_DIM, np.arange(study.samples))
    width = max(1, *(len(r) for r in reasons))
    data = {m: (dims, values[m].reshape(shape)) for m in study.metrics}
    data["status"] = (
        dims,
        status.reshape(shape),
        {"flag_values": [0, 1, 2], "flag_meanings": STATUS_MEANINGS},
    )
    data["reason"] = (dims, np.array(reasons, dtype=f"U{width}").reshape(shape))
    prov = manifest["provenance"]
    attrs = {
        "study": study.name,
        "description": study.description,
        "model": study.model,
        "analysis": study.analysis,
        "fixed_parameters": json.dumps(study.parameters, sort_keys=True),
        "n_points": n,
        "n_ok": int((status == STATUS_OK).sum()),
        "n_failed": int((status == STATUS_FAILED).sum()),
        "eigengait_version": prov["eigengait_version"],
        "versions": json.dumps(prov["versions"], sort_keys=True),
        "git_revision": prov["git_revision"],
        "study_file": prov["study_file"],
        "study_digest": prov["study_digest"],
        "seed": prov["seed"],
        "executor": manifest.get("executor", ""),
        "created": manifest.get("created", ""),
        "consolidated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return _with_metadata(xr.Dataset(data, coords=coords, attrs=attrs), study)


def _with_metadata(ds, study: Study):
    """Units, long names and roles of the coordinates and metrics (CF conventions), from
    the model's declared names and units (:mod:`eigengait.studies.metadata`)."""
    from eigengait.robots.loading import build_model
    from eigengait.studies.metadata import annotate, describe

    try:
        system = build_model(study.model, {k: str(v) for k, v in study.options.items()})[0]
    except Exception:  # the data stand without their labels; the study already validated
        return ds
    return annotate(ds, describe(study, system))


def consolidate(root: Path, study: Study, manifest: Mapping, records=None):
    """Write ``results.zarr`` from the journal (atomically replaced); returns the dataset."""
    records = read_records(root) if records is None else records
    ds = build_dataset(study, records, manifest)
    final = root / RESULTS
    tmp = root / f".{RESULTS}.{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    ds.to_zarr(tmp, mode="w", zarr_format=2, consolidated=True)
    old = root / f".{RESULTS}.old.{os.getpid()}"
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)
    _fsync_dir(root)
    return ds


def open_results(path: str | Path):
    """The dataset of a result directory (or of a ``results.zarr`` itself), loaded. A
    directory whose study has not finished (no ``results.zarr`` yet) gives the dataset
    of its journal so far, unfinished points with status 0 (pending)."""
    import xarray as xr

    from eigengait.studies.spec import load_study

    path = Path(path)
    store = path / RESULTS if (path / RESULTS).exists() else path
    if not (store / ".zmetadata").exists() and not (store / ".zgroup").exists():
        if (path / "study.toml").is_file() and (path / "manifest.json").is_file():
            manifest = json.loads((path / "manifest.json").read_text())
            return build_dataset(load_study(path / "study.toml"), read_records(path), manifest)
        raise StudyError(f"{path} holds no study results (no {RESULTS}); run the study first")
    with xr.open_zarr(store, consolidated=True) as ds:
        return ds.load()


def holds_other_study(root: Path, study: Study) -> bool:
    """Whether ``root`` is a result directory of a study other than ``study``."""
    manifest = root / "manifest.json"
    return manifest.is_file() and json.loads(manifest.read_text())["digest"] != study.digest


__all__ = [
    "RESULTS",
    "RUN_ATTRS",
    "build_dataset",
    "consolidate",
    "open_results",
    "provenance",
    "read_records",
    "write_record",
]
