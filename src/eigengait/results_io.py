"""Saving and loading result objects (the frozen dataclasses the analyses return), so that
every result that saves has a load.

* ``.json``: the whole object as strict JSON, for small results: arrays as ``{"__array__":
  ..., "dtype", "shape"}`` (complex ones as real and imaginary parts), non-finite floats
  and tuples tagged, nested result objects by their class; a summary at the top level
  (the object's ``summary()`` or ``as_dict()`` when it has one) for a person or another
  program to read.
* ``.zarr`` (a directory) or ``.nc`` (netCDF 3 through scipy): an xarray dataset, every
  array field a variable (complex arrays as ``name__re`` / ``name__im``), the other fields
  as JSON in the attribute ``eigengait``.
* ``.npz``: numpy's archive of the array fields, with the other fields as JSON.

:func:`load_result` rebuilds the object. Only eigengait's own classes are rebuilt, by
name: a file cannot make the loader import or run anything else.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "eigengait-result/1"
SUFFIXES = (".json", ".zarr", ".nc", ".npz")


class ResultFileError(ValueError):
    """A result file that cannot be read back (wrong format, unknown class, damaged)."""


def _class_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _class(name: str) -> type:
    module, _, qual = name.partition(":")
    if not (module == "eigengait" or module.startswith("eigengait.")) or not qual:
        raise ResultFileError(f"result file names the class {name!r}, not one of eigengait's")
    obj: Any = importlib.import_module(module)
    for part in qual.split("."):
        obj = getattr(obj, part, None)
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise ResultFileError(f"result file names {name!r}, which is not a result class")
    return obj


def encode(value: Any) -> Any:
    """``value`` as JSON-able data with tags that :func:`decode` reverses."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            "__result__": _class_name(type(value)),
            "fields": {
                f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init
            },
        }
    if isinstance(value, np.ndarray):
        if np.iscomplexobj(value):
            return {
                "__array__": [encode(value.real.tolist()), encode(value.imag.tolist())],
                "dtype": str(value.dtype),
                "shape": list(value.shape),
                "complex": True,
            }
        if value.dtype.kind in "OUS":
            return {
                "__array__": [encode(v) for v in value.ravel().tolist()],
                "dtype": "object",
                "shape": list(value.shape),
            }
        return {
            "__array__": encode(value.tolist()),
            "dtype": str(value.dtype),
            "shape": list(value.shape),
        }
    if isinstance(value, np.generic):
        return encode(value.item())
    if isinstance(value, complex):
        return {"__complex__": [encode(value.real), encode(value.imag)]}
    if isinstance(value, float):
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        return {str(k): encode(v) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | str):
        return value
    raise TypeError(f"cannot save a {type(value).__name__} in a result file")


def decode(data: Any) -> Any:
    """The value :func:`encode` wrote."""
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "__result__" in data:
        cls = _class(data["__result__"])
        fields = {k: decode(v) for k, v in data["fields"].items()}
        return cls(**fields)
    if "__array__" in data:
        shape = tuple(data["shape"])
        if data.get("complex"):
            re_, im = (np.asarray(decode(p), dtype=float) for p in data["__array__"])
            return (re_ + 1j * im).reshape(shape)
        if data["dtype"] == "object":
            return np.array([decode(v) for v in data["__array__"]], dtype=object).reshape(shape)
        raw = decode(data["__array__"])
        return (
            np.asarray(raw, dtype=float if data["dtype"].startswith("float") else None)
            .astype(data["dtype"])
            .reshape(shape)
        )
    if "__complex__" in data:
        re_, im = (decode(p) for p in data["__complex__"])
        return complex(re_, im)
    if "__float__" in data:
        return float(data["__float__"])
    if "__tuple__" in data:
        return tuple(decode(v) for v in data["__tuple__"])
    return {k: decode(v) for k, v in data.items()}


