"""Progress bars of long computations (tqdm, on stderr).

Every long analysis takes ``progress: bool | None = None``: ``True`` shows a bar, ``False``
none, ``None`` (the default) one only when stderr is a terminal and the environment
variable ``EIGENGAIT_PROGRESS`` is not ``0``; the command line's ``--no-progress`` passes
``False``. A bar never goes to stdout, so ``--json`` output stays one JSON object.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from tqdm import tqdm


def enabled(progress: bool | None) -> bool:
    """Whether a bar is shown for ``progress`` (see the module docstring)."""
    if progress is not None:
        return bool(progress)
    if os.environ.get("EIGENGAIT_PROGRESS", "1") == "0":
        return False
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def bar(
    progress: bool | None, *, total: int | None = None, desc: str, unit: str = "it", **kwargs: Any
) -> tqdm:
    """A tqdm bar on stderr, disabled unless :func:`enabled`; close it (or use ``with``)."""
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        disable=not enabled(progress),
        file=sys.stderr,
        leave=False,
        dynamic_ncols=True,
        **kwargs,
    )


def notice(message: str, progress: bool | None = None) -> None:
    """A one-line notice on stderr (e.g. "compiling ... (cached afterwards)"), shown when
    progress is (see :func:`enabled`)."""
    if enabled(progress):
        print(f"eigengait: {message}", file=sys.stderr, flush=True)


__all__ = ["bar", "enabled", "notice"]
