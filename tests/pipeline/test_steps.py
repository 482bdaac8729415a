"""The paper's steps one by one (§2.1 preprocessing: depth threshold, palm centre, forearm
direction and cut, carpus, the coarse opening; §2.3 fingertips: graph, maxima, split,
rejection), each on a drawn silhouette or a rendered hand whose answer is known."""

import cv2
import numpy as np
import pytest

from hpe_cli.core.camera import KINECT_V1
from hpe_cli.pipeline.fingertips import (
    Candidates,
    geodesic_graph,
    geodesic_maxima,
    reject_candidates,
    split_touching,
)
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import (
    carpus_pixel,
    coarse_open,
    forearm_cut,
    forearm_direction,
    hand_mask,
    palm_circle,
)
from hpe_cli.pipeline.segmentation import neighbour_counts
from tests.pipeline.synthetic_frames import _frames

P = Params()
Z = 0.6  # m
PX_PER_M = KINECT_V1.fx / Z  # ≈ 960
CENTRE = (120, 110)  # the drawn palm's centre (u, v)
R_PX = 36  # its radius: 37 mm at 0.6 m


def _hand_silhouette() -> np.ndarray:
    """A drawn right hand (uint8 0/1, 240×240): a palm disc, four fingers up and a thumb to
    the side (11 px ≈ 11 mm wide), a forearm 50 px wide leaving at the bottom border."""
    m = np.zeros((240, 240), np.uint8)
    cu, cv = CENTRE
    cv2.circle(m, CENTRE, R_PX, 1, -1)
    for du in (-27, -9, 9, 27):
        cv2.rectangle(m, (cu + du - 5, cv - R_PX - 60), (cu + du + 5, cv - 10), 1, -1)
    cv2.rectangle(m, (cu - R_PX - 40, cv - 5), (cu - 10, cv + 5), 1, -1)  # thumb
    cv2.rectangle(m, (cu - 25, cv), (cu + 25, 239), 1, -1)  # forearm
    return m


def _depth(mask: np.ndarray, z: float = Z, background: float = 1.5) -> np.ndarray:
    return np.where(mask > 0, np.float32(z), np.float32(background))


def test_the_depth_threshold_keeps_the_hand_and_a_part_beyond_a_shadow_but_not_a_speck():
    m = _hand_silhouette()
    d = _depth(m)
    # a finger's part 4 px (4 mm) beyond the little finger's edge (u 152), across a shadow
    part = (slice(30, 40), slice(157, 170))
    d[part] = Z
    d[30:40, 153:157] = 0.0  # the shadow: no depth
    d[5:7, 5:7] = Z  # a speck
    d[200:230, 200:230] = Z  # a block 40 mm from the hand
    mask = hand_mask(d, Z, PX_PER_M, P)
    assert mask[m > 0].all()
    assert mask[part].all()
    assert not mask[5:7, 5:7].any() and not mask[200:230, 200:230].any()
    assert hand_mask(np.full((50, 50), 2.0, np.float32), Z, PX_PER_M, P) is None


def test_the_palm_centre_is_the_inscribed_circles_centre_on_the_hand_not_on_the_arm():
    m = _hand_silhouette()
    pu, pv, r = palm_circle(m, PX_PER_M, np.array([120.0, 239.0]), P)
    assert np.hypot(pu - CENTRE[0], pv - CENTRE[1]) <= 3
    assert abs(r - R_PX) <= 2


def test_a_fists_palm_circle_stays_on_the_fist_above_a_forearm_as_wide():
    """A fist (a disc 36 px in radius), a wrist 56 px wide, and a forearm 76 px wide down to
    the border: the forearm's inscribed circle (38 px) is the largest, and it has no wrist
    behind it."""
    m = np.zeros((240, 240), np.uint8)
    cv2.circle(m, (120, 90), 36, 1, -1)
    cv2.rectangle(m, (92, 110), (147, 140), 1, -1)
    cv2.rectangle(m, (82, 140), (157, 239), 1, -1)
    pu, pv, r = palm_circle(m, PX_PER_M, np.array([120.0, 239.0]), P)
    assert np.hypot(pu - 120, pv - 90) <= 3
    assert abs(r - 36) <= 2


