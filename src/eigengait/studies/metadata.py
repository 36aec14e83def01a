"""CF-style metadata of a study's dataset: ``units`` and ``long_name`` of every coordinate
and metric, named as the model names them (its parameters, states and their declared
units), and a ``role`` that tells the physics (``"result"``) from the solver's diagnostics
(``"diagnostic"``: Newton residuals and iteration counts), so that reports label axes and
colour bars with words and units and draw the diagnostics apart."""

from __future__ import annotations

from collections.abc import Mapping

#: The metrics of the shipped analyses: (long name, unit or a key of the model, role).
_ORBIT = {
    "period": ("period of the gait", "s", "result"),
    "spectral_radius": ("spectral radius of the Floquet multipliers", "1", "result"),
    "stable": ("stable (1) or not (0)", "1", "result"),
    "attracts": ("forward simulation returns to the gait (1) or not (0)", "1", "result"),
    "residual": ("Newton residual of the fixed point", "1", "diagnostic"),
    "iterations": ("Newton iterations", "1", "diagnostic"),
}
_SIMULATE = {
    "t_final": ("final time", "s", "result"),
    "events": ("number of events", "1", "result"),
}


def _units(system) -> dict[str, str]:
    out = {p.name: p.unit for p in system.parameters}
    out.update(zip(system.state_names, system.state_units or (), strict=False))
    return out


def describe(study, system) -> dict[str, dict[str, str]]:
    """``name -> {"long_name", "units", "role"}`` for every coordinate and metric of
    ``study`` (a :class:`~eigengait.studies.spec.Study`) on its built ``system``; an
    unknown metric (a registered analysis') gets its own name and no unit."""
    units = _units(system)
    params = {p.name: p for p in system.parameters}
    out: dict[str, dict[str, str]] = {}
    for v in study.varied:
        name = v.name
        if name.startswith("state."):
            state = name.removeprefix("state.")
            out[name] = {"long_name": f"initial {state}", "units": units.get(state, "")}
        elif name in params:
            doc = params[name].doc or name
            out[name] = {"long_name": f"{doc} ({name})", "units": params[name].unit}
        else:
            out[name] = {"long_name": name, "units": ""}
    known = {**_ORBIT, **_SIMULATE}
    for m in study.metrics:
        if m in known:
            long_name, unit, role = known[m]
        elif m.startswith("z_"):
            state = m.removeprefix("z_")
            long_name, unit, role = f"fixed point: {state}", units.get(state, ""), "result"
        elif m.startswith("final_"):
            state = m.removeprefix("final_")
            long_name, unit, role = f"final {state}", units.get(state, ""), "result"
        else:
            long_name, unit, role = m, "", "result"
        out[m] = {"long_name": long_name, "units": unit, "role": role}
    return out


def annotate(dataset, meta: Mapping[str, Mapping[str, str]]):
    """``dataset`` with the attributes of ``meta`` set on its variables and coordinates
    (in place; returned for chaining)."""
    for name, attrs in meta.items():
        if name in dataset.variables:
            dataset[name].attrs.update({k: v for k, v in attrs.items() if v is not None})
    return dataset


def label(da) -> str:
    """An axis or colour-bar label of a data array: its long name and unit."""
    name = da.attrs.get("long_name") or da.name
    unit = da.attrs.get("units", "")
    return f"{name} [{unit}]" if unit and unit != "1" else str(name)


__all__ = ["annotate", "describe", "label"]
