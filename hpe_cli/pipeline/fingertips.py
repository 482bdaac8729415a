"""Fingertip detection (§2.3): geodesic maxima of the finger clusters, centred paths."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hpe_cli.core.camera import Camera, push_along_rays
from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import Preprocessed, surface_depth
from hpe_cli.pipeline.segmentation import Segmentation


@dataclass
class Fingertips:
    """Fingertip candidates, farthest (geodesic) first.

    `tips` (K, 3) m: the tip joint estimate (the centre of the fingertip's rounded end);
    `extremity` (K, 3) m: the geodesic maximum on the surface; `geodesic_m` (K,);
    `cluster` (K,) the finger cluster of each; `paths`: K arrays (M, 3) m, the centred
    geodesic path from the tip to the palm centre, moved from the visible surface onto the
    finger's axis ((2/π) × the finger's radius along the viewing rays, see Params).
    `labels` (N,): the segmentation's clusters with those of two touching fingers split in
    two (None: unchanged).
    `radius_m` (K,): each fingertip's measured radius (NaN where not measured).
    """

    tips: np.ndarray
    extremity: np.ndarray
    geodesic_m: np.ndarray
    cluster: np.ndarray
    paths: list[np.ndarray]
    labels: np.ndarray | None = None
    radius_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @staticmethod
    def empty() -> Fingertips:
        z = np.zeros((0, 3))
        return Fingertips(z, z, np.zeros(0), np.zeros(0, dtype=np.int32), [])


def _nearest_pixel(pix: np.ndarray, target: np.ndarray) -> int:
    return int(np.argmin(np.sum((pix - target) ** 2, axis=1)))


@dataclass
class GeodesicGraph:
    """Geodesic distances over the hand's surface graph (§2.3) from `source` (the palm
    centre's node, else the carpus's): `geo` (N,) m (inf: unreachable), `pred` (N,) each
    node's predecessor on its shortest path, `bridged` the finger clusters joined to the
    source's component by a bridge (a finger cut off by a depth jump)."""

    geo: np.ndarray
    pred: np.ndarray
    source: int
    bridged: set[int]


