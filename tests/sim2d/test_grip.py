"""GripPlanner: the pymunk plant's grasp-force planning, on its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

import graspopt as go
from sim2d.grip import GripPlanner

R = 0.025


def _planner(mu=0.8, load=0.002):
    return GripPlanner(4, R, (mu, 0.003), (load, 1e-4), (0.2, 5.0), margin=0.3, angle_tol=0.05)


def _tips(angles):
    return [(R * math.cos(a), R * math.sin(a)) for a in angles]


def test_free_hand_has_no_set_points():
    g = _planner()
    f = g.update([False] * 4, 0.1, _tips([0, 1, 2, 3]))
    assert g.ok and not f.any() and g.solves == 0


def test_set_points_are_the_gfo_normals_with_margin_and_carry_the_torque():
    g = _planner()
    ang = [0.1, math.pi + 0.1]
    hold = [True, False, True, False]
    tips = _tips([ang[0], 0.0, ang[1], 0.0])
    f = g.update(hold, 0.2, tips)
    assert g.ok and g.solves == 1 and f[1] == f[3] == 0.0
    tau = g.required_torque(0.2)
    assert tau == pytest.approx(0.002 + 1e-4 * 0.2)
    # an independent solve of the same problem by another backend
    ref = go.solve(g.problem(ang, tau), backend="cvxpy")
    np.testing.assert_allclose(f[[0, 2]], np.maximum(0.2, ref.normal * 1.3), rtol=1e-5, atol=1e-6)
    # with the set-points (less the margin), friction can carry the torque
    assert (f[[0, 2]] / 1.3 * 0.8 * R).sum() >= tau * (1 - 1e-6)


def test_re_solves_only_when_the_grasp_changes():
    g = _planner()
    hold = [True, True, True, True]
    base = [0.0, math.pi / 2, math.pi, 3 * math.pi / 2]
    g.update(hold, 0.1, _tips(base))
    g.update(hold, 0.1, _tips([a + 0.7 for a in base]))  # a common rotation: same problem
    g.update(hold, 0.1001, _tips(base))  # torque within 2 %
    assert g.solves == 1
    g.update(hold, 0.1, _tips([base[0] + 0.06, *base[1:]]))  # relative angle beyond 0.05 rad
    assert g.solves == 2
    g.update([True, False, True, False], 0.1, _tips(base))  # another holding set
    assert g.solves == 3
    g.update([True, False, True, False], 20.0, _tips(base))  # the torque doubles
    assert g.solves == 4


def test_infeasible_grip_squeezes_at_f_max_and_says_so():
    g = _planner(mu=0.005, load=0.02)
    f = g.update([True, False, True, False], 0.1, _tips([0.0, 0.0, math.pi, 0.0]))
    assert not g.ok
    np.testing.assert_array_equal(f, [5.0, 0.0, 5.0, 0.0])
