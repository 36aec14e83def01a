"""Loading a model by name with errors that name the problem: the zoo module
(:func:`load_module`), its build options given as strings (:func:`resolve_options`, checked
against the module's ``OPTIONS``) and the built system (:func:`build_model`). The command
line, the studies and the demo share these."""

from __future__ import annotations

from collections.abc import Mapping
from types import ModuleType

from eigengait import robots
from eigengait.errors import ModelError, ModelLoadError, unknown_name


def load_module(name: str):
    """The zoo module of ``name``, as :func:`module`, with a failing import reported as
    :class:`~eigengait.errors.ModelLoadError` naming the model (an unknown name raises
    :class:`~eigengait.errors.ModelError` with the close matches)."""
    from eigengait.robots.references import installed, is_reference

    if not isinstance(name, str):
        raise unknown_name("model", name, robots._REGISTRY)  # names the type
    if name not in robots._REGISTRY and not is_reference(name) and name not in installed():
        raise unknown_name("model", name, [*robots._REGISTRY, *installed()])
    try:
        return robots.module(name)
    except ModelError:
        raise
    except Exception as err:
        raise ModelLoadError(
            f"model {name!r} could not be imported: {type(err).__name__}: {err}"
        ) from err


def resolve_options(name: str, module: ModuleType, given: Mapping[str, str]) -> dict:
    """Match ``--option`` strings against the module's ``OPTIONS`` (allowed values)."""
    allowed = getattr(module, "OPTIONS", {}) or {}
    out = {}
    for key, text in given.items():
        if not allowed:
            raise ModelError(f"--option: model {name!r} has no build options (got {key!r})")
        if key not in allowed:
            raise ModelError(f"--option: {unknown_name('option', key, allowed)} (model {name!r})")
        choices = allowed[key]
        if isinstance(choices, list | tuple | set | frozenset):
            match = [c for c in choices if str(c).lower() == text.lower()]
            if not match:
                raise ModelError(
                    f"--option: {key}={text!r} is not allowed for model {name!r}; "
                    f"choices: {', '.join(map(str, choices))}"
                )
            out[key] = match[0]
        else:
            out[key] = text
    return out


def build_model(name: str, options: Mapping[str, str] | None = None):
    """Import and build the zoo model ``name`` with ``--option`` strings; returns
    ``(system, module, resolved_options)``."""
    module = load_module(name)
    opts = resolve_options(name, module, options or {})
    try:
        system = module.build(**opts)
    except ModelError:
        raise
    except Exception as err:
        raise ModelLoadError(
            f"model {name!r} failed to build with options {opts}: {type(err).__name__}: {err}"
        ) from err
    return system, module, opts