def geodesic_graph(pre: Preprocessed, seg: Segmentation, params: Params) -> GeodesicGraph:
    """The graph (§2.3): each hand point joined to its `knn` nearest by edges shorter than
    `edge_max_m` (τ); every finger cluster outside the carpus's component K_c bridged to it
    by its shortest edge; Dijkstra's distances from the palm centre (the carpus when the
    palm centre is not in K_c)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra
    from scipy.spatial import cKDTree

    pts, n = seg.points, len(seg.points)
    k = min(params.knn + 1, n)
    dist, ind = seg.tree.query(pts, k=k)
    dist, ind = dist[:, 1:], ind[:, 1:]
    keep = np.isfinite(dist) & (dist < params.edge_max_m)
    rows = np.repeat(np.arange(n), k - 1)[keep.ravel()]
    cols, w = ind.ravel()[keep.ravel()], dist.ravel()[keep.ravel()]
    graph = coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()
    _, comp = connected_components(graph, directed=False)
    carpus_node = _nearest_pixel(seg.pixels, pre.carpus_px)
    palm_node = _nearest_pixel(seg.pixels, pre.palm_px)
    kc = comp[carpus_node]
    source = palm_node if comp[palm_node] == kc else carpus_node
    in_kc = np.nonzero(comp == kc)[0]
    # bridge every finger cluster outside K_c with its shortest edge to K_c
    br_r, br_c, br_w = [], [], []
    for ci in range(seg.n_clusters):
        members = np.nonzero(seg.cluster == ci)[0]
        if np.any(comp[members] == kc):
            continue
        dd, jj = cKDTree(pts[members]).query(pts[in_kc])
        best = int(np.argmin(dd))
        br_r.append(in_kc[best])
        br_c.append(members[jj[best]])
        br_w.append(max(float(dd[best]), 1e-6))
    if br_r:
        rows = np.concatenate([rows, br_r]).astype(np.int64)
        cols = np.concatenate([cols, br_c]).astype(np.int64)
        w = np.concatenate([w, br_w])
        graph = coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()
    geo, pred = dijkstra(graph, directed=False, indices=source, return_predecessors=True)
    return GeodesicGraph(geo, pred, int(source), {int(seg.cluster[c]) for c in br_c})


def geodesic_maxima(
    pts: np.ndarray, cluster: np.ndarray, graph: GeodesicGraph, params: Params
) -> tuple[np.ndarray, np.ndarray]:
    """The maxima (§2.3): each finger cluster's point farthest from the source along the
    surface, or, for a finger pointing at the camera, its front (`_head_on_tips`). Returns
    the nodes (K,) and, per node, the front node that replaced its maximum (−1: none)."""
    geo = graph.geo
    ok = (cluster >= 0) & np.isfinite(geo)
    if not ok.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    g = np.where(ok, geo, -np.inf)
    order = np.lexsort((g, cluster))  # by cluster, then distance: the last of a run is its max
    lab_sorted = cluster[order]
    last = np.nonzero(np.diff(np.append(lab_sorted, lab_sorted[-1] + 1)))[0]
    tip_nodes = order[last]
    tip_nodes = tip_nodes[(cluster[tip_nodes] >= 0) & np.isfinite(geo[tip_nodes])]
    head_on = _head_on_tips(pts, cluster, geo, tip_nodes, graph.bridged, params)
    return np.where(head_on >= 0, head_on, tip_nodes), head_on


@dataclass
class Candidates:
    """Fingertip candidates: `nodes` and their node `paths` to the source; `parts` the
    points of a split cluster that went to a candidate found by the split (candidate index →
    nodes); `axes` the centred paths computed on the way (candidate index → (M, 3) m)."""

    nodes: list[int]
    paths: list[np.ndarray]
    parts: dict[int, np.ndarray]
    axes: dict[int, np.ndarray]


def split_touching(
    pts: np.ndarray,
    cluster: np.ndarray,
    graph: GeodesicGraph,
    tip_nodes: np.ndarray,
    palm: np.ndarray,
    min_far_m: float,
    params: Params,
) -> Candidates:
    """The split (§2.3): fingers that touch (at their bases, widened by the sensor) form one
    cluster with a second geodesic maximum away from the first one's finger. Each candidate
    at least `min_far_m` from the `palm` point (m) has its cluster's points farther than
    `finger_separation_m` from its centred path looked at: a part wide enough for a finger,
    whose farthest point lies out of the palm and whose path runs `min_finger_length_m` on
    its own, is a second finger; at most `max_cluster_splits` rounds."""
    from scipy.spatial import cKDTree

    geo, pred, source = graph.geo, graph.pred, graph.source
    ok = (cluster >= 0) & np.isfinite(geo)
    paths_idx = _walk(pred, tip_nodes, source)
    nodes, paths_idx = list(tip_nodes), list(paths_idx)
    parts: dict[int, np.ndarray] = {}
    axes: dict[int, np.ndarray] = {}
    far0 = np.linalg.norm(pts[tip_nodes] - palm, axis=1)
    work = [
        (i, paths_idx[i], np.nonzero((cluster == cluster[t]) & ok)[0])
        for i, t in enumerate(tip_nodes)
        if far0[i] >= min_far_m
    ]
    for _ in range(params.max_cluster_splits):
        nxt = []
        for i, path, members in work:
            axis = _centre(pts[path], pts[members], params)
            if i < len(tip_nodes):
                axes[i] = axis
            if len(members) < 2 * params.min_cluster_points:
                continue
            dd, _ = cKDTree(axis).query(pts[members])
            beyond = dd > params.finger_separation_m
            rest = members[beyond]
            if len(rest) < params.min_cluster_points:
                continue
            # a second finger, not a sliver along the first one's edge: at least a finger
            # radius of it lies beyond the separation
            width = np.percentile(dd[beyond], params.split_width_percentile)
            if width - params.finger_separation_m < params.finger_radius_m:
                continue
            t2 = int(rest[np.argmax(geo[rest])])
            if np.linalg.norm(pts[t2] - palm) < min_far_m:
                continue
            p2 = _walk(pred, np.array([t2]), source)[0]
            if _branch_length(pts, p2, axis, cluster, params) < params.min_finger_length_m:
                continue
            parts[len(nodes)] = rest
            nxt.append((len(nodes), p2, rest))
            nodes.append(t2)
            paths_idx.append(p2)
        work = nxt
    return Candidates(nodes, paths_idx, parts, axes)


def reject_candidates(
    pts: np.ndarray,
    geo: np.ndarray,
    cand: Candidates,
    palm: np.ndarray,
    min_far_m: float,
    params: Params,
) -> np.ndarray:
    """The rejection (§2.3): the indices into `cand` of the fingertips kept, farthest
    (geodesic) first, at most `max_tips`. A fingertip lies at least `min_far_m` from the
    `palm` point (knuckles do not); and one finger has one tip: the curled tip of a finger
    pointing at the camera is often a patch of its own in front of the rest of the finger (a
    depth jump), and the finger's PIP knuckle behind it a geodesic maximum of its own, so a
    candidate that lies on the path of a nearer one, within the middle and distal phalanges'
    length of it, is that finger's knuckle (`_on_tip_patch`)."""
    nodes = np.array(cand.nodes, dtype=np.int64)
    if not len(nodes):
        return np.zeros(0, dtype=np.int64)
    good = np.nonzero(np.linalg.norm(pts[nodes] - palm, axis=1) >= min_far_m)[0]
    taken: list[int] = []
    for a in good[np.argsort(-geo[nodes[good]])]:
        if not any(_on_tip_patch(pts, nodes[a], cand.paths[b], params) for b in taken):
            taken.append(int(a))
    return np.array(taken[: params.max_tips], dtype=np.int64)


