"""The analyses a study can run at each point, and the registry other layers extend.

An analysis is a function ``fn(point) -> {metric: number}`` registered under a name with
:func:`register_analysis`, together with the metrics it returns and the settings it
accepts (each with a type, so a study file is checked before anything runs). ``point``
is a :class:`Point`: the built model, the parameter and state values of this point, the
study's settings of the analysis and the ``context`` its ``prepare`` hook built once per
worker process (e.g. a Poincaré map). A point that raises is recorded as failed with the
error as its reason; the study goes on.

Built in: ``simulate`` (one run of :func:`eigengait.sim.simulate`) and ``orbit`` (a fixed
point of a :class:`~eigengait.orbits.PoincareMap` by
:func:`~eigengait.orbits.find_fixed_point` and its Floquet multipliers by
:func:`~eigengait.orbits.floquet_multipliers`, optionally checked by forward mapping).

Other layers register theirs without editing this module: a module
``eigengait.<layer>.study_analyses`` that calls :func:`register_analysis` at import is
found on the first lookup of an unknown name, and so is a third-party module listed
under the entry-point group ``eigengait.analyses``.
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eigengait.errors import unknown_name

#: Setting types: the name used in messages -> the check.
SETTING_TYPES: dict[str, Callable[[Any], bool]] = {
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "bool": lambda v: isinstance(v, bool),
    "strings": lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
    "numbers": lambda v: (
        isinstance(v, dict) and all(SETTING_TYPES["number"](x) for x in v.values())
    ),
    "table": lambda v: isinstance(v, dict),
}


@dataclass(frozen=True)
class Point:
    """One point of a study, as an analysis sees it: ``values`` the varied values,
    ``params`` every model parameter (defaults updated by the fixed and varied ones),
    ``state`` the ``state.*`` values, ``settings`` the ``[analysis]`` table."""

    index: int
    values: dict[str, float]
    params: dict[str, float]
    state: dict[str, float]
    system: Any
    settings: dict[str, Any]
    context: Any = None


@dataclass(frozen=True)
class Analysis:
    """A registered analysis (see :func:`register_analysis`)."""

    name: str
    function: Callable[[Point], Mapping[str, float]]
    metrics: Sequence[str] | Callable[[Any, Mapping, Any], Sequence[str]]
    settings: Mapping[str, str] = field(default_factory=dict)
    prepare: Callable[[Any, Mapping], Any] | None = None
    validate: Callable[[Any, Mapping], None] | None = None
    doc: str = ""

    def context(self, system, settings: Mapping) -> Any:
        return self.prepare(system, settings) if self.prepare else None

    def metric_names(self, system, settings: Mapping, context: Any = None) -> tuple[str, ...]:
        if callable(self.metrics):
            if context is None:
                context = self.context(system, settings)
            return tuple(self.metrics(system, settings, context))
        return tuple(self.metrics)


_REGISTRY: dict[str, Analysis] = {}


def register_analysis(
    name: str,
    function: Callable[[Point], Mapping[str, float]],
    *,
    metrics: Sequence[str] | Callable[[Any, Mapping, Any], Sequence[str]],
    settings: Mapping[str, str] | None = None,
    prepare: Callable[[Any, Mapping], Any] | None = None,
    validate: Callable[[Any, Mapping], None] | None = None,
    doc: str = "",
    replace: bool = False,
) -> Analysis:
    """Register ``function`` as the study analysis ``name``.

    ``metrics``: the names of the numbers it returns, or ``fn(system, settings, context)``
    giving them; ``settings``: the keys a study's ``[analysis]`` table may hold, each with
    a type from :data:`SETTING_TYPES`; ``prepare(system, settings)``: built once per worker
    and passed as ``point.context``; ``validate(system, settings)``: deeper checks that
    raise ``ValueError`` naming the key. Functions must be importable (module level) so
    worker processes can run them.
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"analysis name must be an identifier, got {name!r}")
    if name in _REGISTRY and not replace and _REGISTRY[name].function is not function:
        raise ValueError(f"analysis {name!r} is already registered (pass replace=True)")
    for key, kind in (settings or {}).items():
        if kind not in SETTING_TYPES:
            raise ValueError(f"setting {key!r}: unknown type {kind!r}; use {list(SETTING_TYPES)}")
    entry = Analysis(name, function, metrics, dict(settings or {}), prepare, validate, doc)
    _REGISTRY[name] = entry
    return entry


def ensure_registered(entry: Analysis) -> None:
    """Register ``entry`` in this process if its name is unknown here (worker processes
    receive the analysis with each task)."""
    _REGISTRY.setdefault(entry.name, entry)


