"""Shared pieces of the command line: argument parsing of ``name=value`` lists, zoo
model loading with clear errors, JSON conversion and the error types every command
uses."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import ModuleType

from eigengait.errors import ModelError, ModelLoadError, unknown_name  # noqa: F401 - shared
from eigengait.robots.loading import (  # noqa: F401 - shared by the commands
    build_model,
    load_module,
    resolve_options,
)

PROG = "eigengait"


class UsageError(ModelError):
    """A malformed command line (reported like any bad input, exit code 2)."""


# -- parsing helpers ----------------------------------------------------------------------
def parse_assignments(texts: Sequence[str] | None, flag: str) -> dict[str, float]:
    """``["a=1,b=2", "c=3"]`` -> ``{"a": 1.0, "b": 2.0, "c": 3.0}``; values must be finite
    numbers and names may appear once."""
    out: dict[str, float] = {}
    for text in texts or ():
        for item in text.split(","):
            item = item.strip()
            if not item:
                continue
            key, sep, value = item.partition("=")
            key, value = key.strip(), value.strip()
            if not sep or not key or not value:
                raise UsageError(f"{flag}: expected name=value, got {item!r}")
            if key in out:
                raise UsageError(f"{flag}: {key!r} is given twice")
            try:
                num = float(value)
            except ValueError:
                raise UsageError(
                    f"{flag}: value of {key!r} must be a number, got {value!r}"
                ) from None
            if not math.isfinite(num):
                raise UsageError(f"{flag}: value of {key!r} must be a finite number, got {value!r}")
            out[key] = num
    return out


def parse_options(texts: Sequence[str] | None) -> dict[str, str]:
    """``["ground=rigid", "a=b,c=d"]`` -> ``{"ground": "rigid", "a": "b", "c": "d"}``."""
    out: dict[str, str] = {}
    for text in texts or ():
        for item in text.split(","):
            item = item.strip()
            if not item:
                continue
            key, sep, value = item.partition("=")
            if not sep or not key.strip() or not value.strip():
                raise UsageError(f"--option: expected key=value, got {item!r}")
            if key.strip() in out:
                raise UsageError(f"--option: {key.strip()!r} is given twice")
            out[key.strip()] = value.strip()
    return out


def check_names(kind: str, flag: str, given: Mapping[str, float], valid: Sequence[str]) -> None:
    """Raise a :class:`ModelError` naming the flag for a name that is not in ``valid``."""
    for key in given:
        if key not in valid:
            raise ModelError(f"{flag}: {unknown_name(kind, key, valid)}")


# -- zoo access -----------------------------------------------------------------------------
def add_model_arguments(p, *, option_help: str = "build option of the model (repeatable)") -> None:
    """The arguments every per-model command shares: the zoo name, ``--json``,
    ``--option KEY=VALUE`` and ``--set P=V,...``."""
    p.add_argument("name", help="zoo model name (see 'eigengait models')")
    p.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout instead of text"
    )
    p.add_argument("--option", action="append", metavar="KEY=VALUE", help=option_help)
    p.add_argument("--set", action="append", metavar="P=V,...", help="parameter values")


_NAMES = {"parameter": "parameter_names", "state": "state_names", "input": "input_names"}


def build_model_with_values(
    name: str, option_texts: Sequence[str] | None, **groups: tuple[str, str, Sequence[str] | None]
):
    """Build the zoo model ``name`` and parse and check the ``name=value`` lists of the
    command line against it. Each group is ``key=(kind, flag, texts)`` with ``kind`` one of
    ``parameter``, ``state``, ``input``; returns ``(system, module, options, values)`` with
    ``values[key]`` the checked mapping of that group."""
    parsed = {key: parse_assignments(texts, flag) for key, (_, flag, texts) in groups.items()}
    system, module, opts = build_model(name, parse_options(option_texts))
    for key, (kind, flag, _) in groups.items():
        check_names(kind, flag, parsed[key], getattr(system, _NAMES[kind]))
    return system, module, opts, parsed


def summary_line(module: ModuleType) -> str:
    """The first paragraph of a module docstring, on one line."""
    doc = (module.__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())


# -- commands -------------------------------------------------------------------------------
