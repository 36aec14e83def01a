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
  rebuilt. Its ``digest`` attribute holds a SHA-256 of every variable, so a missing or
  truncated chunk is found when the store is opened (:func:`open_results`) instead of
  reading as NaN.

Every record is checked when it is read (:func:`read_journal`): a damaged one (torn by a
disk or a hand edit, or not the shape the runner writes) is named with its file, and
``study resume --redo-damaged`` moves it to ``damaged/`` and computes the point again.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
import warnings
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


def record_problem(path: Path, rec: Any, metrics: tuple[str, ...] | None = None) -> str:
    """Why the journal record ``rec`` read from ``path`` is not one the runner writes
    (``""`` if it is): an object with the point ``index`` of its file name, ``status``
    ``ok`` or ``failed``, a ``reason`` string and ``metrics`` mapping names to numbers
    (every metric of the study for an ok point)."""
    if not isinstance(rec, dict):
        return f"not a JSON object but {type(rec).__name__}"
    index = rec.get("index")
    if isinstance(index, bool) or not isinstance(index, int):
        return f"'index' is {index!r}, not a point index"
    if not path.stem.isdigit() or index != int(path.stem):
        return f"holds point {index}, but its file name is {path.name}"
    if rec.get("status") not in ("ok", "failed"):
        return f"'status' is {rec.get('status')!r}, not 'ok' or 'failed'"
    if not isinstance(rec.get("reason", ""), str):
        return f"'reason' is {rec.get('reason')!r}, not a string"
    values = rec.get("metrics", {})
    if not isinstance(values, dict):
        return f"'metrics' is {values!r}, not a table of numbers"
    for name, value in values.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            return f"metric {name!r} is {value!r}, not a number"
    if metrics is not None and rec["status"] == "ok":
        missing = [m for m in metrics if m not in values]
        if missing:
            return f"an ok point without the metric(s) {', '.join(missing)}"
    return ""


def read_journal(
    root: Path, metrics: tuple[str, ...] | None = None, n_points: int | None = None
) -> tuple[dict[int, dict], list[tuple[Path, str]]]:
    """The journal's records by point index and its damaged records as ``(file, why)``
    (see :func:`record_problem`; also a record of a point beyond ``n_points``)."""
    out: dict[int, dict] = {}
    damaged: list[tuple[Path, str]] = []
    for path in sorted((root / "journal").glob("*/*.json")):
        try:
            rec = json.loads(path.read_bytes())
        except (OSError, UnicodeDecodeError, ValueError) as err:
            damaged.append((path, f"not valid JSON ({err})"))
            continue
        why = record_problem(path, rec, metrics)
        if not why and n_points is not None and not 0 <= rec["index"] < n_points:
            why = f"point {rec['index']} is outside the study's {n_points} points"
        if why:
            damaged.append((path, why))
        else:
            out[rec["index"]] = rec
    return out, damaged


def damaged_error(root: Path, damaged: list[tuple[Path, str]]) -> StudyError:
    path, why = damaged[0]
    more = f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else ""
    return StudyError(
        f"journal record {path} is damaged: {why}{more}. Run `eigengait study resume {root}"
        " --redo-damaged` to set damaged records aside (in damaged/) and compute their"
        " points again"
    )


def read_records(
    root: Path,
    metrics: tuple[str, ...] | None = None,
    n_points: int | None = None,
    *,
    redo_damaged: bool = False,
) -> dict[int, dict]:
    """Every record of the journal by point index; a damaged record raises
    :class:`StudyError` naming its file, or with ``redo_damaged`` is moved to
    ``root/damaged/`` (kept, not deleted) so that its point runs again."""
    records, damaged = read_journal(root, metrics, n_points)
    if damaged and not redo_damaged:
        raise damaged_error(root, damaged)
    for path, why in damaged:
        aside = root / "damaged" / path.name
        aside.parent.mkdir(exist_ok=True)
        os.replace(path, aside)
        warnings.warn(f"set aside the damaged journal record {path} ({why})", stacklevel=2)
    return records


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

    if root.exists() and not root.is_dir():
        raise StudyError(f"{root} exists and is not a directory; choose another --out")
    try:
        root.mkdir(parents=True, exist_ok=True)
        fh = open(root / ".lock", "a+")  # noqa: SIM115 - held until the run ends
    except OSError as err:
        raise StudyError(f"cannot create the result directory {root}: {err.strerror}") from None
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise StudyError(f"{root} is in use by another running study driver") from None
    return fh


def clear_directory(root: Path) -> None:
    """Delete everything in ``root`` except its lock file (held by the caller)."""
    for entry in root.iterdir():
        if entry.name == ".lock":
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def only_lock(root: Path) -> bool:
    """Whether ``root`` holds nothing but its lock file."""
    return all(entry.name == ".lock" for entry in root.iterdir())


