"""A user's own model wherever a zoo name is accepted: a model *reference* is

* a zoo name (``"slip"``);
* a Python file and the function in it that builds the model, ``"my_robot.py:build"``
  (the function defaults to ``build``: ``"my_robot.py"``); a relative path is taken from
  the current directory (a study's worker processes share it);
* an importable module and its function, ``"package.module:build"`` (or the module alone
  when its builder is called ``build``);
* the name of an entry point in the group ``eigengait.models`` of an installed package
  (``[project.entry-points."eigengait.models"] my_robot = "my_pkg.robot:build"``).

:func:`resolve` returns a module object as the zoo's are: its ``build`` is the builder
and the optional ``OPTIONS``, ``SCENARIOS``, ``DRAWING``, ``CITATION`` and ``REFERENCE`` of
the module it comes from are there too, so every command and study treats it as a zoo
model, with the same validation and messages.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType

from eigengait.errors import ModelError

GROUP = "eigengait.models"


def is_reference(name: str) -> bool:
    """Whether ``name`` names a user's model (a file, ``module:function`` or a dotted
    module) rather than a zoo name."""
    return ":" in name or name.endswith(".py") or "." in name or "/" in name


def installed() -> dict[str, str]:
    """The models that installed packages declare in the entry-point group
    ``eigengait.models``: ``name -> "module:function"``."""
    return {ep.name: ep.value for ep in entry_points(group=GROUP)}


def _split(reference: str) -> tuple[str, str]:
    target, _, func = reference.rpartition(":") if ":" in reference else (reference, "", "")
    if not target:
        raise ModelError(f"model {reference!r}: expected FILE.py:FUNCTION or MODULE:FUNCTION")
    return target, func or "build"


def _load_file(path: Path) -> ModuleType:
    if not path.is_file():
        raise ModelError(f"model file {str(path)!r} not found")
    key = hashlib.sha1(str(path).encode()).hexdigest()[:12]
    name = f"eigengait_user_model_{path.stem}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ModelError(f"model file {str(path)!r} is not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def resolve(reference: str) -> ModuleType:
    """The model module of a user's ``reference`` (see the module docstring), its
    ``build`` the named function. Raises :class:`~eigengait.errors.ModelError` for a
    missing file, module or function (an error while importing the user's code
    propagates, so the caller can report it as a failed import)."""
    if not isinstance(reference, str) or not reference.strip():
        raise ModelError(f"model: expected a zoo name or FILE.py:FUNCTION, got {reference!r}")
    plugins = installed()
    if reference in plugins:
        reference = plugins[reference]
    target, func = _split(reference)
    if target.endswith(".py") or "/" in target:
        source = _load_file(Path(target).expanduser().resolve())
    else:
        try:
            source = importlib.import_module(target)
        except ModuleNotFoundError as err:
            if err.name and target.startswith(err.name):
                raise ModelError(f"model {reference!r}: no module named {err.name!r}") from err
            raise
    builder = getattr(source, func, None)
    if not callable(builder):
        have = sorted(n for n, v in vars(source).items() if callable(v) and not n.startswith("_"))
        raise ModelError(
            f"model {reference!r}: {target!r} has no function {func!r}"
            + (f" (functions: {', '.join(have[:8])})" if have else "")
        )
    module = ModuleType(f"{source.__name__}:{func}", builder.__doc__ or source.__doc__)
    module.__dict__.update({k: v for k, v in vars(source).items() if not k.startswith("__")})
    module.build = builder
    module.REFERENCE_STRING = reference
    return module


__all__ = ["GROUP", "installed", "is_reference", "resolve"]
