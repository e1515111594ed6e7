"""Maps and sweeps give the numbers they gave before the dynamics core changed.

``tests/data/golden_capability.npz`` was written by ``tests/make_golden.py`` on the scalar
Newton-Euler / composite-body kernels that preceded the generated ones.  Each field must agree
to 1e-12 of its largest magnitude (pI_p compared as 1/pI_p = |c|, the quantity that is
computed: where c crosses 0 the pI_p itself has no relative accuracy), a per-axis field to
1e-12 of the largest of its x, y and z fields (the PUMA's y intercept is round-off about 0),
flags exactly.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tests.make_golden import compute

pytestmark = [pytest.mark.slow]

GOLDEN = Path(__file__).parent / "data" / "golden_capability.npz"


@pytest.fixture(scope="module")
def now() -> dict[str, np.ndarray]:
    return compute()


def test_same_fields(now):
    with np.load(GOLDEN) as golden:
        assert sorted(golden.files) == sorted(now)


def _compared(name: str, x: np.ndarray) -> np.ndarray:
    return 1 / x if "pIp" in name else x


def _scale(golden: np.lib.npyio.NpzFile, name: str) -> float:
    """The largest finite magnitude of the field, or of its x, y and z fields together."""
    family = [re.sub(r"_[xyz]_", f"_{a}_", name) for a in "xyz"] if re.search(r"_[xyz]_", name) else [name]
    values = np.concatenate([np.ravel(_compared(f, golden[f])) for f in family])
    values = values[np.isfinite(values)]
    return float(np.abs(values).max()) if values.size else 1.0


@pytest.mark.parametrize("name", sorted(np.load(GOLDEN).files))
def test_field_within_1e12(now, name):
    with np.load(GOLDEN) as golden:
        want, scale = golden[name], _scale(golden, name)
    got = now[name]
    assert got.shape == want.shape
    if want.dtype.kind != "f":
        np.testing.assert_array_equal(got, want)
        return
    want, got = _compared(name, want), _compared(name, got)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    ok = np.isfinite(want)
    assert np.abs(got[ok] - want[ok]).max(initial=0.0) <= 1e-12 * scale
