"""Study files: a declarative TOML description of a campaign, parsed and validated before
anything runs.

A study file names a zoo model (with build options), fixed parameter values, the varied
parameters, the analysis to run at every point and the metrics to keep::

    [study]
    name = "slip-map"
    seed = 7           # required when a parameter is drawn at random
    samples = 40       # number of random draws (the "sample" dimension)

    [model]
    name = "slip"
    options = {}       # build options of the model (its OPTIONS)

    [parameters]       # fixed values of model parameters
    m = 80.0

    [vary.k]           # one table per varied parameter; one of:
    range = [10e3, 40e3]   # with n: n evenly spaced values (both ends included)
    n = 20
    # values = [...]        an explicit grid
    # logrange = [a, b]     with n: geometrically spaced
    # uniform = [lo, hi]    a random draw per sample
    # normal = [mean, std]  a random draw per sample

    [analysis]
    kind = "orbit"     # a registered analysis (eigengait.studies.analyses)
    # ... settings of that analysis, checked against its declared settings

    [metrics]
    keep = ["stable", "spectral_radius"]   # default: every metric of the analysis

Every grid parameter is one dimension of the result (its coordinate is the parameter);
all random parameters share the ``sample`` dimension (draws from
``numpy.random.default_rng(seed)`` in file order). A varied name is a model parameter or
``state.NAME`` (an initial or guess state value, passed to the analysis). The file is
read with :mod:`tomllib`: parsing runs no code, and every value is checked against a
fixed schema; a problem raises :class:`StudyError` naming the key. Every number must be
finite; a mass or inertia (unit ``kg``, ``kg m^2``) must be positive and a linear
stiffness or damping (``N/m``, ``Nm/rad``, ``Ns/m``, ``Nms/rad``) non-negative.

The study name becomes a directory name (``study-NAME``), so it is letters, digits and
``_ . + -`` (spaces allowed inside), at most 100 characters, never a path. A study has
at most :data:`MAX_POINTS` points (grid size times samples): a bigger campaign is a
mistake or belongs split into several studies (its dataset alone would need gigabytes).
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eigengait.errors import ModelError

SAMPLE_DIM = "sample"
GRID_KINDS = ("values", "range", "logrange")
RANDOM_KINDS = ("uniform", "normal")
_TOP = {"study", "model", "parameters", "vary", "analysis", "metrics"}
_STUDY = {"name": str, "description": str, "seed": int, "samples": int}
_MODEL = {"name": str, "options": dict}
_VARY = {"values": list, "range": list, "logrange": list, "uniform": list, "normal": list, "n": int}
#: the largest number of points (grid size x samples) a study may have
MAX_POINTS = 1_000_000
_NAME = re.compile(r"[^\W_][\w.+\- ]{0,99}")
#: units of parameters that must be > 0 (mass, inertia) and >= 0 (linear springs, dampers)
POSITIVE_UNITS = frozenset({"kg", "kg m^2"})
NON_NEGATIVE_UNITS = frozenset({"N/m", "Nm/rad", "Ns/m", "Nms/rad"})


class StudyError(ModelError):
    """A malformed study file; the message names the offending key."""


@dataclass(frozen=True)
class Varied:
    """One varied quantity: ``name`` (a parameter, or ``state.X``), ``kind`` (one of
    :data:`GRID_KINDS` or :data:`RANDOM_KINDS`) and its ``values`` (the grid, or the
    draws of every sample)."""

    name: str
    kind: str
    values: np.ndarray

    @property
    def random(self) -> bool:
        return self.kind in RANDOM_KINDS


@dataclass(frozen=True)
class Study:
    """A validated study: everything needed to run it, plus its source ``text``."""

    name: str
    description: str
    model: str
    options: dict[str, Any]
    parameters: dict[str, float]
    varied: tuple[Varied, ...]
    analysis: str
    settings: dict[str, Any]
    metrics: tuple[str, ...]
    seed: int | None
    samples: int
    text: str = field(repr=False)

    @property
    def digest(self) -> str:
        """SHA-256 of the study text: identifies the study in a result directory."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def grid(self) -> tuple[Varied, ...]:
        return tuple(v for v in self.varied if not v.random)

    @property
    def dims(self) -> tuple[str, ...]:
        """Result dimensions: one per grid parameter, then ``sample`` if any draw."""
        extra = (SAMPLE_DIM,) if any(v.random for v in self.varied) else ()
        return tuple(v.name for v in self.grid) + extra

    @property
    def shape(self) -> tuple[int, ...]:
        extra = (self.samples,) if any(v.random for v in self.varied) else ()
        return tuple(len(v.values) for v in self.grid) + extra

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def point_values(self, index: int) -> dict[str, float]:
        """The varied values of point ``index`` (C order over :attr:`shape`)."""
        where = np.unravel_index(index, self.shape) if self.shape else ()
        grid = dict(zip((v.name for v in self.grid), where, strict=False))
        sample = where[-1] if any(v.random for v in self.varied) else None
        return {v.name: float(v.values[sample if v.random else grid[v.name]]) for v in self.varied}


