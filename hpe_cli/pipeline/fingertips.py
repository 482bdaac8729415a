"""Fingertip detection (§2.3): geodesic maxima of the finger clusters, centred paths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hpe_cli.pipeline.params import Params
from hpe_cli.pipeline.preprocess import Preprocessed
from hpe_cli.pipeline.segmentation import Segmentation


@dataclass
class Fingertips:
    """Fingertip candidates, farthest (geodesic) first.

    `tips` (K, 3) m: the tip joint estimate (one finger radius inside the extremity);
    `extremity` (K, 3) m: the geodesic maximum on the surface; `geodesic_m` (K,);
    `cluster` (K,) the finger cluster of each; `paths`: K arrays (M, 3) m, the centred
    geodesic path from the tip to the palm centre. `labels` (N,): the segmentation's
    clusters with those of two touching fingers split in two (None: unchanged).
    """

    tips: np.ndarray
    extremity: np.ndarray
    geodesic_m: np.ndarray
    cluster: np.ndarray
    paths: list[np.ndarray]
    labels: np.ndarray | None = None

    @staticmethod
    def empty() -> Fingertips:
        z = np.zeros((0, 3))
        return Fingertips(z, z, np.zeros(0), np.zeros(0, dtype=np.int32), [])


def _nearest_pixel(pix: np.ndarray, target: np.ndarray) -> int:
    return int(np.argmin(np.sum((pix - target) ** 2, axis=1)))


def find_fingertips(pre: Preprocessed, seg: Segmentation, params: Params) -> Fingertips:
    """Geodesic maxima from the palm centre in each finger cluster, with centred paths."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra
    from scipy.spatial import cKDTree

    pts, n = seg.points, len(seg.points)
    if seg.n_clusters == 0:
        return Fingertips.empty()
    k = min(params.knn + 1, n)
    dist, ind = seg.tree.query(pts, k=k)
    dist, ind = dist[:, 1:], ind[:, 1:]
    keep = np.isfinite(dist) & (dist < params.edge_max_m)
    rows = np.repeat(np.arange(n), k - 1)[keep.ravel()]
    cols, w = ind.ravel()[keep.ravel()], dist.ravel()[keep.ravel()]
    _, comp = connected_components(coo_matrix((w, (rows, cols)), shape=(n, n)), directed=False)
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
    rows = np.concatenate([rows, br_r]).astype(np.int64)
    cols = np.concatenate([cols, br_c]).astype(np.int64)
    w = np.concatenate([w, br_w])
    graph = coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()
    geo, pred = dijkstra(graph, directed=False, indices=source, return_predecessors=True)
    # geodesic maximum of each cluster
    lab = seg.cluster
    ok = (lab >= 0) & np.isfinite(geo)
    if not ok.any():
        return Fingertips.empty()
    g = np.where(ok, geo, -np.inf)
    order = np.lexsort((g, lab))  # by cluster, then distance: the last of each run is its max
    lab_sorted = lab[order]
    last = np.nonzero(np.diff(np.append(lab_sorted, lab_sorted[-1] + 1)))[0]
    tip_nodes = order[last]
    tip_nodes = tip_nodes[(lab[tip_nodes] >= 0) & np.isfinite(geo[tip_nodes])]
    paths_idx = _walk(pred, tip_nodes, source)
    # fingers that touch (at their bases, widened by the sensor) form one cluster with a
    # second geodesic maximum away from the first one's finger: look for it, twice at most
    c, r = pre.palm_surface, pre.palm_radius_m
    min_far = max(params.min_tip_palm_distance_m, params.min_tip_palm_ratio * r)
    nodes, paths_idx = list(tip_nodes), list(paths_idx)
    parts: dict[int, np.ndarray] = {}  # candidate → its part of a split cluster
    axes: dict[int, np.ndarray] = {}  # first-round candidate → its centred path
    far0 = np.linalg.norm(pts[tip_nodes] - c, axis=1)
    work = [
        (i, paths_idx[i], np.nonzero((lab == lab[t]) & ok)[0])
        for i, t in enumerate(tip_nodes)
        if far0[i] >= min_far
    ]
    for _ in range(2):
        nxt = []
        for i, path, members in work:
            axis = _centre(pts[path], pts[members], params.centering_radius_m)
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
            if np.percentile(dd[beyond], 95) - params.finger_separation_m < params.finger_radius_m:
                continue
            t2 = int(rest[np.argmax(geo[rest])])
            if np.linalg.norm(pts[t2] - c) < min_far:
                continue
            p2 = _walk(pred, np.array([t2]), source)[0]
            if _branch_length(pts, p2, axis, seg.cluster, params) < params.min_finger_length_m:
                continue
            parts[len(nodes)] = rest
            nxt.append((len(nodes), p2, rest))
            nodes.append(t2)
            paths_idx.append(p2)
        work = nxt
    tip_nodes = np.array(nodes, dtype=np.int64)
    # rejection (§2.3): a fingertip lies well away from the palm centre (knuckles do not)
    far = np.linalg.norm(pts[tip_nodes] - c, axis=1)
    good = np.nonzero(far >= min_far)[0]
    if len(good) == 0:
        return Fingertips.empty()
    tip_nodes = tip_nodes[good]
    paths_idx = [paths_idx[i] for i in good]
    ids = good
    # one finger, one tip: the curled tip of a finger pointing at the camera is often a patch
    # of its own in front of the rest of the finger (a depth jump). A candidate that lies on
    # the path of a nearer one, within a fingertip's length of it, is that finger's middle.
    order = np.argsort(-geo[tip_nodes])
    taken: list[int] = []
    for a in order:
        if not any(_on_tip_patch(pts, tip_nodes[a], paths_idx[b], params) for b in taken):
            taken.append(int(a))
    taken = taken[: params.max_tips]
    if not taken:
        return Fingertips.empty()
    tip_nodes = tip_nodes[taken]
    paths_idx = [paths_idx[a] for a in taken]
    lab = seg.cluster
    if any(int(i) in parts for i in ids[taken]):
        lab = lab.copy()
        n_lab = seg.n_clusters
        for i in sorted(int(i) for i in ids[taken] if int(i) in parts):
            lab[parts[i]] = n_lab  # the second finger's part of the cluster
            n_lab += 1
    split_clusters = {int(seg.cluster[nodes[i]]) for i in ids[taken] if int(i) in parts}
    paths, tips = [], []
    for i, t, path in zip(ids[taken], tip_nodes, paths_idx, strict=True):
        if int(i) in axes and int(seg.cluster[t]) not in split_clusters:
            cpath = axes[int(i)]  # centred already, on the same cluster
        else:
            members = np.nonzero(lab == lab[t])[0]
            cpath = _centre(pts[path], pts[members], params.centering_radius_m)
        paths.append(cpath)
        tips.append(_tip_joint(pts[t], cpath, params))
    split = None if lab is seg.cluster else lab
    return Fingertips(
        np.array(tips),
        pts[tip_nodes],
        geo[tip_nodes],
        lab[tip_nodes].astype(np.int32),
        paths,
        split,
    )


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
    """Whether point `node` lies on `path` within a fingertip's length of its start and at
    least a finger's thickness behind it (seen from the camera)."""
    p = pts[path]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    near = arc <= params.tip_patch_length_m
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


def _centre(path: np.ndarray, cluster: np.ndarray, radius: float, k: int = 48) -> np.ndarray:
    """The paper's path centring: each point → centroid of the cluster points within radius."""
    from scipy.spatial import cKDTree

    k = min(k, len(cluster))
    d, j = cKDTree(cluster).query(path, k=k, distance_upper_bound=radius)
    d, j = d.reshape(len(path), k), j.reshape(len(path), k)
    hit = np.isfinite(d)
    jj = np.where(hit, j, 0)
    cnt = hit.sum(axis=1)
    s = np.sum(cluster[jj] * hit[..., None], axis=1)
    out = path.copy()
    has = cnt > 0
    out[has] = s[has] / cnt[has, None]
    return out


def _tip_joint(extremity: np.ndarray, cpath: np.ndarray, params: Params) -> np.ndarray:
    """The tip joint: one finger radius back from the extremity along the finger's axis."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(cpath, axis=0), axis=1))])
    back = cpath[min(int(np.searchsorted(arc, 0.02)), len(cpath) - 1)]
    axis = cpath[0] - back
    nrm = np.linalg.norm(axis)
    if nrm < 1e-6:
        return cpath[0].copy()
    return extremity - axis / nrm * params.finger_radius_m