def find_fingertips(
    pre: Preprocessed, seg: Segmentation, camera: Camera, params: Params
) -> Fingertips:
    """Geodesic maxima from the palm centre in each finger cluster, with centred paths:
    the graph, the maxima, the split of touching fingers, the rejection of knuckles (§2.3),
    then each kept tip's joint (`_tip_joint`) and its path moved onto the finger's axis."""
    pts = seg.points
    if seg.n_clusters == 0:
        return Fingertips.empty()
    graph = geodesic_graph(pre, seg, params)
    geo = graph.geo
    tip_nodes, head_on = geodesic_maxima(pts, seg.cluster, graph, params)
    if not len(tip_nodes):
        return Fingertips.empty()
    c, r = pre.palm_surface, pre.palm_radius_m
    min_far = max(params.min_tip_palm_distance_m, params.min_tip_palm_ratio * r)
    cand = split_touching(pts, seg.cluster, graph, tip_nodes, c, min_far, params)
    ids = reject_candidates(pts, geo, cand, c, min_far, params)
    if not len(ids):
        return Fingertips.empty()
    nodes, parts, axes = cand.nodes, cand.parts, cand.axes
    tip_nodes = np.array(nodes, dtype=np.int64)[ids]
    paths_idx = [cand.paths[a] for a in ids]
    lab = seg.cluster
    if any(int(i) in parts for i in ids):
        lab = lab.copy()
        n_lab = seg.n_clusters
        for i in sorted(int(i) for i in ids if int(i) in parts):
            lab[parts[i]] = n_lab  # the second finger's part of the cluster
            n_lab += 1
    split_clusters = {int(seg.cluster[nodes[i]]) for i in ids if int(i) in parts}
    paths, tips, radii = [], [], []
    for i, t, path in zip(ids, tip_nodes, paths_idx, strict=True):
        if int(i) in axes and int(seg.cluster[t]) not in split_clusters:
            cpath = axes[int(i)]  # centred already, on the same cluster
        else:
            members = np.nonzero(lab == lab[t])[0]
            cpath = _centre(pts[path], pts[members], params)
        cpath = push_along_rays(cpath, params.finger_axis_offset_m)
        paths.append(cpath)
        if i < len(head_on) and head_on[i] >= 0:  # its front, one radius behind
            tip, radius = push_along_rays(pts[t], params.finger_radius_m), float("nan")
        else:
            tip, radius = _tip_joint(pre, camera, seg.pixels[t], cpath, params)
        # the bone axis lies (2/π)·r behind the centroid of the visible half of a finger of
        # radius r; the proximal bones are `finger_taper` × the fingertip's radius
        r_axis = params.finger_taper * (params.finger_radius_m if np.isnan(radius) else radius)
        extra = 2.0 / np.pi * r_axis - params.finger_axis_offset_m
        if extra > 0:
            paths[-1] = push_along_rays(cpath, extra)
        tips.append(tip)
        radii.append(radius)
    split = None if lab is seg.cluster else lab
    return Fingertips(
        np.array(tips),
        pts[tip_nodes],
        geo[tip_nodes],
        lab[tip_nodes].astype(np.int32),
        paths,
        split,
        np.array(radii, dtype=np.float64),
    )