def load_study(source: str | Path) -> Study:
    """Read and validate a study file (a path, or the TOML text itself if it contains a
    newline). Raises :class:`StudyError` naming the offending key."""
    if isinstance(source, Path) or "\n" not in str(source):
        path = Path(source)
        if not path.is_file():
            raise StudyError(f"study file {str(path)!r} does not exist")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise StudyError(f"study file {str(path)!r} cannot be read: {err}") from None
    else:
        text = str(source)
    return parse_study(text)


def parse_study(text: str) -> Study:
    """Validate the TOML ``text`` of a study (see the module doc) and build its model
    once to check parameter, state, metric and setting names."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise StudyError(f"the study file is not valid TOML: {err}") from None
    except RecursionError:
        raise StudyError("the study file is not a study: its values nest too deeply") from None
    _keys("", doc, _TOP, required=("study", "model", "analysis"))
    study = _table(doc, "study")
    _typed("study", study, _STUDY, required=("name",))
    _check_name(study["name"])
    if study.get("seed") is not None and not 0 <= study["seed"] < 2**63:
        raise StudyError(
            f"study.seed: expected an integer from 0 to 2**63 - 1, got {study['seed']}"
        )
    model = _table(doc, "model")
    _typed("model", model, _MODEL, required=("name",))
    system = _build(model["name"], model.get("options", {}))
    fixed = _numbers("parameters", _table(doc, "parameters", optional=True))
    for key, value in fixed.items():
        _check_parameter(system, f"parameters.{key}", key)
        _check_sign(system, f"parameters.{key}", key, [value])
    vary = _table(doc, "vary", optional=True)
    seed, samples = study.get("seed"), study.get("samples")
    varied = tuple(_varied(system, key, vary[key], fixed) for key in vary)
    randoms = [v for v in varied if v.random]
    if randoms and seed is None:
        raise StudyError(f"study.seed: required for the random draws of vary.{randoms[0].name}")
    if randoms and samples is None:
        raise StudyError(f"study.samples: required for the random draws of vary.{randoms[0].name}")
    if samples is not None and samples < 1:
        raise StudyError(f"study.samples: must be at least 1, got {samples}")
    if samples is not None and not randoms:
        raise StudyError("study.samples: given, but no [vary] entry is a random draw")
    size = math.prod([len(v.values) for v in varied if not v.random] + [samples or 1])
    if size > MAX_POINTS:
        raise StudyError(
            f"study: {size:.3g} points (grid size x samples) exceed the limit of {MAX_POINTS:,};"
            " reduce vary.*.n or study.samples, or split the campaign into several studies"
        )
    if randoms:
        rng = np.random.default_rng(seed)
        varied = tuple(_draw(v, rng, samples) if v.random else v for v in varied)
    for v in varied:
        _check_sign(system, f"vary.{v.name}", v.name, v.values, drawn=v.random)
    from eigengait.studies.analyses import check_settings, get_analysis

    analysis = _table(doc, "analysis")
    kind = analysis.get("kind")
    if not isinstance(kind, str):
        raise StudyError("analysis.kind: required, a string naming a registered analysis")
    entry = get_analysis(kind)
    settings = {k: v for k, v in analysis.items() if k != "kind"}
    _finite("analysis", settings)
    check_settings(entry, settings, system)
    available = entry.metric_names(system, settings)
    metrics_doc = _table(doc, "metrics", optional=True)
    _keys("metrics", metrics_doc, {"keep"})
    keep = metrics_doc.get("keep", list(available))
    if not isinstance(keep, list) or not all(isinstance(m, str) for m in keep) or not keep:
        raise StudyError("metrics.keep: expected a non-empty list of metric names")
    for m in keep:
        if m not in available:
            from eigengait.errors import unknown_name

            raise StudyError(f"metrics.keep: {unknown_name('metric', m, available)}")
    if len(set(keep)) != len(keep):
        raise StudyError("metrics.keep: a metric is listed twice")
    return Study(
        name=study["name"],
        description=study.get("description", ""),
        model=model["name"],
        options=dict(model.get("options", {})),
        parameters=fixed,
        varied=varied,
        analysis=kind,
        settings=settings,
        metrics=tuple(keep),
        seed=seed,
        samples=int(samples or 1),
        text=text,
    )


# -- helpers ----------------------------------------------------------------------------------
def _keys(where: str, table: Mapping, allowed, required=()) -> None:
    prefix = f"{where}." if where else ""
    for key in table:
        if key not in allowed:
            from eigengait.errors import unknown_name

            raise StudyError(f"{prefix}{key}: {unknown_name('key', key, sorted(allowed))}")
    for key in required:
        if key not in table:
            raise StudyError(f"{prefix}{key}: required key is missing")


def _table(doc: Mapping, key: str, optional: bool = False) -> dict:
    value = doc.get(key, {} if optional else None)
    if not isinstance(value, dict):
        raise StudyError(f"{key}: expected a table [{key}], got {_kind(value)}")
    return value


def _typed(where: str, table: Mapping, schema: Mapping[str, type], required=()) -> None:
    _keys(where, table, schema, required)
    for key, value in table.items():
        want = schema[key]
        ok = isinstance(value, want) and not (want is int and isinstance(value, bool))
        if not ok:
            raise StudyError(f"{where}.{key}: expected {want.__name__}, got {_kind(value)}")


def _kind(value: Any) -> str:
    return "nothing" if value is None else f"{type(value).__name__} {value!r}"


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise StudyError(f"{key}: expected a number, got {_kind(value)}")
    if not math.isfinite(value):
        raise StudyError(f"{key}: expected a finite number, got {value!r}")
    return float(value)


def _finite(where: str, value: Any) -> None:
    """Every number in ``value`` (nested tables and lists) is finite."""
    if isinstance(value, float) and not math.isfinite(value):
        raise StudyError(f"{where}: expected a finite number, got {value!r}")
    if isinstance(value, dict):
        for k, v in value.items():
            _finite(f"{where}.{k}", v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite(f"{where}[{i}]", v)


def _check_name(name: str) -> None:
    if not _NAME.fullmatch(name) or name != name.strip():
        raise StudyError(
            f"study.name: {name!r} is not a usable name (it names the result directory): use"
            " letters, digits and _ . + - (spaces inside), at most 100 characters, starting"
            " with a letter or digit"
        )


def _check_sign(system, key: str, name: str, values, drawn: bool = False) -> None:
    """Masses and inertias > 0, linear springs and dampers >= 0 (by the parameter's unit)."""
    if name.startswith("state."):
        return
    unit = next((p.unit for p in system.parameters if p.name == name), "")
    positive = unit in POSITIVE_UNITS
    if not positive and unit not in NON_NEGATIVE_UNITS:
        return
    bad = [float(v) for v in values if (v <= 0 if positive else v < 0)]
    if bad:
        need = "> 0" if positive else ">= 0"
        what = "draws include" if drawn else "got"
        raise StudyError(f"{key}: {name} [{unit}] must be {need}; {what} {bad[0]:g}")


def _numbers(where: str, table: Mapping) -> dict[str, float]:
    return {k: _number(f"{where}.{k}", v) for k, v in table.items()}


def _build(name: str, options: Mapping):
    from eigengait.robots.loading import build_model

    for key, value in options.items():
        if not isinstance(value, str | int | float | bool):
            raise StudyError(f"model.options.{key}: expected a scalar, got {_kind(value)}")
    try:
        return build_model(name, {k: str(v) for k, v in options.items()})[0]
    except ModelError as err:
        raise StudyError(f"model: {err}") from None


def _check_parameter(system, key: str, name: str) -> None:
    if name.startswith("state."):
        state = name.removeprefix("state.")
        if state not in system.state_names:
            from eigengait.errors import unknown_name

            raise StudyError(f"{key}: {unknown_name('state', state, system.state_names)}")
    elif name not in system.parameter_names:
        from eigengait.errors import unknown_name

        raise StudyError(f"{key}: {unknown_name('parameter', name, system.parameter_names)}")


def _varied(system, name: str, spec: Any, fixed: Mapping) -> Varied:
    where = f"vary.{name}"
    if not isinstance(spec, dict):
        raise StudyError(f"{where}: expected a table, got {_kind(spec)}")
    _typed(where, spec, _VARY)
    _check_parameter(system, where, name)
    if name in fixed:
        raise StudyError(f"{where}: {name!r} is also fixed in [parameters]")
    kinds = [k for k in (*GRID_KINDS, *RANDOM_KINDS) if k in spec]
    if len(kinds) != 1:
        raise StudyError(
            f"{where}: give exactly one of {', '.join((*GRID_KINDS, *RANDOM_KINDS))}"
            f" (got {', '.join(kinds) or 'none'})"
        )
    kind = kinds[0]
    raw = [_number(f"{where}.{kind}[{i}]", v) for i, v in enumerate(spec[kind])]
    needs_n = kind in ("range", "logrange")
    if "n" in spec and not needs_n:
        raise StudyError(f"{where}.n: only for range and logrange (random draws use study.samples)")
    if kind == "values":
        if not raw:
            raise StudyError(f"{where}.values: empty grid")
        if len(set(raw)) != len(raw):
            raise StudyError(f"{where}.values: a value is listed twice")
        return Varied(name, kind, np.array(raw))
    if len(raw) != 2:
        raise StudyError(f"{where}.{kind}: expected two numbers, got {len(raw)}")
    a, b = raw
    if kind in RANDOM_KINDS:
        if kind == "uniform" and not a < b:
            raise StudyError(f"{where}.uniform: empty range [{a}, {b}] (need low < high)")
        if kind == "normal" and not b > 0:
            raise StudyError(f"{where}.normal: the standard deviation must be > 0, got {b}")
        return Varied(name, kind, np.array(raw))
    n = spec.get("n")
    if n is None:
        raise StudyError(f"{where}.n: required with {kind}")
    if n < 1:
        raise StudyError(f"{where}.n: empty range (n = {n}, need n >= 1)")
    if n > MAX_POINTS:
        raise StudyError(f"{where}.n: {n} points exceed the study limit of {MAX_POINTS:,}")
    if n > 1 and a == b:
        raise StudyError(f"{where}.{kind}: empty range [{a}, {b}] with n = {n}")
    if kind == "logrange":
        if a <= 0 or b <= 0:
            raise StudyError(f"{where}.logrange: both ends must be > 0, got [{a}, {b}]")
        return Varied(name, kind, np.geomspace(a, b, n))
    return Varied(name, kind, np.linspace(a, b, n))


def _draw(v: Varied, rng: np.random.Generator, samples: int) -> Varied:
    a, b = v.values
    draws = rng.uniform(a, b, samples) if v.kind == "uniform" else rng.normal(a, b, samples)
    return Varied(v.name, v.kind, draws)


__all__ = ["MAX_POINTS", "SAMPLE_DIM", "Study", "StudyError", "Varied", "load_study", "parse_study"]