def test_a_palm_keeps_its_circle_below_fingers_held_together_in_a_blob_nearly_as_wide():
    """A palm (radius 40 px) with a wrist 50 px wide behind it and a forearm 60 px wide,
    and beyond a neck 60 px wide a blob of fingers held together (radius 35 px), nearer
    the hand's free end: the palm has a wrist behind it, so it stays the palm."""
    m = np.zeros((240, 240), np.uint8)
    cv2.circle(m, (120, 140), 40, 1, -1)
    cv2.circle(m, (120, 60), 35, 1, -1)
    cv2.rectangle(m, (90, 60), (149, 140), 1, -1)  # the neck
    cv2.rectangle(m, (95, 170), (144, 200), 1, -1)  # the wrist
    cv2.rectangle(m, (90, 200), (149, 239), 1, -1)  # the forearm
    pu, pv, r = palm_circle(m, PX_PER_M, np.array([120.0, 239.0]), P)
    assert np.hypot(pu - 120, pv - 140) <= 3
    assert abs(r - 40) <= 2


@pytest.mark.parametrize("arm", [np.array([120.0, 239.0]), None])
def test_the_forearm_direction_points_down_the_arm(arm):
    """Told where the arm leaves the blob, and without (the arm runs on at the ROI border)."""
    m = _hand_silhouette()
    d = _depth(m)
    ef = forearm_direction(d, m > 0, m, CENTRE, R_PX, Z, arm, P, None)
    assert np.isclose(np.linalg.norm(ef), 1.0)
    assert ef[1] > 0.95  # image down, along the forearm


def test_the_forearm_cut_removes_what_lies_beyond_the_palm_circles_tangent():
    m = _hand_silhouette() > 0
    hand = forearm_cut(m, CENTRE, R_PX, np.array([0.0, 1.0]))
    vs, _ = np.nonzero(hand)
    assert vs.max() <= CENTRE[1] + R_PX
    assert hand[: CENTRE[1] + R_PX].sum() == m[: CENTRE[1] + R_PX].sum()  # the rest stays


def test_the_carpus_lies_on_the_circle_toward_the_forearm_at_the_hands_depth():
    m = _hand_silhouette() > 0
    d = _depth(m)
    s, z = carpus_pixel(d, m, CENTRE, R_PX, np.array([0.0, 1.0]), P.carpus_window_px, 9.0)
    assert np.allclose(s, [CENTRE[0], CENTRE[1] + R_PX])
    assert z == pytest.approx(Z)


@pytest.mark.parametrize("cell_px", [1.0, 2.0, 3.0, 4.0])
def test_the_coarse_opening_removes_the_fingers_and_keeps_the_palm_at_any_grid(cell_px):
    """An opening 25 mm wide: the 11 mm fingers go, the palm disc stays (within a grid cell
    of its outline), whatever the grid the opening runs on; nothing outside the mask."""
    m = _hand_silhouette()
    radius_px = 0.5 * P.max_finger_width_m * PX_PER_M
    thick = coarse_open(m, radius_px, cell_px)
    assert thick.dtype == np.uint8 and thick.shape == m.shape
    assert not (thick > m).any()
    cu, cv = CENTRE
    assert thick[cv - R_PX - 60 : cv - R_PX - 10, cu - 32 : cu + 32].sum() == 0  # fingers
    inner = np.zeros_like(m)
    cv2.circle(inner, CENTRE, R_PX - int(np.ceil(cell_px)) - 1, 1, -1)
    assert thick[inner > 0].all()


def test_neighbour_counts_are_those_of_a_ball_query():
    from scipy.spatial import cKDTree

    pts = np.random.default_rng(3).uniform(0, 0.1, (800, 3))
    tree = cKDTree(pts)
    expect = tree.query_ball_point(pts, 0.02, return_length=True)
    assert np.array_equal(neighbour_counts(tree, len(pts), 0.02), expect)


