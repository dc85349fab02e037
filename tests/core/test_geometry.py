"""Signed distances to boxes and items: against the tasks' collision checks, brute force and finite differences."""

import numpy as np
import pytest

from mpadapt.geometry import box_sd, ground_boxes, point_item_sd, segment_box_sd
from mpadapt.tasks.planar import point_in_solid, segment_hits_box, segment_hits_ground
from mpadapt.tasks.table_wipe import item_distance2

BOX = (2.5, 3.0, 3.5, 4.0)


def _segments(n, seed=0, lo=1.5, hi=4.5):
    rng = np.random.default_rng(seed)
    return rng.uniform(lo, hi, size=(n, 2)), rng.uniform(lo, hi, size=(n, 2))


def test_point_sd_closed_form():
    """Outside: the Euclidean distance to the box; inside: minus the distance to the nearest face."""
    p = np.array([[2.0, 3.5], [3.0, 3.5], [3.4, 3.9], [4.0, 5.0], [3.0, 2.0]])
    sd, grad = box_sd(p, BOX)
    np.testing.assert_allclose(sd, [0.5, -0.5, -0.1, np.hypot(0.5, 1.0), 1.0], atol=1e-15)
    np.testing.assert_allclose(grad[0], [-1.0, 0.0])
    np.testing.assert_allclose(grad[3], np.array([0.5, 1.0]) / np.hypot(0.5, 1.0))


def test_segment_sd_sign_is_the_collision_check():
    """sd <= 0 exactly when the task's separating-axis test says the segment touches the box (20,000 segments,
    about half of them hitting)."""
    p0, p1 = _segments(20000)
    sd, _, _ = segment_box_sd(p0, p1, BOX)
    hit = segment_hits_box(p0[:, 0], p0[:, 1], p1[:, 0], p1[:, 1], BOX)
    assert 0.3 < hit.mean() < 0.7
    assert np.array_equal(sd <= 0, hit)


def test_segment_sd_is_the_minimum_along_the_segment():
    """Against a brute-force minimum of the point sd over 5,001 points of each segment: equal within the grid's
    resolution (the exact minimum is never above the sampled one)."""
    p0, p1 = _segments(200, seed=1)
    sd, _, _ = segment_box_sd(p0, p1, BOX)
    t = np.linspace(0.0, 1.0, 5001)
    brute = box_sd(p0[:, None] + t[None, :, None] * (p1 - p0)[:, None], BOX)[0].min(1)
    assert np.all(sd <= brute + 1e-12)
    step = np.linalg.norm(p1 - p0, axis=1) / 5000
    assert np.all(brute - sd <= step + 1e-12)


def test_segment_sd_gradient_matches_finite_differences():
    """The envelope-theorem gradients (and the LP weights at a crossing inside) against central differences."""
    p0, p1 = _segments(5000, seed=2)
    _, g0, g1 = segment_box_sd(p0, p1, BOX)
    e = 1e-7
    worst = 0.0
    for i in range(2):
        dp = np.zeros(2)
        dp[i] = e
        fd0 = (segment_box_sd(p0 + dp, p1, BOX)[0] - segment_box_sd(p0 - dp, p1, BOX)[0]) / (2 * e)
        fd1 = (segment_box_sd(p0, p1 + dp, BOX)[0] - segment_box_sd(p0, p1 - dp, BOX)[0]) / (2 * e)
        worst = max(worst, np.abs(fd0 - g0[:, i]).max(), np.abs(fd1 - g1[:, i]).max())
    assert worst < 1e-6


def test_ground_boxes_are_the_solid_region():
    """The three ground boxes cover exactly the solid of the hole scene: a point is in one of them iff
    point_in_solid (away from the boundaries), and a segment touches one iff segment_hits_ground."""
    rng = np.random.default_rng(3)
    boxes = ground_boxes(2.0, 0.6, 1.0)
    p = rng.uniform([-1, -2], [5, 1], size=(20000, 2))
    inside = np.min([box_sd(p, b)[0] for b in boxes], axis=0) < 0
    assert np.array_equal(inside, point_in_solid(p[:, 0], p[:, 1], 2.0, 0.6, 1.0))
    p0, p1 = rng.uniform([-1, -2], [5, 1], size=(2, 20000, 2))
    sd = np.min([segment_box_sd(p0, p1, b)[0] for b in boxes], axis=0)
    hits = segment_hits_ground(p0[:, 0], p0[:, 1], p1[:, 0], p1[:, 1], 2.0, 0.6, 1.0)
    assert np.array_equal(sd <= 0, hits)


@pytest.mark.parametrize("kind,item", [("box", [0.5, -0.02, 30.0, 0.04, 0.06, 0.10]),
                                       ("cylinder", [0.6, 0.12, 0.035, 0.10])])
def test_item_sd_matches_the_task_distance_and_differences(kind, item):
    """The positive part of the item sd is sqrt(item_distance2) of table wiping; its gradient matches central
    differences (yawed box and cylinder, points around and inside the item)."""
    rng = np.random.default_rng(4)
    centre = np.array([item[0], item[1], 0.05])
    p = centre + rng.normal(scale=0.05, size=(4000, 3))
    sd, grad = point_item_sd(p, item, kind, 0.0)
    boxes = np.array([item]) if kind == "box" else np.zeros((0, 6))
    cyls = np.array([item]) if kind == "cylinder" else np.zeros((0, 4))
    np.testing.assert_allclose(np.maximum(sd, 0.0), np.sqrt(item_distance2(p, boxes, cyls, 0.0)), atol=1e-12)
    assert (sd < 0).mean() > 0.05
    e = 1e-7
    fd = np.stack([(point_item_sd(p + e * np.eye(3)[i], item, kind, 0.0)[0]
                    - point_item_sd(p - e * np.eye(3)[i], item, kind, 0.0)[0]) / (2 * e) for i in range(3)], -1)
    ok = np.abs(fd - grad).max(-1) < 1e-6
    assert ok.mean() > 0.999  # a point within 1e-7 of the medial axis may switch faces between the two evaluations


def test_unknown_item_kind():
    with pytest.raises(ValueError, match="item kind='cone' is unknown; known: box, cylinder"):
        point_item_sd(np.zeros(3), [0, 0, 1, 1], "cone", 0.0)
