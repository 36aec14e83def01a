"""Changing a few values of a study file while keeping its text (comments, order), e.g.
the grid size of a shipped study at demo or test size. The file is edited through tomlkit,
which round-trips TOML, and the result is validated again, so the stored study text is
always exactly the study that ran."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import tomlkit
from tomlkit.exceptions import TOMLKitError

from eigengait.studies.spec import Study, StudyError, parse_study


def split_key(dotted: str | Sequence[str]) -> list[str]:
    """The segments of a dotted TOML key: ``'vary."state.y".n'`` -> ``["vary", "state.y",
    "n"]`` (quoted segments keep their dots); a sequence of segments is taken as it is."""
    if not isinstance(dotted, str):
        return [str(s) for s in dotted]
    parts, cur, quote = [], "", None
    for ch in dotted:
        if quote:
            if ch == quote:
                quote = None
            else:
                cur += ch
        elif ch in "\"'":
            quote = ch
        elif ch == ".":
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if quote:
        raise StudyError(f"{dotted}: unterminated quote in the key")
    parts.append(cur.strip())
    if any(not p for p in parts):
        raise StudyError(f"{dotted}: empty segment in the key")
    return parts


def with_values(text: str, values: Mapping[str | tuple[str, ...], object]) -> Study:
    """The study ``text`` with ``values`` (dotted keys ``"vary.k.n"``,
    ``'vary."state.y".n'``, ``"analysis.forward_steps"``, or tuples of segments) replaced
    or added in their tables; returns the validated :class:`Study` of the new text."""
    try:
        doc = tomlkit.parse(text)
    except TOMLKitError as err:
        raise StudyError(f"study file: {err}") from err
    for dotted, value in values.items():
        path = split_key(dotted)
        if len(path) < 2:
            raise StudyError(f"{dotted}: give the table too, e.g. 'analysis.{dotted}'")
        node = doc
        for seg in path[:-1]:
            if seg not in node:
                node[seg] = tomlkit.table()
            node = node[seg]
            if not isinstance(node, Mapping):
                raise StudyError(f"{dotted}: {seg!r} is a value, not a table")
        try:
            node[path[-1]] = list(value) if isinstance(value, tuple) else value
        except (TypeError, ValueError, TOMLKitError) as err:
            raise StudyError(f"cannot write {value!r} into a study file at {dotted}") from err
    return parse_study(tomlkit.dumps(doc))


__all__ = ["split_key", "with_values"]