@pytest.fixture(scope="module")
def open_hand():
    """A rendered open right hand at 0.6 m (ideal depth, no noise) through the pipeline."""
    fr = _frames("calibration", 1, 3, 0.6, 1.0, "right")[0]
    res = FramePipeline(KINECT_V1, P, "right").process(fr.depth_m)
    assert res.seg is not None and res.seg.n_clusters >= 5
    return fr, res


def test_geodesics_run_along_the_surface_no_shorter_than_straight_lines(open_hand):
    fr, res = open_hand
    g = geodesic_graph(res.pre, res.seg, P)
    pts = res.seg.points
    fingers = res.seg.cluster >= 0
    assert np.isfinite(g.geo[fingers]).all()  # every finger point reachable from the palm
    straight = np.linalg.norm(pts - pts[g.source], axis=1)
    ok = np.isfinite(g.geo)
    assert (g.geo[ok] >= straight[ok] - 1e-9).all()
    # on a flat open hand a geodesic is at most the 8-neighbour grid's detour longer
    assert np.median(g.geo[fingers] / np.maximum(straight[fingers], 1e-9)) < 1.1


def test_the_maxima_are_the_five_fingertips(open_hand):
    fr, res = open_hand
    g = geodesic_graph(res.pre, res.seg, P)
    nodes, head_on = geodesic_maxima(res.seg.points, res.seg.cluster, g, P)
    assert len(nodes) == res.seg.n_clusters and (head_on < 0).all()
    tips = fr.truth["fingertips"]
    nearest = np.linalg.norm(res.seg.points[nodes][:, None] - tips[None], axis=2).min(axis=1)
    assert (nearest < 0.015).all()  # each maximum at a fingertip (surface vs joint)


def test_two_fingers_in_one_cluster_are_split_in_two(open_hand):
    """The index and middle fingers' clusters merged into one: the split finds the second."""
    fr, res = open_hand
    pts = res.seg.points
    g = geodesic_graph(res.pre, res.seg, P)
    nodes, _ = geodesic_maxima(pts, res.seg.cluster, g, P)
    tips = fr.truth["fingertips"]
    which = [int(np.argmin(np.linalg.norm(pts[nodes] - t, axis=1))) for t in tips[[1, 2]]]
    a, b = (int(res.seg.cluster[nodes[k]]) for k in which)
    merged = np.where(res.seg.cluster == b, a, res.seg.cluster)
    one, _ = geodesic_maxima(pts, merged, g, P)  # the same surface graph, other clusters
    assert len(one) == len(nodes) - 1
    min_far = max(P.min_tip_palm_distance_m, P.min_tip_palm_ratio * res.pre.palm_radius_m)
    cand = split_touching(pts, merged, g, one, res.pre.palm_surface, min_far, P)
    assert len(cand.nodes) == len(nodes)
    found = pts[np.array(cand.nodes)]
    assert all(np.linalg.norm(found - tips[f], axis=1).min() < 0.015 for f in (1, 2))


def test_the_rejection_drops_a_candidate_near_the_palm_and_keeps_the_farthest_first(open_hand):
    fr, res = open_hand
    pts = res.seg.points
    g = geodesic_graph(res.pre, res.seg, P)
    nodes, _ = geodesic_maxima(pts, res.seg.cluster, g, P)
    palm = res.pre.palm_surface
    near_palm = int(np.argmin(np.linalg.norm(pts - palm, axis=1)))
    all_nodes = [*map(int, nodes), near_palm]
    paths = [np.array([n, g.source]) for n in all_nodes]
    cand = Candidates(all_nodes, paths, {}, {})
    min_far = max(P.min_tip_palm_distance_m, P.min_tip_palm_ratio * res.pre.palm_radius_m)
    kept = reject_candidates(pts, g.geo, cand, palm, min_far, P)
    assert len(all_nodes) - 1 not in kept
    assert len(kept) == len(nodes)
    assert np.all(np.diff(g.geo[np.array(all_nodes)[kept]]) <= 0)  # farthest first
