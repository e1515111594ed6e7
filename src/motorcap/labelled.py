"""Labelled arrays: the value a map or a sweep returns, and its netCDF file.

A :class:`Labelled` is a few named arrays over named dimensions, with coordinates and
attributes: what an ``xarray.Dataset`` holds, without importing xarray (0.5 s with dask) on
the command line's path.  :meth:`Labelled.to_xarray` gives the Dataset for analysis;
:func:`write_netcdf` writes the netCDF-3 file (64-bit offsets, big-endian, the format xarray's
``scipy`` engine reads and writes) atomically.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from motorcap._io import atomic_write_bytes

_TYPES = {np.dtype("int8"): (1, ">i1"), np.dtype("int16"): (3, ">i2"), np.dtype("int32"): (4, ">i4"),
          np.dtype("float32"): (5, ">f4"), np.dtype("float64"): (6, ">f8")}
_CHAR, _DIMENSION, _VARIABLE, _ATTRIBUTE = 2, 10, 11, 12


def _frozen(a: Any) -> np.ndarray:
    """A read-only copy in a netCDF-3 type: flags as int8, indices as int32 (when they fit)."""
    out: np.ndarray = np.array(a)
    if out.dtype == bool:
        out = out.astype(np.int8)
    elif out.dtype.kind in "iu" and out.dtype not in _TYPES:
        if out.size and (out.min() < np.iinfo(np.int32).min or out.max() > np.iinfo(np.int32).max):
            raise ValueError("integers beyond int32 have no netCDF-3 type")
        out = out.astype(np.int32)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Labelled:
    """Arrays over named dimensions: ``coords`` (dimension name -> (length,) values),
    ``variables`` (name -> (dimension names, array)), ``attrs`` (str -> str or number).
    Dimensions without coordinates (``joint``) take their length from the variables."""

    coords: Mapping[str, np.ndarray]
    variables: Mapping[str, tuple[tuple[str, ...], np.ndarray]]
    attrs: Mapping[str, Any] = field(default_factory=dict)
    var_attrs: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)  # per variable or coordinate

    def __post_init__(self) -> None:
        object.__setattr__(self, "coords", MappingProxyType({k: _frozen(v) for k, v in self.coords.items()}))
        object.__setattr__(self, "variables", MappingProxyType(
            {k: (tuple(d), _frozen(v)) for k, (d, v) in self.variables.items()}))
        object.__setattr__(self, "attrs", MappingProxyType(dict(self.attrs)))
        object.__setattr__(self, "var_attrs", MappingProxyType({k: dict(v) for k, v in self.var_attrs.items()}))
        for name, (dims, v) in self.variables.items():
            if len(dims) != v.ndim:
                raise ValueError(f"{name}: {len(dims)} dimension names for a {v.ndim}-d array")

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as plain dictionaries (a read-only mapping does not pickle), rebuilt frozen."""
        return (Labelled, (dict(self.coords), dict(self.variables), dict(self.attrs),
                           {k: dict(v) for k, v in self.var_attrs.items()}))

    def __getitem__(self, name: str) -> np.ndarray:
        """A variable's or a coordinate's values (read-only)."""
        return self.coords[name] if name in self.coords else self.variables[name][1]

    @property
    def dims(self) -> dict[str, int]:
        """Every dimension and its length, in order of first use."""
        out = {k: v.shape[0] for k, v in self.coords.items()}
        for dims, v in self.variables.values():
            for d, n in zip(dims, v.shape, strict=True):
                if out.setdefault(d, n) != n:
                    raise ValueError(f"dimension {d} is {out[d]} long in one variable and {n} in another")
        return out

    def to_xarray(self) -> Any:
        """The same data as an ``xarray.Dataset``."""
        import xarray as xr

        ds = xr.Dataset({k: (d, v) for k, (d, v) in self.variables.items()}, coords=dict(self.coords))
        ds.attrs.update(self.attrs)
        for k, at in self.var_attrs.items():
            ds[k].attrs.update(at)
        return ds


def _name(s: str) -> bytes:
    b = s.encode()
    return struct.pack(">i", len(b)) + b + b"\0" * (-len(b) % 4)


def _attributes(attrs: Mapping[str, Any]) -> bytes:
    if not attrs:
        return struct.pack(">ii", 0, 0)
    out = [struct.pack(">ii", _ATTRIBUTE, len(attrs))]
    for k, v in attrs.items():
        if isinstance(v, str):
            b = v.encode()
            out.append(_name(k) + struct.pack(">ii", _CHAR, len(b)) + b + b"\0" * (-len(b) % 4))
        else:
            a = np.atleast_1d(np.asarray(v, dtype=np.float64))
            out.append(_name(k) + struct.pack(">ii", 6, a.size) + a.astype(">f8").tobytes())
    return b"".join(out)


def netcdf_bytes(data: Labelled) -> bytes:
    """``data`` as a netCDF-3 file with 64-bit offsets (CDF-2), big-endian."""
    dims = data.dims
    dim_id = {d: i for i, d in enumerate(dims)}
    entries: list[tuple[str, tuple[str, ...], np.ndarray, Mapping[str, Any]]] = [
        (k, (k,), v, data.var_attrs.get(k, {})) for k, v in data.coords.items()]
    entries += [(k, d, v, data.var_attrs.get(k, {})) for k, (d, v) in data.variables.items()]
    for k, _, v, _ in entries:
        if v.dtype not in _TYPES:
            raise TypeError(f"{k}: netCDF-3 has no {v.dtype} type")
    header = [b"CDF\x02", struct.pack(">i", 0)]
    header.append(struct.pack(">ii", _DIMENSION, len(dims)) + b"".join(_name(d) + struct.pack(">i", n)
                                                                        for d, n in dims.items()))
    header.append(_attributes(data.attrs))
    sizes = [v.size * v.dtype.itemsize + (-(v.size * v.dtype.itemsize) % 4) for _, _, v, _ in entries]

    def var_list(begin: int) -> bytes:
        out = [struct.pack(">ii", _VARIABLE, len(entries))]
        for (k, d, v, at), size in zip(entries, sizes, strict=True):
            out.append(_name(k) + struct.pack(">i", len(d)) + b"".join(struct.pack(">i", dim_id[x]) for x in d)
                       + _attributes(at) + struct.pack(">ii", _TYPES[v.dtype][0], size) + struct.pack(">q", begin))
            begin += size
        return b"".join(out)

    start = len(b"".join(header)) + len(var_list(0))  # offsets do not change the header's length
    body = [var_list(start)]
    for (_, _, v, _), size in zip(entries, sizes, strict=True):
        raw = np.ascontiguousarray(v, dtype=_TYPES[v.dtype][1]).tobytes()
        body.append(raw + b"\0" * (size - len(raw)))
    return b"".join(header) + b"".join(body)


def write_netcdf(data: Labelled, path: Path) -> None:
    """Write ``data`` to ``path`` as netCDF-3 (see :func:`netcdf_bytes`), atomically."""
    atomic_write_bytes(path, netcdf_bytes(data))