def check_manifest(root: Path, study: Study) -> dict | None:
    """The manifest of ``root`` if it holds this very study, ``None`` if it holds none;
    another study raises :class:`StudyError`."""
    manifest_path = root / "manifest.json"
    if not manifest_path.is_file():
        return None
    try:
        manifest = json.loads(manifest_path.read_text())
        digest, name = manifest["digest"], manifest["name"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise StudyError(f"{manifest_path} is damaged ({err}); choose another --out") from None
    if digest != study.digest:
        raise StudyError(
            f"{root} holds results of a different study ({name!r}); choose another --out"
            " directory (or replace=True to delete them)"
        )
    return manifest


def init_directory(root: Path, study: Study, *, executor: str) -> dict:
    """Create ``root`` for ``study`` (or check that it holds this very study)."""
    root.mkdir(parents=True, exist_ok=True)
    manifest_path = root / "manifest.json"
    existing = check_manifest(root, study)
    if existing is not None:
        return existing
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
    ds = _with_metadata(xr.Dataset(data, coords=coords, attrs=attrs), study)
    ds.attrs["digest"] = json.dumps(digests(ds), sort_keys=True)
    return ds


def digests(ds) -> dict[str, str]:
    """SHA-256 of every data variable of ``ds`` (dtype, shape and values)."""
    out = {}
    for name in sorted(ds.data_vars):
        arr = np.ascontiguousarray(ds[name].values)
        h = hashlib.sha256(f"{arr.dtype.str}{arr.shape}".encode())
        h.update(arr.tobytes())
        out[name] = h.hexdigest()
    return out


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
    if records is None:
        records = read_records(root, study.metrics, study.n_points)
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


def _journal_dataset(path: Path):
    from eigengait.studies.spec import load_study

    manifest = json.loads((path / "manifest.json").read_text())
    study = load_study(path / "study.toml")
    return build_dataset(study, read_records(path, study.metrics, study.n_points), manifest)


def _load_store(store: Path):
    """The dataset of a zarr store, checked against its digests: ``(dataset, problem)``
    with ``problem`` ``""`` for a sound store."""
    import xarray as xr

    try:
        ds = xr.open_zarr(store, consolidated=True)
    except Exception as err:  # zarr raises many kinds for torn metadata
        return None, f"it cannot be opened ({type(err).__name__}: {err})"
    with ds:
        for name, var in ds.variables.items():
            try:
                var.load()
            except Exception as err:  # numcodecs/blosc raise many kinds for a torn chunk
                return None, f"{name} cannot be read ({type(err).__name__}: {err})"
        ds = ds.load()
    try:
        expected = json.loads(ds.attrs["digest"])
    except (KeyError, TypeError, ValueError):
        return ds, "it has no digest of its values (written by an older eigengait)"
    actual = digests(ds)
    bad = [k for k in sorted(set(expected) | set(actual)) if expected.get(k) != actual.get(k)]
    if bad:
        return ds, f"the values of {', '.join(bad)} differ from their digest (a lost chunk?)"
    return ds, ""


def open_results(path: str | Path):
    """The dataset of a result directory (or of a ``results.zarr`` itself), loaded and
    verified. A directory whose study has not finished (no ``results.zarr`` yet) gives
    the dataset of its journal so far, unfinished points with status 0 (pending).

    The store is checked against the digests written with it and, in a result directory,
    against the journal (how many points are done): a damaged or stale store is rebuilt
    in memory from the journal, with a warning saying so (``study resume DIR`` rewrites
    it); a damaged ``results.zarr`` without its journal raises :class:`StudyError`."""
    path = Path(path)
    store = path / RESULTS if (path / RESULTS).exists() else path
    has_journal = (path / "study.toml").is_file() and (path / "manifest.json").is_file()
    if not (store / ".zmetadata").exists() and not (store / ".zgroup").exists():
        if has_journal:
            return _journal_dataset(path)
        raise StudyError(f"{path} holds no study results (no {RESULTS}); run the study first")
    ds, problem = _load_store(store)
    if has_journal and not problem:
        done = len(list((path / "journal").glob("*/*.json")))
        stored = int(ds.attrs.get("n_ok", 0)) + int(ds.attrs.get("n_failed", 0))
        if done != stored:
            problem = f"it holds {stored} finished points, the journal {done}"
    if not problem:
        return ds
    if not has_journal:
        raise StudyError(f"the result store {store} is damaged: {problem}")
    warnings.warn(
        f"{store} is damaged or stale: {problem}; using the journal instead (run `eigengait"
        f" study resume {path}` to rewrite it)",
        StoreRepairedWarning,
        stacklevel=2,
    )
    return _journal_dataset(path)


class StoreRepairedWarning(UserWarning):
    """``results.zarr`` did not match its digests or its journal; the dataset was rebuilt
    from the journal."""


def holds_other_study(root: Path, study: Study) -> bool:
    """Whether ``root`` is a result directory of a study other than ``study`` (or one
    whose manifest is damaged)."""
    try:
        check_manifest(root, study)
    except StudyError:
        return True
    return False


__all__ = [
    "RESULTS",
    "RUN_ATTRS",
    "StoreRepairedWarning",
    "build_dataset",
    "consolidate",
    "open_results",
    "provenance",
    "read_journal",
    "read_records",
    "write_record",
]
