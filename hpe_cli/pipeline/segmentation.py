"""Finger segmentation (§2.2): neighbour-count filter, palm distance/plane filter, clustering."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hpe_cli.core.camera import Camera
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import Preprocessed


@dataclass
class Segmentation:
    """The hand cloud and its finger clusters.

    `points` (N, 3) m and `pixels` (N, 2) full-image (u, v) of the subsampled hand;
    `cluster` (N,) the finger cluster of each point, −1 for palm points;
    `n_clusters`; `palm_normal` (3,) unit, pointing toward the camera; `spacing_m`.
    """

    points: np.ndarray
    pixels: np.ndarray
    cluster: np.ndarray
    n_clusters: int
    palm_normal: np.ndarray
    spacing_m: float
    tree: object


def hand_cloud(pre: Preprocessed, camera: Camera, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Subsample the hand's valid pixels on a grid of about `point_spacing_m`."""
    z = pre.palm_surface[2]
    stride = max(1, int(round(params.point_spacing_m * camera.fx / z)))
    u0, v0 = pre.roi[0], pre.roi[1]
    sel = pre.mask[::stride, ::stride] & (pre.depth[::stride, ::stride] > 0)
    vs, us = np.nonzero(sel)
    vs, us = vs * stride, us * stride
    zz = pre.depth[vs, us].astype(np.float64)
    pix = np.stack([us + u0, vs + v0], axis=1).astype(np.float64)
    return camera.unproject(pix[:, 0], pix[:, 1], zz), pix


def neighbour_counts(tree, n: int, radius_m: float) -> np.ndarray:
    """How many of the `n` points of `tree` (a cKDTree) lie within `radius_m` of each, itself
    included: every pair within the radius counted once for each of its points (one pass over
    the pairs, about twice as fast as a ball query per point)."""
    pairs = tree.query_pairs(radius_m, output_type="ndarray")
    return np.bincount(pairs.ravel(), minlength=n) + 1


def palm_plane(
    points: np.ndarray, tolerance_m: float, samples: int
) -> tuple[np.ndarray, np.ndarray]:
    """The palm's plane through `points` (N, 3) m, N ≥ 3: its unit normal (either sign) and a
    point on it.

    RANSAC (Fischler & Bolles 1981): of `samples` planes through three of the points, the one
    that most points lie within `tolerance_m` of, refined by least squares (PCA) over those.
    The points around the palm centre include fingers curled in front of the palm and the
    thumb; a least-squares plane through all of them tilts toward those (by 15–40° in a
    pointing hand or a fist), the largest flat patch does not. Deterministic: the samples
    are drawn with a fixed seed."""
    pts = np.asarray(points, dtype=np.float64)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(pts), size=(samples, 3))
    a = pts[idx[:, 0]]
    n = np.cross(pts[idx[:, 1]] - a, pts[idx[:, 2]] - a)
    ln = np.linalg.norm(n, axis=1)
    ok = ln > 1e-9
    inliers = np.ones(len(pts), dtype=bool)
    if ok.any():
        n, a = n[ok] / ln[ok, None], a[ok]
        dist = np.abs(pts @ n.T - (a * n).sum(axis=1))  # (N, S)
        inliers = dist[:, int(np.argmax((dist < tolerance_m).sum(axis=0)))] < tolerance_m
        if inliers.sum() < 3:
            inliers[:] = True
    sel = pts[inliers]
    origin = sel.mean(axis=0)
    q = sel - origin
    return np.linalg.eigh(q.T @ q)[1][:, 0], origin


def segment(pre: Preprocessed, camera: Camera, params: Params) -> Segmentation | None:
    """Split the hand cloud into finger clusters and palm points; None if it has fewer than
    `min_hand_points` points."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pts, pix = hand_cloud(pre, camera, params)
    if len(pts) < params.min_hand_points:
        return None
    tree = cKDTree(pts)
    # 1. points with fewer neighbours than the average lie on narrow parts (fingers, rims)
    counts = neighbour_counts(tree, len(pts), params.neighbour_radius_m)
    narrow = counts < counts.mean()
    # 2. … and far from the palm centre or from the palm's plane, oriented as the palm's
    # largest flat patch (fingers folded in front of it tilt a least-squares plane) through
    # the mean of the points around the palm centre
    c = pre.palm_surface
    dc = np.linalg.norm(pts - c, axis=1)
    core = pts[dc < pre.palm_radius_m]
    if len(core) >= 3:
        normal, _ = palm_plane(core, params.palm_plane_tolerance_m, params.palm_plane_samples)
        origin = core.mean(axis=0)
    else:
        normal, origin = np.array([0.0, 0.0, -1.0]), c
    if normal @ (-origin) < 0:
        normal = -normal  # toward the camera
    dplane = np.abs((pts - origin) @ normal)
    finger = narrow & (
        (dc > params.palm_distance_ratio * pre.palm_radius_m)
        | (dplane > params.palm_plane_distance_m)
    )
    # 3. euclidean clustering of the finger points
    cluster = np.full(len(pts), -1, dtype=np.int32)
    idx = np.nonzero(finger)[0]
    n_clusters = 0
    if len(idx):
        ftree = cKDTree(pts[idx])
        pairs = ftree.query_pairs(params.cluster_tolerance_m, output_type="ndarray")
        g = coo_matrix(
            (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(idx), len(idx))
        )
        _, lab = connected_components(g, directed=False)
        sizes = np.bincount(lab)
        good = (sizes >= params.min_cluster_points) & (sizes <= params.max_cluster_points)
        remap = np.full(len(sizes), -1, dtype=np.int32)
        remap[good] = np.arange(int(good.sum()), dtype=np.int32)
        cluster[idx] = remap[lab]
        n_clusters = int(good.sum())
    spacing = params.point_spacing_m
    return Segmentation(pts, pix, cluster, n_clusters, normal, spacing, tree)
