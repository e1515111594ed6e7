"""Labelled arrays and their netCDF-3 file, read back by readers motorcap did not write:
scipy's netCDF reader and xarray."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import netcdf_file

from motorcap.labelled import Labelled, write_netcdf

xr = pytest.importorskip("xarray")


def sample() -> Labelled:
    rng = np.random.default_rng(0)
    return Labelled({"j2": np.linspace(0.5, 2.0, 5), "j3": np.linspace(-3, -1.5, 3)},
                    {"pIp": (("j2", "j3"), np.where(rng.random((5, 3)) > 0.2, rng.random((5, 3)) * 1e9, np.nan)),
                     "reachable": (("j2", "j3"), rng.random((5, 3)) > 0.3),
                     "q_rad": (("j2", "j3", "joint"), rng.normal(size=(5, 3, 6))),
                     "index": (("j2",), np.arange(5))},
                    {"title": "a map · ρ", "distance_m": 0.0508}, {"j2": {"units": "rad"}})


def test_scipy_and_xarray_read_back_every_value_and_attribute(tmp_path):
    data = sample()
    path = tmp_path / "m.nc"
    write_netcdf(data, path)
    with netcdf_file(path, mmap=False) as f:
        assert f.version_byte == 2  # 64-bit offsets: maps beyond 2 GiB
        np.testing.assert_array_equal(f.variables["q_rad"][:], data["q_rad"])
        assert f.variables["reachable"][:].dtype == np.int8
    ds = xr.open_dataset(path, engine="scipy")
    try:
        for name in ("pIp", "reachable", "q_rad", "index", "j2", "j3"):
            np.testing.assert_array_equal(ds[name].values, data[name])
        assert ds.attrs["title"] == "a map · ρ" and ds.attrs["distance_m"] == 0.0508
        assert ds["j2"].attrs["units"] == "rad"
        assert dict(ds.sizes) == {"j2": 5, "j3": 3, "joint": 6}
    finally:
        ds.close()


def test_to_xarray_is_the_same_data():
    data = sample()
    ds = data.to_xarray()
    np.testing.assert_array_equal(ds["pIp"].values, data["pIp"])
    assert ds["j2"].attrs["units"] == "rad" and ds.attrs["distance_m"] == 0.0508


def test_values_are_read_only_and_shapes_checked():
    data = sample()
    with pytest.raises(ValueError):
        data["pIp"][0, 0] = 1.0
    with pytest.raises(ValueError, match="dimension names"):
        Labelled({}, {"x": (("a",), np.zeros((2, 2)))})
    with pytest.raises(ValueError, match="dimension j2"):
        Labelled({"j2": np.arange(3.0)}, {"x": (("j2",), np.zeros(4))}).dims  # noqa: B018
