"""The generated lane kernels: their sine and cosine, the tracer's folding, the on-disk cache."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from motorcap.dynamics import emit, lanes, native
from motorcap.dynamics.kernel_cache import CacheWarning
from motorcap.dynamics.symbolic import Graph


def test_sincos_within_two_ulp_of_libm():
    """The compiled sine and cosine (what every revolute joint runs) against libm."""
    g = Graph()
    s, c = emit.sincos(g, g.name("x0"))
    kernel = native.load(native.compile_ir(emit.function("sincos_test", g, emit.Params(g, {}), 1, [s, c])),
                         "sincos_test")
    call = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(kernel.address)
    xs = np.concatenate([np.linspace(-60.0, 60.0, 20001), [0.0, -0.0, math.pi / 4, math.pi / 2, math.pi, 1e-300]])
    xs = np.concatenate([xs, np.zeros(-len(xs) % emit.LANES)])
    worst = 0.0
    for chunk in xs.reshape(-1, emit.LANES):
        W = np.zeros((3, emit.LANES))
        W[0] = chunk
        call(np.zeros(1).ctypes.data, W.ctypes.data)
        for got, want in zip([*W[1], *W[2]], [*np.sin(chunk), *np.cos(chunk)], strict=True):
            worst = max(worst, abs(got - want) / max(math.ulp(1.0) * max(abs(want), 0.5 ** 10), math.ulp(want)))
    assert worst <= 2.0, worst


def test_tracer_folds_structural_zeros_and_ones():
    g = Graph()
    x, y = g.name("x"), g.name("y")
    assert (x * 0.0).const == 0.0 and (x * 1.0) is x and (x + 0.0) is x and (0.0 - x).text != x.text
    a, b = x * y, y * x
    assert a is b  # commutative operands are shared
    out = a + 3.0
    assert [(v.text, op, tuple(u.text for u in args)) for v, op, args in g.needed([out])] == [
        ("t1", "*", ("x", "y")), ("t2", "+", ("3.0", "t1"))]  # t0 = -x is dead


def test_generated_ir_is_exact_ieee_arithmetic():
    """Constants keep every bit, and only multiply-add contraction is allowed (no fast math)."""
    g = Graph()
    x = g.name("x0")
    ir = emit.function("k", g, emit.Params(g, {}), 1, [x * 0.1 + 1e-300])
    assert "0x3FB999999999999A" in ir and "0x01A56E1FC2F8F359" in ir
    assert all(" contract " in line for line in ir.splitlines() if " fadd " in line or " fmul " in line)
    assert "fast" not in ir and "nnan" not in ir


def test_cache_file_rewritten_when_corrupt(tmp_path, monkeypatch, puma):
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path))
    lanes.forget_kernels()
    k = lanes.lane_kernel(puma.chain, "rnea")
    assert k.source.parent == tmp_path / "kernels"
    good = k.source.read_text()
    k.source.write_text("garbage")
    lanes.forget_kernels()
    with pytest.warns(CacheWarning, match="checksum"):  # its object code no longer matches it: rebuilt
        lanes.lane_kernel(puma.chain, "rnea")
    assert k.source.read_text() == good
    assert not list((tmp_path / "kernels").glob(".*"))  # written atomically: no temporary left


def test_unwritable_cache_falls_back_to_temp(tmp_path, monkeypatch, puma):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("MOTORCAP_CACHE", str(blocker / "sub"))  # a path under a file: cannot be created
    lanes.forget_kernels()
    q = np.full((1, 6), 0.4)
    want = puma.inverse_dynamics(q, q, q)  # from the usual cache
    lanes.forget_kernels()
    k = lanes.lane_kernel(puma.chain, "rnea")
    assert not str(k.source).startswith(str(blocker))
    np.testing.assert_array_equal(puma.inverse_dynamics(q, q, q), want)


def test_a_mass_error_reuses_the_structure_with_its_own_parameters(puma):
    actual = puma.with_mass_error(-0.01)
    for algorithm in ("aba", "rnea", "crba", "frames"):
        k0, k1 = lanes.lane_kernel(puma.chain, algorithm), lanes.lane_kernel(actual.chain, algorithm)
        assert k0.source == k1.source and k0.fn is k1.fn
        assert np.array_equal(k0.params, k1.params) == (algorithm == "frames")  # frames carry no masses
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, (3, 20, 6))
    tau = actual.inverse_dynamics(q, qd, qdd)
    # the mass error scales every inertial parameter, so the rigid-body torques scale with it
    np.testing.assert_allclose(actual.inverse_dynamics(q, qd, qdd, friction=False, motor_inertia=False),
                               0.99 * puma.inverse_dynamics(q, qd, qdd, friction=False, motor_inertia=False),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(actual.forward_dynamics(q, qd, tau), qdd, rtol=1e-10, atol=1e-10)


def test_each_algorithm_is_its_own_module_compiled_when_first_needed(tmp_path, monkeypatch, puma):
    monkeypatch.setenv("MOTORCAP_CACHE", str(tmp_path))
    lanes.forget_kernels()
    try:
        puma.gravity_torques(np.zeros(6))
        assert len(list((tmp_path / "kernels").glob("lanes_*.ll"))) == 1
        puma.mass_matrix(np.zeros(6))
        assert len(list((tmp_path / "kernels").glob("lanes_*.ll"))) == 2
    finally:
        lanes.forget_kernels()


def test_every_state_is_evaluated_whatever_the_batch_and_threads(puma):
    """Padding the last group, broadcasting one row and splitting over threads change nothing."""
    rng = np.random.default_rng(9)
    q, qd = rng.uniform(-2, 2, (2, 5000, 6))
    k = lanes.lane_kernel(puma.chain, "rnea")
    full = lanes.evaluate(k, [q, qd, np.zeros((1, 6))])
    for b in (1, 7, 9, 4097):
        np.testing.assert_array_equal(lanes.evaluate(k, [q[:b], qd[:b], np.zeros((b, 6))]), full[:b])


def test_a_small_batch_gives_the_batched_numbers():
    """Batches of up to one group of lanes run through ctypes without the dispatcher: the same
    numbers (1e-13) as the same states inside a large batch, for every algorithm; thread
    scratch is reused without leaking one call's state into the next."""
    import motorcap

    robot = motorcap.load_robot("puma560")
    rng = np.random.default_rng(7)
    q, qd, qdd = rng.normal(size=(3, 100, robot.dof))
    big = {"id": robot.inverse_dynamics(q, qd, qdd), "fd": robot.forward_dynamics(q, qd, qdd),
           "M": robot.mass_matrix(q), "g": robot.gravity_torques(q)}
    for rows in (slice(0, 1), slice(3, 8), slice(10, 18)):
        small = {"id": robot.inverse_dynamics(q[rows], qd[rows], qdd[rows]),
                 "fd": robot.forward_dynamics(q[rows], qd[rows], qdd[rows]),
                 "M": robot.mass_matrix(q[rows]), "g": robot.gravity_torques(q[rows])}
        for name, value in small.items():
            np.testing.assert_allclose(value, big[name][rows], rtol=1e-13, atol=1e-13, err_msg=name)
    one = robot.inverse_dynamics(q[5], qd[5], qdd[5])
    assert one.shape == (robot.dof,)
    np.testing.assert_allclose(one, big["id"][5], rtol=1e-13, atol=1e-13)
    with pytest.raises(motorcap.InvalidParameterError, match="qd"):
        robot.inverse_dynamics(q[5], np.full(robot.dof, np.nan), qdd[5])