def _head_on_tips(
    pts: np.ndarray,
    lab: np.ndarray,
    geo: np.ndarray,
    tip_nodes: np.ndarray,
    bridged: set[int],
    params: Params,
) -> np.ndarray:
    """Per candidate, the node of its tip if the finger points at the camera, else −1.

    A finger curled toward the camera shows its end as a patch of its own, cut off from the
    hand by the depth jump (so bridged). The geodesic maximum of such a patch lies on its rim;
    the tip is its point nearest the camera when that is more than a finger radius nearer
    than the rim and within a fingertip's length of it along the surface (the nearest point
    of a whole finger inclined away from the camera is its base, farther back)."""
    out = np.full(len(tip_nodes), -1, dtype=np.int64)
    rng = np.linalg.norm(pts, axis=1)
    for i, t in enumerate(tip_nodes):
        if int(lab[t]) not in bridged:
            continue
        mem = np.nonzero((lab == lab[t]) & np.isfinite(geo))[0]
        front = int(mem[np.argmin(rng[mem])])
        if (
            rng[t] - rng[front] > params.finger_radius_m
            and geo[t] - geo[front] <= params.tip_patch_length_m
        ):
            out[i] = front
    return out


def _branch_length(
    pts: np.ndarray, path: np.ndarray, axis: np.ndarray, cluster: np.ndarray, params: Params
) -> float:
    """Arc length of `path` from its start until it leaves the finger points or comes within
    `finger_separation_m` of the other finger's `axis`: how far the branch sticks out."""
    from scipy.spatial import cKDTree

    p = pts[path]
    dd, _ = cKDTree(axis).query(p)
    stop = (dd <= params.finger_separation_m) | (cluster[path] < 0)
    end = int(np.argmax(stop)) if stop.any() else len(path) - 1
    return float(np.sum(np.linalg.norm(np.diff(p[: end + 1], axis=0), axis=1)))


def _on_tip_patch(pts: np.ndarray, node: int, path: np.ndarray, params: Params) -> bool:
    """Whether point `node` lies on `path` (node indices into `pts` (N, 3) m) within
    `knuckle_path_length_m` of its start (along the path: a PIP knuckle's distance from the
    tip) and at least a finger's thickness (2 × `finger_radius_m`) behind it, seen from the
    camera."""
    p = pts[path]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    near = arc <= params.knuckle_path_length_m
    hit = np.linalg.norm(p[near] - pts[node], axis=1) < params.centering_radius_m
    return bool(hit.any()) and np.linalg.norm(pts[node]) - np.linalg.norm(p[0]) >= (
        2 * params.finger_radius_m
    )


def _walk(pred: np.ndarray, starts: np.ndarray, source: int) -> list[np.ndarray]:
    """Node paths from each start back to the source, all starts advanced together."""
    cur = starts.copy()
    steps = [cur.copy()]
    alive = cur != source
    while alive.any():
        nxt = np.where(alive, pred[cur], cur)
        alive &= nxt >= 0
        cur = np.where(alive, nxt, cur)
        steps.append(cur.copy())
        alive &= cur != source
    hops = np.stack(steps, axis=1)
    out = []
    for row in hops:
        end = int(np.argmax(row == source)) if np.any(row == source) else len(row) - 1
        out.append(row[: end + 1])
    return out