def _floats(obj: Any) -> Any:
    """Lists of numbers with None for non-finite floats (arrays written as lists)."""
    if isinstance(obj, list):
        return [_floats(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _summary(obj: Any) -> Any:
    for name in ("summary", "as_dict"):
        fn = getattr(obj, name, None)
        if callable(fn):
            from eigengait.serialize import jsonable

            try:
                return jsonable(fn())
            except Exception:  # a summary is a courtesy; the fields are the data
                return None
    return None


def _split(obj: Any, exclude: tuple[str, ...]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    arrays, rest = {}, {}
    for f in dataclasses.fields(obj):
        if not f.init or f.name in exclude:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray) and v.dtype.kind in "biufc":
            arrays[f.name] = v
        else:
            rest[f.name] = encode(v)
    return arrays, rest


def save_result(obj: Any, path: str | Path, *, exclude: tuple[str, ...] = ()) -> Path:
    """Write the result object ``obj`` to ``path`` (the format by its suffix, one of
    :data:`SUFFIXES`); ``exclude``: fields not written (rebuilt as ``None`` or given to
    :func:`load_result`), e.g. a trajectory's model. Returns the path."""
    if not (dataclasses.is_dataclass(obj) and not isinstance(obj, type)):
        raise TypeError(f"save_result: expected a result object, got {type(obj).__name__}")
    path = Path(path)
    if path.suffix not in SUFFIXES:
        raise ValueError(
            f"save: unknown format {path.suffix or path.name!r}; use one of {', '.join(SUFFIXES)}"
        )
    if not path.parent.is_dir():
        raise ValueError(f"save: the directory {str(path.parent)!r} does not exist")
    arrays, rest = _split(obj, exclude)
    meta = {
        "format": FORMAT,
        "class": _class_name(type(obj)),
        "fields": rest,
        "excluded": list(exclude),
    }
    if path.suffix == ".json":
        meta["fields"] = {**rest, **{k: encode(v) for k, v in arrays.items()}}
        meta["summary"] = _summary(obj)
        path.write_text(json.dumps(meta, allow_nan=False))
        return path
    if path.suffix == ".npz":
        np.savez_compressed(path, __eigengait__=np.array(json.dumps(meta)), **arrays)
        return path
    import xarray as xr

    variables = {}
    for name, a in arrays.items():
        dims = [f"{name}_{i}" for i in range(a.ndim)]
        if np.iscomplexobj(a):
            variables[f"{name}__re"] = (dims, a.real)
            variables[f"{name}__im"] = (dims, a.imag)
        else:
            variables[name] = (dims, a.astype(np.int8) if a.dtype == bool else a)
            meta.setdefault("bool", []).extend([name] if a.dtype == bool else [])
    ds = xr.Dataset(variables, attrs={"eigengait": json.dumps(meta)})
    if path.suffix == ".zarr":
        ds.to_zarr(path, mode="w", consolidated=False)
    else:
        ds.to_netcdf(path, engine="scipy")
    return path


def load_result(path: str | Path, *, expected: type | None = None, **given: Any) -> Any:
    """The result object saved at ``path`` by :func:`save_result`; ``expected``: the class
    it must be (else :class:`ResultFileError` naming both); ``given``: values of excluded
    fields (e.g. ``system=`` of a trajectory)."""
    path = Path(path)
    if not path.exists():
        raise ResultFileError(f"load: {str(path)!r} does not exist")
    try:
        if path.suffix == ".json":
            meta = json.loads(path.read_text())
            arrays: dict[str, np.ndarray] = {}
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["__eigengait__"]))
                arrays = {k: data[k] for k in data.files if k != "__eigengait__"}
        elif path.suffix in (".zarr", ".nc"):
            import xarray as xr

            ds = (
                xr.open_zarr(path, consolidated=False)
                if path.suffix == ".zarr"
                else xr.open_dataset(path, engine="scipy")
            )
            with ds:
                meta = json.loads(ds.attrs["eigengait"])
                arrays = {}
                for name in ds.data_vars:
                    if name.endswith("__im"):
                        continue
                    if name.endswith("__re"):
                        base = name.removesuffix("__re")
                        arrays[base] = ds[name].values + 1j * ds[f"{base}__im"].values
                    else:
                        arrays[name] = ds[name].values
                for name in meta.get("bool", []):
                    arrays[name] = arrays[name].astype(bool)
        else:
            raise ResultFileError(f"load: unknown format {path.suffix!r}")
    except (OSError, KeyError, json.JSONDecodeError) as err:
        raise ResultFileError(f"load: {str(path)!r} is not a readable result file ({err})") from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ResultFileError(f"load: {str(path)!r} is not an eigengait result file")
    cls = _class(meta["class"])
    if expected is not None and not issubclass(cls, expected):
        raise ResultFileError(
            f"load: {str(path)!r} holds a {cls.__name__}, not a {expected.__name__}"
        )
    fields = {k: decode(v) for k, v in meta["fields"].items()}
    fields.update(arrays)
    for name in meta.get("excluded", []):
        fields.setdefault(name, given.get(name))
    return cls(**fields)


__all__ = ["SUFFIXES", "ResultFileError", "decode", "encode", "load_result", "save_result"]
