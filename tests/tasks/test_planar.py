"""Planar-arm kinematics and exact collision geometry (mpadapt.tasks.planar)."""

import numpy as np
import pytest

from mpadapt.tasks import planar
from mpadapt.tasks.planar import clip_segment_to_box

L5 = np.ones(5)
HX, HW, HD = 2.0, 0.5, 1.0  # hole centre, width, depth (the walls x = 1.75, 2.25 are exact in binary)
BOX = (1.0, 1.0, 2.0, 2.0)


def ground(p0, p1, hole_width=HW):
    (x0, y0), (x1, y1) = p0, p1
    return bool(planar.segment_hits_ground(np.float64(x0), np.float64(y0), np.float64(x1), np.float64(y1),
                                           HX, hole_width, HD))


def box(p0, p1, b=BOX):
    (x0, y0), (x1, y1) = p0, p1
    return bool(planar.segment_hits_box(np.float64(x0), np.float64(y0), np.float64(x1), np.float64(y1), b))


# ------------------------------------------------------------- kinematics
def test_fk_upright_is_a_vertical_line():
    pts = planar.forward_kinematics([np.pi / 2, 0, 0, 0, 0], L5)
    np.testing.assert_allclose(pts, [[0, 0], [0, 1], [0, 2], [0, 3], [0, 4], [0, 5]], atol=1e-12)


def test_fk_ninety_degree_bends_walk_a_square():
    pts = planar.forward_kinematics([0, np.pi / 2, np.pi / 2, np.pi / 2, np.pi / 2], L5)
    np.testing.assert_allclose(pts, [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 0]], atol=1e-12)


def test_fk_folded_back_and_unequal_links():
    pts = planar.forward_kinematics([0, np.pi, 0, np.pi, 0], [2.0, 1.0, 0.5, 1.0, 0.25])
    np.testing.assert_allclose(pts, [[0, 0], [2, 0], [1, 0], [0.5, 0], [1.5, 0], [1.75, 0]], atol=1e-12)


def test_fk_30_degree_first_joint_and_batch_shapes():
    q = np.zeros((3, 4, 5))
    q[..., 0] = np.pi / 6
    pts = planar.forward_kinematics(q, L5)
    assert pts.shape == (3, 4, 6, 2)
    np.testing.assert_allclose(pts[1, 2, -1], [5 * np.cos(np.pi / 6), 2.5], atol=1e-12)
    np.testing.assert_allclose(planar.link_angles([0.1, 0.2, -0.3]), [0.1, 0.3, 0.0], atol=1e-15)


def test_fk_rejects_wrong_number_of_links():
    with pytest.raises(ValueError, match="link lengths"):
        planar.forward_kinematics(np.zeros(4), L5)


# ------------------------------------------------------------- the ground
def test_points_of_the_solid():
    x = np.array([0.0, 2.0, 2.0, 2.0, 2.24, 2.25, 1.0, 2.0])
    y = np.array([-0.1, -0.5, -1.0, -0.999, -0.5, -0.5, 0.0, 0.3])
    np.testing.assert_array_equal(planar.point_in_solid(x, y, HX, HW, HD),
                                  [True, False, True, False, False, True, False, False])


@pytest.mark.parametrize("p0, p1, hit, why", [
    ((2.0, 0.5), (2.0, -0.9), False, "straight down into the hole"),
    ((2.0, -0.1), (2.0, -0.99), False, "inside the hole"),
    ((2.0, 0.5), (2.0, -1.0), True, "touching the bottom"),
    ((2.0, -0.5), (2.25, -0.5), True, "touching the right wall from inside"),
    ((2.0, -0.5), (2.24, -0.5), False, "1 cm from the wall"),
    ((2.25, 0.5), (2.25, -0.5), True, "running down the wall"),
    ((0.0, -0.01), (1.0, -0.01), True, "lying along the ground 1 cm below y = 0"),
    ((0.0, 0.0), (5.0, 0.0), False, "lying on the ground (y = 0 is free), across the hole"),
    ((1.9, 0.5), (2.1, -0.5), False, "crossing y = 0 in the opening"),
    ((1.0, 0.5), (2.0, -0.5), True, "crossing y = 0 at x = 1.5, outside the opening, ending in the hole"),
    ((1.5, 0.5), (1.6, -0.5), True, "ending in solid ground"),
    ((1.5, -0.5), (2.5, -0.5), True, "through both walls"),
    ((2.8, 0.6), (2.2, -0.6), True, "diagonal into the hole, crossing y = 0 at x = 2.5, right of the opening"),
    ((2.4, 0.6), (2.0, -0.6), False, "diagonal into the hole, crossing y = 0 at x = 2.2, in the opening"),
])
def test_segment_against_ground(p0, p1, hit, why):
    assert ground(p0, p1) == hit, why
    assert ground(p1, p0) == hit, why + " (reversed)"


def test_crossing_exactly_at_the_hole_edge_collides():
    assert ground((1.75, 0.5), (1.75, -0.5))  # the wall is solid
    assert ground((1.5, 0.5), (2.0, -0.5))  # crosses y = 0 exactly at the edge x = 1.75
    assert not ground((1.7501, 0.5), (1.7501, -0.5))


def test_narrow_hole():
    assert ground((2.2, 0.5), (2.2, -0.5), hole_width=0.3)
    assert not ground((2.1, 0.5), (2.1, -0.5), hole_width=0.3)