def analysis_names() -> tuple[str, ...]:
    _discover()
    return tuple(sorted(_REGISTRY))


def get_analysis(name: str) -> Analysis:
    """The analysis ``name``; unknown names raise :class:`~eigengait.studies.StudyError`."""
    if name not in _REGISTRY:
        _discover()
    if name not in _REGISTRY:
        from eigengait.studies.spec import StudyError

        raise StudyError(f"analysis.kind: {unknown_name('analysis', name, sorted(_REGISTRY))}")
    return _REGISTRY[name]


def _discover() -> None:
    import eigengait

    for info in pkgutil.iter_modules(eigengait.__path__):
        if not info.ispkg or info.name in ("studies", "cli", "report"):
            continue
        name = f"eigengait.{info.name}.study_analyses"
        try:
            if importlib.util.find_spec(name) is not None:
                importlib.import_module(name)
        except ImportError:
            continue
    from importlib.metadata import entry_points

    for ep in entry_points(group="eigengait.analyses"):
        try:
            ep.load()
        except Exception:  # a broken plug-in must not stop the built-in analyses
            continue


def check_settings(entry: Analysis, settings: Mapping, system) -> None:
    """Unknown keys and wrong types in ``[analysis]``, then the analysis' own checks."""
    from eigengait.studies.spec import StudyError

    for key, value in settings.items():
        if key not in entry.settings:
            raise StudyError(
                f"analysis.{key}: {unknown_name('setting', key, sorted(entry.settings))}"
                f" (analysis {entry.name!r})"
            )
        kind = entry.settings[key]
        if not SETTING_TYPES[kind](value):
            raise StudyError(f"analysis.{key}: expected {kind}, got {type(value).__name__}")
    if entry.validate:
        try:
            entry.validate(system, settings)
        except StudyError:
            raise
        except (ValueError, TypeError) as err:
            raise StudyError(f"analysis: {err}") from None


def _names(system, kind: str, key: str, given: Sequence[str], valid: Sequence[str]) -> None:
    for name in given:
        if name not in valid:
            raise ValueError(f"analysis.{key}: {unknown_name(kind, name, valid)}")


# -- simulate ---------------------------------------------------------------------------------
def _simulate_metrics(system, settings, context) -> list[str]:
    return ["t_final", "events", *(f"final_{s}" for s in system.state_names)]


def _simulate_validate(system, settings) -> None:
    _names(system, "state", "init", settings.get("init", {}), system.state_names)
    if "mode" in settings:
        _names(system, "mode", "mode", [settings["mode"]], system.mode_names)
    if ("t_final" in settings) == ("until" in settings):
        raise ValueError("analysis: give exactly one of t_final and until")
    if settings.get("method", "erk") not in ("erk", "rosenbrock", "cvodes", "idas", "rk"):
        raise ValueError(f"analysis.method: unknown method {settings['method']!r}")
    _backend_validate(settings)


def _backend_validate(settings) -> None:
    if settings.get("backend", "casadi") not in ("casadi", "heyoka"):
        raise ValueError(
            f"analysis.backend: unknown backend {settings['backend']!r}; valid: casadi, heyoka"
        )


def simulate_point(point: Point) -> dict[str, float]:
    """One simulation from ``init`` (updated by the point's ``state.*`` values)."""
    from eigengait.sim import SimOptions, simulate

    s = point.settings
    kw = {k: s[k] for k in ("mode", "t_final", "until", "t_max") if k in s}
    traj = simulate(
        point.system,
        {**s.get("init", {}), **point.state},
        params=point.params,
        options=SimOptions(method=s.get("method", "erk"), backend=s.get("backend", "casadi")),
        **kw,
    )
    out = {"t_final": float(traj.t_final), "events": float(len(traj.events))}
    out.update(zip((f"final_{n}" for n in point.system.state_names), traj.final_state, strict=True))
    return {k: float(v) for k, v in out.items()}


# -- orbit ------------------------------------------------------------------------------------
def _orbit_prepare(system, settings):
    from eigengait.orbits import PoincareMap
    from eigengait.sim import SimOptions

    return PoincareMap(
        system,
        settings.get("section", "apex"),
        guess=settings.get("guess"),
        coordinates=settings.get("coordinates"),
        t_max=float(settings.get("t_max", 20.0)),
        compile=bool(settings.get("compile", False)),
        options=SimOptions(backend=settings.get("backend", "casadi")),
    )


def _orbit_metrics(system, settings, pmap) -> list[str]:
    names = ["period", "spectral_radius", "stable", "residual", "iterations"]
    names += [f"z_{c}" for c in pmap.coordinates]
    return [*names, "attracts"] if settings.get("forward_steps", 0) > 0 else names


