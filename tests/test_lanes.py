"""The generated lane kernels: their sine and cosine, the tracer's folding, the on-disk cache."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motorcap.dynamics import lanes
from motorcap.dynamics._symbolic import Graph


def test_sincos_within_two_ulp_of_libm():
    g = Graph()
    s, c = lanes._sincos(g, g.name("x"))
    code = "\n".join(g.body([("out_s", s), ("out_c", c)]))
    fn = compile(code, "<sincos>", "exec")
    xs = np.concatenate([np.linspace(-60.0, 60.0, 20001), [0.0, -0.0, math.pi / 4, math.pi / 2, math.pi, 1e-300]])
    worst = 0.0
    for x in xs:
        ns = {"np": np, "x": float(x)}
        exec(fn, ns)
        for got, want in ((ns["out_s"], math.sin(x)), (ns["out_c"], math.cos(x))):
            worst = max(worst, abs(got - want) / max(math.ulp(1.0) * max(abs(want), 0.5 ** 10), math.ulp(want)))
    assert worst <= 2.0, worst


def test_tracer_folds_structural_zeros_and_ones():
    g = Graph()
    x, y = g.name("x"), g.name("y")
    assert (x * 0.0).const == 0.0 and (x * 1.0) is x and (x + 0.0) is x and (0.0 - x).text != x.text
    a, b = x * y, y * x
    assert a is b  # commutative operands are shared
    assert g.body([("out", a + 3.0)]) == ["t1 = x * y", "t2 = 3.0 + t1", "out = t2"]  # t0 = -x is dead


def test_cache_file_rewritten_when_corrupt(tmp_path, monkeypatch, puma):
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path))
    lanes._BY_STRUCTURE.clear()
    k = lanes.lane_kernels(puma.chain)
    assert k.source.parent == tmp_path / "kernels"
    good = k.source.read_text()
    k.source.write_text("garbage = (")
    lanes._BY_STRUCTURE.clear()
    lanes.lane_kernels(puma.chain)
    assert k.source.read_text() == good
    assert not list((tmp_path / "kernels").glob(".*"))  # written atomically: no temporary left


def test_unwritable_cache_falls_back_to_temp(tmp_path, monkeypatch, puma):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("MOTORCAP_CACHE", str(blocker / "sub"))  # a path under a file: cannot be created
    lanes._BY_STRUCTURE.clear()
    k = lanes.lane_kernels(puma.chain)
    assert not str(k.source).startswith(str(blocker))
    q = np.zeros((1, 6))
    assert lanes.lane_inverse_dynamics(puma.chain, q, q, q) == pytest.approx(puma.inverse_dynamics(q, q, q,
                                                                                                  friction=False))


def test_a_mass_error_reuses_the_structure_with_its_own_parameters(puma):
    actual = puma.with_mass_error(-0.01)
    k0, k1 = lanes.lane_kernels(puma.chain), lanes.lane_kernels(actual.chain)
    assert k0.source == k1.source and k0.aba is k1.aba
    assert not np.array_equal(k0.aba_params, k1.aba_params)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, (3, 20, 6))
    tau = actual.inverse_dynamics(q, qd, qdd, friction=False)
    np.testing.assert_allclose(lanes.lane_inverse_dynamics(actual.chain, q, qd, qdd), tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lanes.lane_forward_dynamics(actual.chain, q, qd, tau), qdd, rtol=1e-10, atol=1e-10)
