"""Table rows of the demo's paper reproductions: one row per reproduced quantity with our
value, the published value, the tolerance, the source and whether it holds."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

Rows = list[dict]
Figures = list[str]

DOCS_ORBITS = "eigengait docs/orbits.md (regression: no published number)"
SLIP_SOURCE = "Seyfarth et al., Fast Motions 2006 (spec B1)"
COMPASS_SOURCE = "Wisse et al., Fast Motions 2006 (spec B2)"
SLIP_APEX = {"y": 1.0, "vx": 5.0, "vy": 0.0}  # the apex of the spec: 1 m high at 5 m/s
COMPASS_GUESS = {"theta": 0.1534, "thetad": -0.1561}  # the spec's nominal gait (B2)


def row(
    quantity: str,
    ours: Any,
    published: Any,
    *,
    tolerance: float | None = None,
    compare: str = "abs",
    unit: str = "",
    source: str = "",
    note: str = "",
    ok: bool | None = None,
) -> dict:
    """A table row. ``compare``: ``"abs"`` (``|ours - published| <= tolerance``),
    ``"at_least"`` (``ours >= published``), ``"at_most"`` (``ours <= published``) or
    ``"check"`` (a qualitative published statement; ``ok`` given by the caller). A
    non-finite ``ours`` never passes."""
    if compare == "check":
        if ok is None:
            raise ValueError("a 'check' row needs ok=")
        passed = bool(ok)
    else:
        x = float(ours)
        p = float(published)
        if not math.isfinite(x):
            passed = False
        elif compare == "abs":
            passed = abs(x - p) <= float(tolerance if tolerance is not None else 0.0)
        elif compare == "at_least":
            passed = x >= p
        elif compare == "at_most":
            passed = x <= p
        else:
            raise ValueError(f"unknown compare {compare!r}")
        ours, published = x, p
    return {
        "quantity": quantity,
        "ours": ours,
        "published": published,
        "tolerance": tolerance,
        "compare": compare,
        "unit": unit,
        "source": source,
        "note": note,
        "ok": passed,
    }


def format_value(value: Any) -> str:
    """A table cell: floats to 6 significant digits (tiny ones in e-notation)."""
    if value is None:
        return ""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if not math.isfinite(value):
        return str(value)
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e6):
        return f"{value:.3e}"
    return f"{value:.6g}"


def format_tolerance(r: Mapping) -> str:
    if r["compare"] == "check":
        return "qualitative"
    if r["compare"] == "at_least":
        return f">= {format_value(r['published'])}"
    if r["compare"] == "at_most":
        return f"<= {format_value(r['published'])}"
    return f"± {r['tolerance']:.3g}"


def _ref_row(ref, ours: float, *, quantity: str | None = None, note: str = "") -> dict:
    """A row of a :class:`eigengait.modes.reference.ReferenceValue` (its published value,
    tolerance, comparison and source)."""
    compare = "at_least" if ref.compare == "at_least" else "abs"
    return row(
        quantity or ref.name,
        ours,
        ref.published,
        tolerance=ref.tolerance,
        compare=compare,
        unit=ref.unit,
        source=ref.source,
        note=note,
    )


def _model_ref_row(module, key: str, ours: float, quantity: str, note: str = "") -> dict:
    """A row of a zoo module's ``REFERENCE[key]`` (value, unit, tolerance, source)."""
    ref = module.REFERENCE[key]
    return row(
        quantity,
        ours,
        ref["value"],
        tolerance=ref["tolerance"],
        unit=ref.get("unit", ""),
        source=f"{ref.get('source', '')}; {module.__name__.rsplit('.', 1)[-1]}.REFERENCE",
        note=note,
    )


# -- modes layer -----------------------------------------------------------------------------
