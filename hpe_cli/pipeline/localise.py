"""Hand localisation: the nearest object of hand size, or a search near a given position.

The blob found is usually a hand with part of its arm. Where the arm leaves the blob — at the
image border, at the edge of the search window, or where the surface goes on deeper than the
depth band — the blob is cut; a hand's outline ends in depth jumps instead. The widest cut is
the arm (a finger cut by the border is narrower than a wrist), and the hand is the blob's end
farthest from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hpe_cli.core.camera import Camera
from hpe_cli.pipeline.params import Params


@dataclass
class HandLocation:
    """Rough hand position: pixel (u, v), median depth z and nearest depth z_near (m).

    `arm_px` (u, v): the middle of the widest cut where the arm leaves the blob, None when
    there is none; `free_px` (u, v): the blob point farthest from it (a fingertip or the
    knuckles), None without an arm cut. `end_by` tells what chose that end: "cut" (the arm
    leaves the blob at the other end), "fingers" (a whole arm in view: its end with the
    fingers), "nearer" (neither end has clearly more fingers: the nearer one) or "none" (a
    blob no longer than a hand). `blob`: the blob's pixels on the search grid (every
    `localise_step_px`-th pixel).
    """

    u: float
    v: float
    z: float
    z_near: float
    source: str  # "search", "tracked" or "hint"
    arm_px: np.ndarray | None = None
    free_px: np.ndarray | None = None
    end_by: str = "none"
    blob: np.ndarray | None = field(default=None, repr=False)


def localise(
    depth_m: np.ndarray,
    camera: Camera,
    params: Params,
    near: tuple[float, float, float] | None = None,
    source: str = "tracked",
) -> HandLocation | None:
    """Find the hand; `near` (u, v, z) restricts the search to a ball of
    `params.track_radius_m` around a previous or given position. None if nothing fits.

    The search runs on every `params.localise_step_px`-th pixel; (u, v) are full-image pixels,
    depths metres."""
    import cv2

    step = params.localise_step_px
    d = depth_m[::step, ::step]
    valid = (d > params.min_depth_m) & (d < params.max_depth_m)
    window = None
    if near is not None:
        u, v, z = near
        if not np.isfinite(z) or z <= 0:
            z = _depth_at(depth_m, u, v, params)
            if z is None:
                return None
        h, w = d.shape
        rad_px = params.track_radius_m * camera.fx / z / step
        vv, uu = np.ogrid[:h, :w]
        window = (uu - u / step) ** 2 + (vv - v / step) ** 2 <= rad_px**2
        valid &= window & (np.abs(d - z) < params.track_radius_m)
    px_area = (step / camera.fx) * (step / camera.fy)
    for _ in range(params.max_blobs):
        if not valid.any():
            return None
        z0 = float(d[valid].min())
        band = valid & (d < z0 + params.hand_depth_band_m)
        n, labels = cv2.connectedComponents(band.astype(np.uint8), connectivity=8)
        if n <= 1:
            return None
        # the component that holds the nearest pixel
        zb = np.where(band, d, np.inf)
        k = labels.flat[int(np.argmin(zb))]
        comp = labels == k
        vs, us = np.nonzero(comp)
        zc = d[vs, us]
        z_med = float(np.median(zc))
        area = len(zc) * px_area * z_med**2
        if params.min_hand_area_m2 <= area <= params.max_hand_area_m2:
            loc = HandLocation(
                float(us.mean() * step),
                float(vs.mean() * step),
                z_med,
                float(np.percentile(zc, params.near_depth_percentile)),
                "search" if near is None else source,
            )
            loc.blob = comp
            _find_arm(loc, d, comp, us, vs, window, camera, params)
            return loc
        valid &= ~comp  # too small (noise) or too large (a body): look further
    return None


def arm_cut(
    d: np.ndarray, comp: np.ndarray, window: np.ndarray | None, max_step_m: float
) -> np.ndarray:
    """Pixels of blob `comp` whose 4-neighbour is outside the image or `window`, or lies on
    the same surface (depth within `max_step_m`) but outside the blob: where it was cut."""
    h, w = comp.shape
    out = np.ones((h + 2, w + 2), dtype=bool)  # outside the image: a cut
    inner = out[1:-1, 1:-1]
    inner[:] = False if window is None else ~window
    dp = np.zeros((h + 2, w + 2), dtype=d.dtype)
    dp[1:-1, 1:-1] = d
    cp = np.zeros((h + 2, w + 2), dtype=bool)
    cp[1:-1, 1:-1] = comp
    cut = np.zeros_like(comp)
    for dv, du in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        sl = (slice(1 + dv, h + 1 + dv), slice(1 + du, w + 1 + du))
        nd, nc, no = dp[sl], cp[sl], out[sl]
        cut |= ~nc & (no | ((nd > 0) & (np.abs(nd - d) < max_step_m)))
    return cut & comp


def _find_arm(
    loc: HandLocation,
    d: np.ndarray,
    comp: np.ndarray,
    us: np.ndarray,
    vs: np.ndarray,
    window: np.ndarray | None,
    camera: Camera,
    params: Params,
) -> None:
    """Set `loc.arm_px`, `loc.free_px` and centre (u, v) on the hand at the free end.

    `d`, `comp`, `window`, `us`, `vs` are on the search grid (every `localise_step_px`-th
    pixel); the results are full-image pixels."""
    import cv2

    step = params.localise_step_px
    m_per_px = step * loc.z / camera.fx
    cut = arm_cut(d, comp, window, params.surface_step_m).astype(np.uint8)
    n, lab, stats, cent = cv2.connectedComponentsWithStats(cut, connectivity=8)
    sizes = stats[1:, cv2.CC_STAT_AREA]
    if n > 1 and sizes.max() * m_per_px >= params.min_arm_width_m:
        a = cent[1 + int(np.argmax(sizes))]
        far = int(np.argmax((us - a[0]) ** 2 + (vs - a[1]) ** 2))
        f = np.array([us[far], vs[far]], dtype=np.float64)
        loc.end_by = "cut"
    else:
        # no arm cut: the whole arm is in view, or only a hand. Of the blob's two ends the
        # hand has the fingers (narrow parts an opening removes), else it is the nearer one.
        ends = _hand_end(d, comp, us, vs, m_per_px, params)
        if ends is None:
            return
        f, a, loc.end_by = ends
    reach = params.hand_reach_m / m_per_px
    near_end = (us - f[0]) ** 2 + (vs - f[1]) ** 2 <= reach**2
    loc.u = float(us[near_end].mean() * step)
    loc.v = float(vs[near_end].mean() * step)
    loc.arm_px = a * step
    loc.free_px = f * step


def _hand_end(
    d: np.ndarray,
    comp: np.ndarray,
    us: np.ndarray,
    vs: np.ndarray,
    m_per_px: float,
    params: Params,
) -> tuple[np.ndarray, np.ndarray, str] | None:
    """(hand end, arm end) search-grid pixels of a blob with two free ends, and "fingers" or
    "nearer" for what told them apart; None if it is no longer than a hand. `m_per_px`:
    metres per search-grid pixel at the blob's depth.

    The hand end has the fingers: thin parts that an opening of `max_finger_width_m` removes,
    counted within `hand_end_region_ratio` × `hand_reach_m` of each end; when neither end has
    clearly more, the nearer end is the hand's."""
    import cv2

    cu, cv_ = us.mean(), vs.mean()
    i = int(np.argmax((us - cu) ** 2 + (vs - cv_) ** 2))
    j = int(np.argmax((us - us[i]) ** 2 + (vs - vs[i]) ** 2))
    length = np.hypot(us[i] - us[j], vs[i] - vs[j])
    if length * m_per_px < params.hand_reach_m:
        return None  # a hand and little else: no arm to tell from it
    r = max(1, int(round(0.5 * params.max_finger_width_m / m_per_px)))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    opened = cv2.morphologyEx(comp.astype(np.uint8), cv2.MORPH_OPEN, disc).astype(bool)
    thin = (comp & ~opened)[vs, us]
    half = params.hand_end_region_ratio * params.hand_reach_m / m_per_px
    score, depth = [], []
    for k in (i, j):
        near = (us - us[k]) ** 2 + (vs - vs[k]) ** 2 <= half**2
        score.append(int(np.sum(thin & near)))
        depth.append(float(np.median(d[vs[near], us[near]])))
    pi, pj = np.array([us[i], vs[i]], float), np.array([us[j], vs[j]], float)
    ratio, margin = params.hand_end_ratio, params.hand_end_margin
    if score[0] >= ratio * score[1] + margin:
        return pi, pj, "fingers"
    if score[1] >= ratio * score[0] + margin:
        return pj, pi, "fingers"
    return (pi, pj, "nearer") if depth[0] <= depth[1] else (pj, pi, "nearer")


def _depth_at(depth_m: np.ndarray, u: float, v: float, params: Params) -> float | None:
    """Median valid depth (m) within `hint_depth_window_px` of full-image pixel (u, v), None
    if there is none."""
    h, w = depth_m.shape
    ui, vi = int(round(u)), int(round(v))
    r = params.hint_depth_window_px
    win = depth_m[max(vi - r, 0) : min(vi + r + 1, h), max(ui - r, 0) : min(ui + r + 1, w)]
    ok = win[(win > params.min_depth_m) & (win < params.max_depth_m)]
    return float(np.median(ok)) if ok.size else None
