"""Conversion of results to strict JSON (shared by result objects and the CLI)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def jsonable(obj: Any) -> Any:
    """Convert numpy values, tuples and sets, complex numbers (to ``[re, im]``, the
    convention of every multiplier list) and non-finite floats (to ``None``), so that
    ``json.dumps(..., allow_nan=False)`` accepts the result."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, complex):
        return [jsonable(obj.real), jsonable(obj.imag)]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    return str(obj)


def compact_repr(obj: Any, *, limit: int = 6) -> str:
    """A short repr of a result dataclass: small arrays and sequences in full, larger ones
    by shape (``array(25, 25)``), long strings cut; for a quick look in a session, not a
    serialisation (use ``save``)."""
    import dataclasses

    def short(v: Any) -> str:
        if isinstance(v, np.ndarray):
            if v.size <= limit:
                return np.array2string(v, precision=6, separator=", ")
            return f"array({', '.join(map(str, v.shape))})"
        if isinstance(v, list | tuple) and len(v) > limit:
            return f"<{len(v)} items>"
        if isinstance(v, float):
            return f"{v:.6g}"
        if isinstance(v, str) and len(v) > 60:
            return repr(v[:57] + "...")
        if isinstance(v, dict) and len(v) > limit:
            return f"<dict of {len(v)}>"
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return f"{type(v).__name__}(...)"
        return repr(v)

    fields = [f for f in dataclasses.fields(obj) if f.repr]
    inner = ", ".join(f"{f.name}={short(getattr(obj, f.name))}" for f in fields)
    return f"{type(obj).__name__}({inner})"
