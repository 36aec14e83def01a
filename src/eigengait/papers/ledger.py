"""The ledger of the reproductions: one row per reproduced quantity, saying what it is.

Each row (:func:`row`) carries

* ``claim``: the paper's statement, quoted, and ``place``: where it stands (eq., Fig.,
  Table, section);
* ``kind``: what the comparison can show (:data:`KINDS`): ``published-number``,
  ``published-formula`` (a closed form), ``published-statement`` (qualitative),
  ``other-system`` (the paper's number comes from a system we do not model: a Gazebo
  robot, hardware, another model) or ``regression`` (no published value: our own earlier
  result, kept to catch changes);
* ``published``: only what the paper prints (a number, given as the printed string where
  its digits matter, or the printed statement), never a value eigengait computed, one of
  our setpoints or a count we asked for; ``None`` for a regression;
* ``target``: the number ``ours`` is compared with where it is not ``published`` itself
  (a closed form evaluated, a regression's earlier value, the bound of a statement);
* ``ours``, the ``tolerance`` and its ``tolerance_reason``: the paper's printed digits
  (half a unit of the last printed digit, derived from ``published``), its stated spread or
  a documented model difference; a tolerance looser than the printed precision must say
  why;
* ``verdict``: ``reproduced`` | ``differs`` (with ``cause``: the gap and what we know of
  it) | ``not run`` (too long for the demo; ``command`` runs it).

A ``differs`` row is a finding, not an error: the demo goes on and shows it.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from decimal import Decimal, InvalidOperation
from typing import Any

Rows = list[dict]
Figures = list[str]

#: What a row's comparison can show (see the module docstring).
KINDS = (
    "published-number",
    "published-formula",
    "published-statement",
    "other-system",
    "regression",
)
#: A row's outcome.
VERDICTS = ("reproduced", "differs", "not run")
#: The kind of a row not yet classified (kept visible in the ledger, never hidden).
UNCLASSIFIED = "unclassified"
COMPARES = ("abs", "rel", "at_least", "at_most", "check")
DOCS_ORBITS = "eigengait docs/orbits.md (regression: no published number)"
SLIP_SOURCE = "Seyfarth et al., Fast Motions 2006 (spec B1)"
COMPASS_SOURCE = "Wisse et al., Fast Motions 2006 (spec B2)"
SLIP_APEX = {"y": 1.0, "vx": 5.0, "vy": 0.0}  # the apex of the spec: 1 m high at 5 m/s
COMPASS_GUESS = {"theta": 0.1534, "thetad": -0.1561}  # the spec's nominal gait (B2)


def printed_precision(published: Any) -> float | None:
    """Half a unit of the last printed digit of ``published`` (``"4.77"`` -> 0.005,
    ``"0.41"`` -> 0.005, ``"36"`` -> 0.5), or ``None`` when it is not a printed number. A
    float is read by its shortest repr (pass the printed string where trailing zeros
    count: ``"4.70"``)."""
    if isinstance(published, bool) or published is None:
        return None
    if isinstance(published, int):
        return 0.5
    text = repr(published) if isinstance(published, float) else str(published).strip()
    try:
        d = Decimal(text)
    except InvalidOperation:
        return None
    if not d.is_finite():
        return None
    return 0.5 * 10.0 ** d.as_tuple().exponent


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def row(
    quantity: str,
    ours: Any,
    published: Any = None,
    *,
    kind: str = UNCLASSIFIED,
    claim: str = "",
    place: str = "",
    target: float | None = None,
    tolerance: float | None = None,
    tolerance_reason: str = "",
    compare: str = "abs",
    unit: str = "",
    source: str = "",
    note: str = "",
    cause: str = "",
    ok: bool | None = None,
) -> dict:
    """A ledger row (see the module docstring for the fields).

    ``compare``: ``"abs"`` (``|ours - target| <= tolerance``), ``"rel"`` (``|ours - target|
    <= tolerance |target|``), ``"at_least"`` (``ours >= target``), ``"at_most"`` (``ours <=
    target``) or ``"check"`` (a statement; ``ok`` given by the caller). ``target`` defaults
    to the published number. With ``compare="abs"`` and no ``tolerance``, the tolerance is
    the printed precision of ``published``; a tolerance looser than it needs a
    ``tolerance_reason``. A non-finite ``ours`` never holds. The verdict is ``reproduced``
    when the comparison holds, else ``differs`` (say why in ``cause``).

    Raises ``ValueError`` for a row that cannot be honest: an unknown kind or compare; a
    regression with a published value; a published kind without one; a loose tolerance
    without a reason.
    """
    if kind not in (*KINDS, UNCLASSIFIED):
        raise ValueError(f"row {quantity!r}: unknown kind {kind!r}; use one of {KINDS}")
    if compare not in COMPARES:
        raise ValueError(f"row {quantity!r}: unknown compare {compare!r}; use one of {COMPARES}")
    if kind == "regression" and published is not None:
        raise ValueError(
            f"row {quantity!r}: a regression row has no published value (got {published!r});"
            " put our earlier value in target="
        )
    if kind.startswith("published-") and published is None:
        raise ValueError(f"row {quantity!r}: a {kind} row needs the printed value in published=")
    printed = printed_precision(published)
    if target is None:
        target = _number(published)
    if compare == "abs" and tolerance is None and printed is not None:
        tolerance = printed
    if (
        kind not in (UNCLASSIFIED, "regression")
        and compare in ("abs", "rel")
        and printed is not None
        and tolerance is not None
        and (tolerance if compare == "abs" else tolerance * abs(target or 0.0)) > printed * 1.0001
        and not tolerance_reason
    ):
        raise ValueError(
            f"row {quantity!r}: tolerance {tolerance:g} is looser than the printed precision "
            f"{printed:g} of {published!r}; give tolerance_reason="
        )
    if compare == "check":
        if ok is None:
            raise ValueError(f"row {quantity!r}: a 'check' row needs ok=")
        passed = bool(ok)
    else:
        x = _number(ours)
        if target is None:
            raise ValueError(f"row {quantity!r}: nothing to compare with (give target=)")
        if x is None or not math.isfinite(x):
            passed = False
        elif compare == "abs":
            passed = abs(x - target) <= float(tolerance if tolerance is not None else 0.0)
        elif compare == "rel":
            passed = abs(x - target) <= float(tolerance or 0.0) * abs(target)
        elif compare == "at_least":
            passed = x >= target
        else:
            passed = x <= target
        ours = x if x is not None else ours
        if ok is not None:
            passed = passed and bool(ok)
    return {
        "quantity": quantity,
        "kind": kind,
        "claim": claim,
        "place": place,
        "published": published,
        "target": target,
        "ours": ours,
        "tolerance": tolerance,
        "tolerance_reason": tolerance_reason,
        "compare": compare,
        "unit": unit,
        "source": source,
        "note": note,
        "cause": "" if passed else cause,
        "command": "",
        "verdict": "reproduced" if passed else "differs",
        "ok": passed,
    }


def not_run(
    quantity: str,
    published: Any,
    *,
    command: str,
    kind: str,
    claim: str = "",
    place: str = "",
    unit: str = "",
    source: str = "",
    note: str = "",
) -> dict:
    """A row the demo does not compute (too long for it): verdict ``not run`` and the
    ``command`` that runs it at the paper's size."""
    if kind not in KINDS:
        raise ValueError(f"row {quantity!r}: unknown kind {kind!r}; use one of {KINDS}")
    if not command:
        raise ValueError(f"row {quantity!r}: a 'not run' row needs the command that runs it")
    return {
        "quantity": quantity,
        "kind": kind,
        "claim": claim,
        "place": place,
        "published": published,
        "target": _number(published),
        "ours": None,
        "tolerance": None,
        "tolerance_reason": "",
        "compare": "check",
        "unit": unit,
        "source": source,
        "note": note,
        "cause": "",
        "command": command,
        "verdict": "not run",
        "ok": True,
    }


def tally(rows: Iterable[Mapping]) -> dict[str, dict[str, int]]:
    """Counts of ``rows`` by ``kind`` and by ``verdict``."""
    rows = list(rows)
    return {
        "kind": dict(Counter(r.get("kind", UNCLASSIFIED) for r in rows)),
        "verdict": dict(Counter(r.get("verdict", "differs") for r in rows)),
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
    """The tolerance cell: ``± tol`` (``± tol (rel)``), a bound, or ``qualitative``."""
    target = r.get("target", r.get("published"))
    if r.get("verdict") == "not run":
        return ""
    if r["compare"] == "check":
        return "qualitative"
    if r["compare"] == "at_least":
        return f">= {format_value(target)}"
    if r["compare"] == "at_most":
        return f"<= {format_value(target)}"
    if r["tolerance"] is None:
        return ""
    return f"± {r['tolerance']:.3g}" + (" (rel)" if r["compare"] == "rel" else "")


def _ref_row(ref, ours: float, *, quantity: str | None = None, note: str = "") -> dict:
    """A row of a :class:`eigengait.papers.modes_reference.ReferenceValue` (its published value,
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