def _centre(path: np.ndarray, cluster: np.ndarray, params: Params) -> np.ndarray:
    """The paper's path centring: each point of `path` (M, 3) m → centroid of the `cluster`
    points (N, 3) m within `centering_radius_m`, at most the `centering_max_points` nearest."""
    from scipy.spatial import cKDTree

    k = min(params.centering_max_points, len(cluster))
    d, j = cKDTree(cluster).query(path, k=k, distance_upper_bound=params.centering_radius_m)
    d, j = d.reshape(len(path), k), j.reshape(len(path), k)
    hit = np.isfinite(d)
    jj = np.where(hit, j, 0)
    cnt = hit.sum(axis=1)
    s = np.sum(cluster[jj] * hit[..., None], axis=1)
    out = path.copy()
    has = cnt > 0
    out[has] = s[has] / cnt[has, None]
    return out


def _tip_joint(
    pre: Preprocessed, camera: Camera, tip_px: np.ndarray, axis_path: np.ndarray, params: Params
) -> tuple[np.ndarray, float]:
    """The tip joint (m) and the fingertip's radius (m; NaN where it cannot be measured).

    The tip joint is the centre of the fingertip's rounded end: one radius back from the
    finger's extremity along its axis (the direction over `tip_axis_length_m` of the centred
    path `axis_path` (M, 3) m), and one radius behind the visible surface there (the
    extremity's own depth is not used: at the rim of the rounded end the surface turns away
    from the camera). That surface's depth is the median within `tip_cap_window_px` of the
    centre's pixel, of the hand pixels at most `tip_cap_front_ratio` radii in front of the
    extremity; deeper than `tip_cap_behind_ratio` radii behind it, the cap is not seen in
    profile and the centre stays one radius back along the axis.

    The radius is half the silhouette's width across the finger at the centre, within
    `min_finger_radius_m` … `max_finger_radius_m`, searched out to
    `finger_width_search_ratio` × `finger_radius_m` on each side; `finger_radius_m` where
    the silhouette runs on at both sides (touching fingers).

    `tip_px` (full-image pixel) is the subsampled extremity; it lies up to a grid step inside
    the finger's end: the extremity is the farthest full-resolution pixel along the finger's
    image direction among the hand pixels near it in 3D, plus half a pixel to the
    silhouette's edge."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(axis_path, axis=0), axis=1))])
    back = axis_path[min(int(np.searchsorted(arc, params.tip_axis_length_m)), len(axis_path) - 1)]
    axis = axis_path[0] - back
    nrm = np.linalg.norm(axis)
    if nrm < 1e-6:
        return axis_path[0].copy(), float("nan")
    axis /= nrm
    off = np.array(pre.roi[:2], dtype=np.float64)
    ext_px, z, d_img = _extremity(pre, camera, tip_px, axis_path[0], back, params)
    ext = camera.unproject(ext_px[0] + off[0], ext_px[1] + off[1], z)
    r0 = params.finger_radius_m
    radius = float("nan")
    if d_img is not None:
        c_px = camera.project(ext - axis * r0) - off
        across = np.array([-d_img[1], d_img[0]])
        max_px = params.finger_width_search_ratio * r0 * camera.fx / z
        half = _half_width_px(pre.mask, c_px, across, max_px)
        radius = float(
            np.clip(half * z / camera.fx, params.min_finger_radius_m, params.max_finger_radius_m)
        )
    r_m = r0 if np.isnan(radius) else radius
    centre = ext - axis * r_m
    c_px = camera.project(centre) - off
    h, w = pre.mask.shape
    a, b = int(round(c_px[0])), int(round(c_px[1]))
    if not (0 <= a < w and 0 <= b < h):
        return centre, radius
    # the cap's surface; a surface far in front of the extremity is another finger's
    front = z - params.tip_cap_front_ratio * r_m
    z_s = surface_depth(pre.depth, pre.mask, c_px, params.tip_cap_window_px, front)
    if np.isnan(z_s):
        return centre, radius
    # the cap's visible front lies before its rim, never behind it: a deeper surface there is
    # a finger curled toward the camera (its tip not in profile) or the palm past it
    if z_s > z + params.tip_cap_behind_ratio * r_m:
        return centre, radius
    surface = camera.unproject(c_px[0] + off[0], c_px[1] + off[1], z_s)
    return push_along_rays(surface, r_m), radius


def _extremity(
    pre: Preprocessed,
    camera: Camera,
    tip_px: np.ndarray,
    start: np.ndarray,
    back: np.ndarray,
    params: Params,
) -> tuple[np.ndarray, float, np.ndarray | None]:
    """The finger's extremity at full resolution: ROI pixel (u, v), its depth (m) and the
    finger's unit image direction (None when the finger points at the camera: the direction
    from `back` to `start` (m) is shorter than `min_finger_image_px` in the image). It is
    looked for among the hand pixels within `extremity_search_ratio` × `point_spacing_m` (3D)
    of the subsampled extremity `tip_px` (full-image pixel)."""
    h, w = pre.mask.shape
    cu, cv = int(tip_px[0]) - pre.roi[0], int(tip_px[1]) - pre.roi[1]
    z = float(pre.depth[cv, cu])
    ends = camera.project(np.stack([start, back]))
    d_img = ends[0] - ends[1]
    n_img = float(np.hypot(d_img[0], d_img[1]))
    if n_img < params.min_finger_image_px:
        return np.array([cu, cv], dtype=np.float64), z, None
    d_img /= n_img
    near_m = params.extremity_search_ratio * params.point_spacing_m
    r = int(np.ceil(near_m * camera.fx / max(z, 1e-3)))
    v_lo, u_lo = max(cv - r, 0), max(cu - r, 0)
    dm = pre.depth[v_lo : min(cv + r + 1, h), u_lo : min(cu + r + 1, w)]
    vv = np.arange(v_lo, v_lo + dm.shape[0])[:, None]
    uu = np.arange(u_lo, u_lo + dm.shape[1])[None, :]
    # the window's points against the subsampled extremity (tip_px, z), camera metres
    ex = (uu + pre.roi[0] - camera.cx) * dm / camera.fx - (tip_px[0] - camera.cx) * z / camera.fx
    ey = (vv + pre.roi[1] - camera.cy) * dm / camera.fy - (tip_px[1] - camera.cy) * z / camera.fy
    ez = dm - z
    ok = pre.mask[v_lo : v_lo + dm.shape[0], u_lo : u_lo + dm.shape[1]] & (dm > 0)
    ok &= ex * ex + ey * ey + ez * ez < near_m * near_m
    if not ok.any():
        return np.array([cu, cv], dtype=np.float64), z, d_img
    along = np.where(ok, (uu - cu) * d_img[0] + (vv - cv) * d_img[1], -np.inf)
    kv, ku = np.unravel_index(int(np.argmax(along)), along.shape)
    ext = np.array([u_lo + ku, v_lo + kv], dtype=np.float64) + 0.5 * d_img
    return ext, float(dm[kv, ku]), d_img


def _half_width_px(mask: np.ndarray, c: np.ndarray, n: np.ndarray, max_px: float) -> float:
    """Half the width (px) of `mask` across pixel c along unit direction n: from the first
    pixel outside on each side, less half a pixel. With the mask running on past `max_px` on
    one side (a touching finger), the other side's distance; NaN if both do."""
    h, w = mask.shape
    k = np.arange(1, max(int(np.ceil(max_px)), 2) + 1, dtype=np.float64)
    side = []
    for sgn in (1.0, -1.0):
        q = np.rint(c[None] + sgn * k[:, None] * n[None]).astype(np.int64)
        inside = (q[:, 0] >= 0) & (q[:, 0] < w) & (q[:, 1] >= 0) & (q[:, 1] < h)
        inside[inside] = mask[q[inside, 1], q[inside, 0]]
        side.append(float(k[np.argmin(inside)]) - 0.5 if not inside.all() else np.nan)
    a, b = side
    if np.isnan(a) and np.isnan(b):
        return float("nan")
    if np.isnan(a) or np.isnan(b):
        return float(np.nanmax(side))
    return 0.5 * (a + b)