# ---------------------------------------------------------------- the box
@pytest.mark.parametrize("p0, p1, hit, why", [
    ((0.5, 1.5), (2.5, 1.5), True, "passing straight through, both end points outside"),
    ((0.5, 2.4), (1.4, 1.5), True, "cutting the top-left corner"),
    ((0.5, 1.55), (1.5, 2.55), False, "missing the top-left corner (only the normal axis separates)"),
    ((1.2, 1.2), (1.8, 1.7), True, "inside"),
    ((0.0, 2.0), (3.0, 2.0), True, "touching the top edge"),
    ((0.0, 2.0001), (3.0, 2.0001), False, "just above the top edge"),
    ((2.0, 0.0), (2.0, 3.0), True, "along the right edge"),
    ((1.5, 2.5), (1.5, 3.5), False, "above, vertical"),
    ((3.0, 0.0), (0.0, 3.0), True, "the diagonal x + y = 3 through the box"),
    ((3.0, 1.0), (2.0, 0.0), False, "below-right"),
])
def test_segment_against_box(p0, p1, hit, why):
    assert box(p0, p1) == hit, why
    assert box(p1, p0) == hit, why + " (reversed)"


def test_touching_a_box_corner_collides():
    assert box((1.5, 0.5), (2.5, 1.5))  # the line y = x - 1 touches the corner (2, 1) only
    assert not box((1.5, 0.4), (2.5, 1.4))
    assert box((2.0, 1.0), (3.0, 0.0))  # end point on the corner
    assert not box((2.5, 0.5), (3.0, 0.0))


# ------------------------------------------------ references, batch = loop
def _ref_point_solid(x, y, hole_width):
    return y < 0 and not (abs(x - HX) < 0.5 * hole_width and y > -HD)


def _ref_ground_sampled(p0, p1, n, hole_width=HW):
    s = np.linspace(0.0, 1.0, n)
    pts = np.asarray(p0)[None] * (1 - s[:, None]) + np.asarray(p1)[None] * s[:, None]
    return any(_ref_point_solid(x, y, hole_width) for x, y in pts)


def _random_arms(rng, n):
    q = rng.uniform(-np.pi, np.pi, size=(n, 5))
    q[: n // 2, 0] = rng.uniform(0.0, np.pi, n // 2)  # half of them start above ground
    q[: n // 2, 1:] *= 0.5
    return q


def test_vectorised_ground_equals_per_segment_reference():
    rng = np.random.default_rng(0)
    pts = planar.forward_kinematics(_random_arms(rng, 400), L5)
    exact = planar.segment_hits_ground(pts[:, :-1, 0], pts[:, :-1, 1], pts[:, 1:, 0], pts[:, 1:, 1], HX, HW, HD)
    n_disagree = 0
    for i in range(pts.shape[0]):
        for k in range(5):
            ref = _ref_ground_sampled(pts[i, k], pts[i, k + 1], 50)
            if ref != exact[i, k]:
                n_disagree += 1
                assert exact[i, k] and not ref  # sampling can only miss a collision
                assert _ref_ground_sampled(pts[i, k], pts[i, k + 1], 20001)  # a graze, found with finer sampling
    assert 0.2 < exact.mean() < 0.8  # both outcomes are well represented
    assert n_disagree <= 0.01 * exact.size


def test_vectorised_box_equals_liang_barsky_and_sampling():
    rng = np.random.default_rng(1)
    b = (0.5, 0.5, 1.5, 1.5)
    pts = planar.forward_kinematics(_random_arms(rng, 400), L5)
    exact = planar.segment_hits_box(pts[:, :-1, 0], pts[:, :-1, 1], pts[:, 1:, 0], pts[:, 1:, 1], b)
    s = np.linspace(0.0, 1.0, 50)
    for i in range(pts.shape[0]):
        for k in range(5):
            lb, clipped = clip_segment_to_box(pts[i, k], pts[i, k + 1], b)
            assert lb == exact[i, k]
            sp = pts[i, k][None] * (1 - s[:, None]) + pts[i, k + 1][None] * s[:, None]
            sampled = np.any((sp[:, 0] >= b[0]) & (sp[:, 0] <= b[2]) & (sp[:, 1] >= b[1]) & (sp[:, 1] <= b[3]))
            if sampled != lb:  # sampling misses only pieces shorter than its spacing
                assert lb and clipped < 1.0 / 49 + 1e-12
    assert 0.05 < exact.mean() < 0.6


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_hot_path_equals_segment_collisions(dtype):
    rng = np.random.default_rng(2)
    n, t = 157, 40  # not a multiple of the chunk size
    q = _random_arms(rng, n * t).reshape(n, t, 5)
    obstacle = (0.5, 0.5, 1.5, 1.5)
    ref = planar.segment_collisions(planar.forward_kinematics(q, L5), HX, HW, HD, obstacle).any(-1)
    phi = np.ascontiguousarray(planar.link_angles(q).transpose(0, 2, 1)).astype(dtype)
    hot = planar.step_collisions(phi, L5, HX, HW, HD, obstacle, chunk=32)
    assert hot.shape == (n, t)
    assert 0.3 < ref.mean() < 0.95
    mismatches = int(np.sum(hot != ref))
    assert mismatches == 0 if dtype is np.float64 else mismatches <= 3


def test_hot_path_without_obstacle_and_all_above_ground():
    phi = np.full((3, 5, 7), np.pi / 2)  # upright for 7 steps
    assert not planar.step_collisions(phi, L5, HX, HW, HD).any()
    phi[1, 0, 4] = -0.1  # sample 1 dips its first link into the ground at step 4
    hit = planar.step_collisions(phi, L5, HX, HW, HD)
    np.testing.assert_array_equal(np.argwhere(hit), [[1, 4]])