def test_fold_codes_are_folded_entry_by_entry(puma):
    """The structure key, computed array by array, says per entry what the folding rule says
    (0 and ±1 fold, rotations and axes within 1e-15 of them, gravity, motor inertia and friction
    only at 0), also for entries within 1e-15 of 0 and ±1."""

    def rule(name, x):
        for c in ((0.0,) if name in ("a0", "arm", "visc", "cpos", "cneg") else (0.0, 1.0, -1.0)):
            if x == c or (name in ("R", "u", "bR") and abs(x - c) < 1e-15):
                return {0.0: 0, 1.0: 1, -1.0: 2}[c]
        return 3

    rng = np.random.default_rng(4)
    src = emit.sources(puma.chain)
    nudged = {k: v + np.where(rng.random(np.shape(v)) < 0.3, rng.choice([-5e-16, 5e-16, 2e-15]), 0.0)
              for k, v in src.items()}
    for arrays in (src, nudged):
        for name, a in arrays.items():
            want = [rule(name, float(x)) for x in np.ravel(a)]
            assert emit.fold_codes(name, a).tolist() == want, name
            assert [emit.folded(name, float(x)) for x in np.ravel(a)] == [(0.0, 1.0, -1.0, None)[w] for w in want]
    assert emit.fold_codes("R", np.array([1.0 - 4e-16, -1.0, 1e-16, 0.5])).tolist() == [1, 2, 0, 3]
    assert emit.fold_codes("arm", np.array([1.0, 0.0, -1.0])).tolist() == [3, 0, 3]


def test_structure_folds_each_parameter_as_fold_codes_does(puma):
    """A chain's structure (the kernels' cache key, computed in one pass over every parameter
    array) says, entry by entry, what :func:`emit.fold_codes` says of each array alone (which the
    code generator folds by): two chains share a kernel only when every entry folds alike. Tried
    on the PUMA's parameters with entries set to 0, ±1, within 1e-15 of them and just beyond."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    chain = puma.chain
    base = emit.sources(chain)
    values = st.sampled_from([0.0, 1.0, -1.0, 1.0 + 4e-16, -1.0 - 4e-16, 5e-16, -5e-16, 1.0 + 1e-12, 0.3, 2.0])

    @settings(max_examples=60, deadline=None)
    @given(st.data())
    def check(data):
        src = {}
        for name, a in base.items():
            flat = np.array(a, dtype=np.float64).ravel()
            for k in data.draw(st.lists(st.integers(0, flat.size - 1), max_size=3), label=name):
                flat[k] = data.draw(values)
            src[name] = flat.reshape(np.shape(a))
        expected = b"|".join([np.asarray(chain.kind, dtype=np.int8).tobytes(), np.int64(chain.ee_link).tobytes(),
                              *(emit.fold_codes(name, a).tobytes() for name, a in src.items())])
        assert emit.structure(chain, src) == expected

    check()
