"""``motorcap place``: the placement search against a brute-force fine map of the same region,
its admissibility rules, and the command a user runs on published arms with only ``--task``."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import motorcap
from motorcap.capability.placement import (
    AXIS_DIRECTIONS,
    PlaceSpec,
    compute_place_chunk,
    evaluate,
    refine,
    setup,
)
from motorcap.cli import main
from motorcap.constraint.conditioning import position_condition_number
from motorcap.constraint.error import pseudo_index
from motorcap.units import INCH


def _spec(count: int, directions=("y", "-z")) -> PlaceSpec:
    puma = motorcap.load_robot("puma560")
    q = puma.configuration("qg")
    p = puma.forward_kinematics(q).position
    region = ((p[0] - 0.08, p[0] + 0.08), (p[1] - 0.08, p[1] + 0.08), (p[2], p[2]))  # a horizontal slice
    return PlaceSpec("puma560", tuple(q), (4 * INCH, 0.25 * INCH, 0.5), tuple((float(a), float(b)) for a, b in region),
                     tuple(AXIS_DIRECTIONS[d] for d in directions), count=count)


def test_the_search_is_no_worse_than_a_fine_brute_force_map():
    """A 5 x 5 coarse grid and the local search against 25 x 25 points per direction."""
    spec = _spec(5)
    found = refine(spec, [compute_place_chunk(spec, i) for i in range(spec.chunks)], top=2)
    fine = dataclasses.replace(spec, count=25)
    brute = max(np.nanmax(compute_place_chunk(fine, i)["objective"]) for i in range(fine.chunks))
    assert found and np.log(found[0].pip) >= brute - 1e-9
    assert found[0].pip >= found[-1].pip


def test_a_placement_is_what_direct_evaluation_says():
    """The reported pI_p is 1/max|c| along the motion (checked with pseudo_index at S .. G), the
    conditioning along the motion is within 100, and G is where the placement says."""
    spec = _spec(4, ("y",))
    best = refine(spec, [compute_place_chunk(spec, 0)], top=1)[0]
    robot = motorcap.load_robot("puma560")
    np.testing.assert_allclose(robot.forward_kinematics(best.q_goal).position, best.position_m, atol=1e-8)
    model, actual, ctrl, rotation = setup(spec)
    again = evaluate(spec, model, actual, ctrl, rotation, best.position_m[None], best.direction, best.q_goal)
    assert again["pIp_per_m_s2"][0] == pytest.approx(best.pip, rel=1e-6)
    start = robot.inverse_kinematics(best.position_m - spec.task[0] * best.direction,
                                     robot.forward_kinematics(best.q_goal).rotation, q0=best.q_goal)
    theta = best.q_goal - start
    s = np.linspace(0, 1, 5)[:, None]
    pi = pseudo_index(robot, robot.with_mass_error(-0.01), ctrl, start + s * theta,
                      np.broadcast_to(theta, (5, robot.dof)), allow_singular=True)
    assert 1 / np.linalg.norm(pi.quadratic, axis=-1).max() == pytest.approx(best.pip, rel=1e-6)
    assert position_condition_number(robot, start + s * theta).max() <= 100


@pytest.mark.parametrize("name", ["gymnasium/pusher"])  # an MJCF arm; the UR5 and others by hand (catalogue)
def test_place_on_published_arms(name, tmp_path, capsys):
    """Through the CLI with the task and a coarse grid of 3 per axis (the default 7 is timed in
    benchmarks/catalogue.py)."""
    assert main(["place", name, "--task", "2,0.25,0.5", "--count", "3", "--top", "1", "--directions", "x,y",
                 "--out", str(tmp_path / "p"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["placements"] and out["placements"][0]["pIp_per_m_s2"] > 0
    assert (tmp_path / "p" / "place_slice.png").stat().st_size > 10_000
    assert out["advice"].startswith(("move G", "keep G", "put G"))


def test_bad_place_options_are_one_line(tmp_path, capsys):
    for argv in (["--task", "2,0.25"], ["--task", "2,0.25,0.5", "--directions", "w"],
                 ["--task", "2,0.25,0.5", "--region", "x=1:0"], ["--task", "2,0.25,0.5", "--top", "0"]):
        assert main(["place", "puma560", *argv, "--out", str(tmp_path / "p")]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "p").exists()