def _orbit_validate(system, settings) -> None:
    _names(system, "state", "guess", settings.get("guess", {}), system.state_names)
    _names(system, "state", "coordinates", settings.get("coordinates", []), system.state_names)
    at = settings.get("fix_output_at", {})
    for out, state in at.items():
        if not SETTING_TYPES["numbers"](state):
            raise ValueError(f"analysis.fix_output_at.{out}: expected a table of state values")
        _names(system, "state", f"fix_output_at.{out}", state, system.state_names)
    _backend_validate(settings)
    if settings.get("forward_steps", 0) < 0:
        raise ValueError("analysis.forward_steps: must be >= 0")
    _orbit_prepare(system, settings)  # raises on an unknown section or a bad guess


def _fix_targets(point: Point, pmap) -> dict[str, float]:
    fix = dict(point.settings.get("fix", {}))
    system = point.system
    p = system.parameter_vector(point.params)
    for out, state in point.settings.get("fix_output_at", {}).items():
        fn = system.output_function(out, pmap.mode)
        fix[out] = float(fn(0.0, system.state_vector(state), p, system.input_vector()))
    return fix


def orbit_point(point: Point) -> dict[str, float]:
    """A fixed point of the return map and its Floquet multipliers (spec M2); with
    ``forward_steps`` a start perturbed by ``perturbation`` (relative) along the leading
    non-trivial eigenvector is mapped that many times, and ``attracts`` says whether its
    distance to the fixed point shrank."""
    from eigengait.orbits import NewtonOptions, find_fixed_point, floquet_multipliers

    pmap, s = point.context, point.settings
    opts = NewtonOptions(tol=float(s.get("tol", 1e-10)), max_iter=int(s.get("max_iter", 30)))
    guess = {**s.get("guess", {}), **point.state} or None
    fp = find_fixed_point(
        pmap, guess, params=point.params, fix=_fix_targets(point, pmap), options=opts
    )
    fl = floquet_multipliers(pmap, fp, params=point.params, margin=float(s.get("margin", 1e-6)))
    out = {
        "period": fp.period,
        "spectral_radius": fl.spectral_radius,
        "stable": float(fl.stable),
        "residual": fp.residual,
        "iterations": float(fp.iterations),
        **{f"z_{c}": v for c, v in zip(pmap.coordinates, fp.z, strict=True)},
    }
    steps = int(s.get("forward_steps", 0))
    if steps > 0:
        out["attracts"] = float(_attracts(pmap, fp, fl, point.params, steps, s))
    return {k: float(v) for k, v in out.items()}


def _attracts(pmap, fp, fl, params, steps: int, settings) -> bool:
    if fl.nontrivial.size == 0:
        return True
    lead = fl.nontrivial[np.argmax(np.abs(fl.nontrivial))]
    w, V = np.linalg.eig(fp.jacobian)
    d = np.real(V[:, np.argmin(np.abs(w - lead))])
    scale = np.where(np.abs(fp.z) > 1e-6, np.abs(fp.z), 1.0)
    d = float(settings.get("perturbation", 1e-4)) * d / max(np.linalg.norm(d / scale), 1e-300)
    z = fp.z + d
    for _ in range(steps):
        ret = pmap.evaluate(z, params, throw=False)
        if not ret.reached:
            return False
        z = ret.z
    return bool(np.linalg.norm(z - fp.z) < np.linalg.norm(d))


register_analysis(
    "simulate",
    simulate_point,
    metrics=_simulate_metrics,
    settings={
        "init": "numbers",
        "mode": "string",
        "t_final": "number",
        "until": "string",
        "t_max": "number",
        "method": "string",
        "backend": "string",
    },
    validate=_simulate_validate,
    doc="one simulation: final time, event count and final state",
)
register_analysis(
    "orbit",
    orbit_point,
    metrics=_orbit_metrics,
    settings={
        "section": "string",
        "guess": "numbers",
        "coordinates": "strings",
        "fix": "numbers",
        "fix_output_at": "table",
        "tol": "number",
        "max_iter": "integer",
        "t_max": "number",
        "margin": "number",
        "forward_steps": "integer",
        "perturbation": "number",
        "compile": "bool",
        "backend": "string",
    },
    prepare=_orbit_prepare,
    validate=_orbit_validate,
    doc="fixed point of a Poincaré map, Floquet multipliers, optional forward check",
)

__all__ = [
    "SETTING_TYPES",
    "Analysis",
    "Point",
    "analysis_names",
    "get_analysis",
    "register_analysis",
]
