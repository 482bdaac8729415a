"""Preprocessing (§2.1): ROI, depth threshold, closing, palm centre, forearm cut, carpus."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hpe_cli.core.camera import Camera, push_along_rays
from hpe_cli.pipeline.localise import HandLocation
from hpe_cli.pipeline.params import Params


@dataclass
class Preprocessed:
    """The hand in a region of interest. Pixel coordinates are full-image (u, v).

    `roi` (u0, v0, u1, v1); `mask` (ROI) the depth-thresholded hand after the forearm cut
    (not closed: the closed silhouette only places the palm circle and the forearm axis);
    `depth` (ROI) metres; palm centre as pixel, surface point and mid-plane point (m);
    `palm_radius_m`; carpus pixel and point (m); `forearm_dir` unit pixel vector.
    """

    roi: tuple[int, int, int, int]
    mask: np.ndarray
    depth: np.ndarray
    palm_px: np.ndarray
    palm_radius_px: float
    palm_radius_m: float
    palm_surface: np.ndarray
    palm_center: np.ndarray
    carpus_px: np.ndarray
    carpus: np.ndarray
    forearm_dir: np.ndarray
    z_ref: float


def surface_depth(
    depth: np.ndarray, mask: np.ndarray, uv: np.ndarray, r_px: float, min_m: float = 0.0
) -> float:
    """Median hand depth (m) within r_px (at least 1) of pixel uv (ROI coordinates), of the
    mask's pixels deeper than `min_m`; NaN where there are none."""
    h, w = depth.shape
    u, v = int(round(uv[0])), int(round(uv[1]))
    r = max(int(round(r_px)), 1)
    win = depth[max(v - r, 0) : min(v + r + 1, h), max(u - r, 0) : min(u + r + 1, w)]
    m = mask[max(v - r, 0) : min(v + r + 1, h), max(u - r, 0) : min(u + r + 1, w)]
    m = m & (win > max(min_m, 0.0))
    return float(np.median(win[m])) if m.any() else float("nan")


def _disc(radius_px: float) -> np.ndarray:
    import cv2

    r = max(1, int(round(radius_px)))
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def coarse_open(mask: np.ndarray, radius_px: float, cell_px: float) -> np.ndarray:
    """Morphological opening of binary `mask` (uint8 0/1) by a disc of `radius_px`, run on a
    grid of `cell_px` pixels (an integer decimation, by majority) and brought back to full
    resolution within the mask: the shape of the hand's thick part, not its pixel outline, at a
    cost that does not grow with the hand's size in pixels."""
    import cv2

    f = max(1, int(cell_px))
    if f == 1:
        return cv2.morphologyEx(mask, cv2.MORPH_OPEN, _disc(radius_px))
    h, w = mask.shape
    hs, ws = -(-h // f), -(-w // f)
    pad = np.zeros((hs * f, ws * f), np.uint8)
    pad[:h, :w] = mask * np.uint8(255)
    # an integer factor: INTER_AREA is the mean of each f × f block, INTER_NEAREST repeats
    small = (cv2.resize(pad, (ws, hs), interpolation=cv2.INTER_AREA) >= 128).astype(np.uint8)
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, _disc(radius_px / f))
    full = cv2.resize(opened, (ws * f, hs * f), interpolation=cv2.INTER_NEAREST)
    return full[:h, :w] & mask


def _push(camera: Camera, u: float, v: float, z: float, offset_m: float) -> np.ndarray:
    """Unproject a surface pixel and move it `offset_m` farther along its viewing ray."""
    return push_along_rays(camera.unproject(u, v, z), offset_m)


def _restrict_to_free_end(
    dt: np.ndarray, m8: np.ndarray, reach_px: float, arm: np.ndarray | None, step: int
) -> np.ndarray | None:
    """Zero the distance transform beyond `reach_px` (pixels) of the arm's free end, the
    silhouette pixel (of every `step`-th) farthest from the arm; returns that end (u, v) ROI
    pixel, None (nothing zeroed) for an empty silhouette or one that leaves no arm's border.

    A forearm is about as wide as a palm (an upper arm wider), so the palm circle is looked
    for only near the end of the silhouette opposite to where the arm leaves it: `arm` (ROI
    pixel) from the localisation, else where the silhouette crosses the ROI border.
    """
    h, w = m8.shape
    if arm is None:
        border = np.zeros_like(m8, dtype=bool)
        border[0, :] = border[-1, :] = True
        border[:, 0] = border[:, -1] = True
        by, bx = np.nonzero(border & (m8 > 0))
        if len(bx) == 0:
            return None
        arm = np.array([bx.mean(), by.mean()])
    ys, xs = np.nonzero(m8[::step, ::step])
    if len(xs) == 0:
        return None
    xs, ys = step * xs, step * ys
    far = int(np.argmax((xs - arm[0]) ** 2 + (ys - arm[1]) ** 2))
    fx, fy = int(xs[far]), int(ys[far])
    r = int(np.ceil(reach_px))
    keep = np.zeros_like(m8)
    import cv2

    cv2.circle(keep, (fx, fy), r, 1, -1)
    dt[keep == 0] = 0
    return np.array([fx, fy], dtype=np.float64)


def _restrict_to_palm_end(
    dt: np.ndarray, m8: np.ndarray, px_per_m: float, arm: np.ndarray | None, params: Params
) -> np.ndarray | None:
    """Zero the distance transform beyond `palm_reach_m` of the free end of the hand's thick
    part, what an opening `max_finger_width_m` wide leaves of the silhouette `m8`
    (`px_per_m` pixels per metre at the hand; the opening on a grid of `coarse_grid_m`).

    Extended fingers are thinner than that opening and vanish: the thick part ends at the
    finger webs of an open hand, at the curled fingers of a fist or a claw. The palm centre
    lies within a proximal phalanx and the MCP → palm-centre distance of that end, while the
    forearm, as wide as a fist (and, in a claw, wider than the palm between the gaps that
    the curled fingers leave), lies farther. Left alone when the restriction would leave no
    palm circle of `min_palm_radius_m` (a hand seen edge-on, all of it thin). Returns the
    thick part's free end (u, v) ROI pixel, None where it left `dt` alone.
    """

    radius_px = 0.5 * params.max_finger_width_m * px_per_m
    thick = coarse_open(m8, radius_px, params.coarse_grid_m * px_per_m)
    if not thick.any():
        return None
    near = dt.copy()
    end = _restrict_to_free_end(
        near, thick, params.palm_reach_m * px_per_m, arm, params.free_end_step_px
    )
    if float(near.max()) >= max(params.min_palm_radius_px, params.min_palm_radius_m * px_per_m):
        dt[...] = near
        return end
    return None


def _palm_peak(
    dt: np.ndarray, full: np.ndarray, end: np.ndarray, px_per_m: float, params: Params
) -> int:
    """Flat index into `dt` (the distance transform where the palm may lie; `full` the whole
    silhouette's, `px_per_m` pixels per metre) of the palm circle's centre: the largest
    inscribed circle, unless that lies on a forearm as wide as a fist. Then the palm is the
    other local maximum (nothing larger within `min_palm_radius_m`) nearest the hand's free
    end `end` (ROI pixel (u, v)), if it is a blob of its own: at least `palm_peak_ratio` ×
    the largest radius, its centre more than `palm_peak_separation_ratio` × that radius away,
    narrowing between the two (the least radius on the segment joining them) by at least
    `palm_waist_m` (the wrist), and no wrist behind the largest circle (no radius under
    `wrist_ratio` × its own within `wrist_search_ratio` × it, away from the free end): a
    palm has one, a forearm goes on as wide."""
    import cv2

    top_k = int(np.argmax(dt))
    top = float(dt.flat[top_k])
    # the local maxima on a grid of `coarse_grid_m` (a palm circle is far wider), the chosen
    # one then placed at full resolution
    f = max(1, int(params.coarse_grid_m * px_per_m))
    small = dt[::f, ::f]
    local = _disc(params.min_palm_radius_m * px_per_m / f)
    peaks = (small >= cv2.dilate(small, local)) & (small >= params.palm_peak_ratio * top)
    n, labels = cv2.connectedComponents((peaks & (small > 0)).astype(np.uint8), connectivity=8)
    if n <= 2:
        return top_k
    ys, xs = np.nonzero(labels)
    near = int(np.argmin((f * xs - end[0]) ** 2 + (f * ys - end[1]) ** 2))
    blob = labels == labels[ys[near], xs[near]]
    k = int(np.argmax(np.where(blob, small, -1.0)))
    h, w = dt.shape
    sv, su = divmod(k, small.shape[1])
    win = dt[max(f * sv - f, 0) : f * sv + f + 1, max(f * su - f, 0) : f * su + f + 1]
    wv, wu = divmod(int(np.argmax(win)), win.shape[1])
    other = (max(f * sv - f, 0) + wv) * w + max(f * su - f, 0) + wu
    at_top = np.array(divmod(top_k, w), dtype=np.float64)  # (v, u)
    at_other = np.array(divmod(other, w), dtype=np.float64)
    sep = float(np.linalg.norm(at_top - at_other))
    if sep <= params.palm_peak_separation_ratio * top:
        return top_k
    t = np.linspace(0.0, 1.0, max(int(np.ceil(sep)), 2))
    vv, uu = np.rint(at_top[:, None] + (at_other - at_top)[:, None] * t).astype(int)
    if float(dt[vv, uu].min()) > float(dt.flat[other]) - params.palm_waist_m * px_per_m:
        return top_k
    t = np.arange(1.0, params.wrist_search_ratio * top + 1.0)
    away = (at_top - at_other) / sep
    vv, uu = np.rint(at_top[:, None] + away[:, None] * t).astype(int)
    inside = (vv >= 0) & (vv < h) & (uu >= 0) & (uu < w)
    behind = np.zeros(len(t))  # beyond the crop: no evidence of an arm going on
    behind[inside] = full[vv[inside], uu[inside]]
    return top_k if behind.min() <= params.wrist_ratio * top else other


def _forearm_sign(
    d: np.ndarray,
    mask: np.ndarray,
    m8: np.ndarray,
    e1: np.ndarray,
    centre: tuple[int, int],
    r_px: float,
    z_ref: float,
    params: Params,
    prev_dir: np.ndarray | None,
) -> float:
    """Which way along the first principal axis `e1` (unit, pixels) the forearm lies (+1 or
    −1); `centre` and `r_px` the palm circle (ROI pixels), `z_ref` the hand's nearest depth (m).

    Evidence, strongest first: where the arm continues — silhouette pixels on the ROI border
    and neighbours up to `arm_continuation_m` deeper than the depth threshold (a finger ends
    in a depth jump, the arm goes on); then which side has several finger lobes beyond
    `finger_lobe_ratio` × the palm radius; then which side keeps pixels after an erosion that
    removes fingers; then the previous frame's direction.
    """
    import cv2

    k3 = np.ones((3, 3), np.uint8)
    ring = cv2.dilate(mask.astype(np.uint8), k3).astype(bool) & ~mask
    band_end = z_ref + params.hand_depth_band_m
    cont = ring & (d >= band_end) & (d < band_end + params.arm_continuation_m)
    border = np.zeros_like(mask)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    cont |= border & mask
    cy, cx = np.nonzero(cont)
    if len(cx) >= params.min_arm_continuation_pixels:
        proj = (cx - centre[0]) * e1[0] + (cy - centre[1]) * e1[1]
        ahead, behind = int(np.sum(proj > 0)), int(np.sum(proj < 0))
        if max(ahead, behind) >= params.forearm_side_ratio * max(min(ahead, behind), 1):
            return 1.0 if ahead > behind else -1.0
    # fingers: several lobes well beyond the palm circle; a forearm: one
    h, w = mask.shape
    vv, uu = np.ogrid[:h, :w]
    along = (uu - centre[0]) * e1[0] + (vv - centre[1]) * e1[1]
    lobes = []
    for side in (1.0, -1.0):
        part = (mask & (side * along > params.finger_lobe_ratio * r_px)).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(part, 8)
        min_area = (params.min_lobe_ratio * r_px) ** 2
        lobes.append(int(np.sum(stats[1:, cv2.CC_STAT_AREA] >= min_area)))
    if max(lobes) >= params.min_finger_lobes and min(lobes) <= 1:
        return -1.0 if lobes[0] > lobes[1] else 1.0
    eroded = cv2.erode(mask.astype(np.uint8), _disc(params.forearm_width_ratio * r_px))
    ey, ex = np.nonzero(eroded)
    e_along = (ex - centre[0]) * e1[0] + (ey - centre[1]) * e1[1]
    ahead, behind = int(np.sum(e_along > r_px)), int(np.sum(e_along < -r_px))
    if ahead != behind:
        return 1.0 if ahead > behind else -1.0
    if prev_dir is not None:
        return 1.0 if float(prev_dir @ e1) >= 0 else -1.0
    return 1.0


def preprocess(
    depth_m: np.ndarray,
    camera: Camera,
    loc: HandLocation,
    params: Params,
    prev_forearm_dir: np.ndarray | None = None,
) -> Preprocessed | None:
    """Segment the hand around `loc` and find palm centre and carpus; None if no hand.

    The region of interest is centred on the rough position first, then, if its border cuts
    the hand, once more on the palm centre that the first pass found.
    """
    res = _preprocess(depth_m, camera, loc, params, prev_forearm_dir)
    if res is None:
        return None
    if _cut_by_roi(res, depth_m.shape):
        loc2 = replace(loc, u=res.palm_px[0], v=res.palm_px[1], z=res.palm_surface[2])
        res = _preprocess(depth_m, camera, loc2, params, prev_forearm_dir) or res
    if not params.min_palm_radius_m <= res.palm_radius_m <= params.max_palm_radius_m:
        return None  # not a hand: a head, a body, a blob of noise
    return res


def _cut_by_roi(res: Preprocessed, shape: tuple[int, int]) -> bool:
    """Whether the hand (after the forearm cut) reaches a ROI border inside the image."""
    m = res.mask
    u0, v0, u1, v1 = res.roi
    h, w = shape
    return bool(
        (v0 > 0 and m[0].any())
        or (v1 < h and m[-1].any())
        or (u0 > 0 and m[:, 0].any())
        or (u1 < w and m[:, -1].any())
    )


def hand_mask(d: np.ndarray, z_ref: float, px_per_m: float, params: Params) -> np.ndarray | None:
    """The depth threshold (§2.1): the ROI's pixels (depth `d`, m) from `hand_front_margin_m`
    in front of the hand's nearest depth `z_ref` to `hand_depth_band_m` behind it, their
    largest connected part, and the parts of at least a finger's size within a projector
    shadow's width (`max_shadow_gap_m`, `px_per_m` pixels per metre) of it; None if no pixel
    is in the band."""
    import cv2

    mask = (
        (d > z_ref - params.hand_front_margin_m) & (d < z_ref + params.hand_depth_band_m) & (d > 0)
    )
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    if n <= 1:
        return None
    area = stats[:, cv2.CC_STAT_AREA]
    big = 1 + int(np.argmax(area[1:]))
    main = labels == big
    gap_px = params.max_shadow_gap_m * px_per_m
    others = area >= gap_px**2  # a finger's part, not a speck
    others[[0, big]] = False
    if others.any():
        # a finger in front of another casts the projector's shadow across it: the part
        # beyond the shadow is a component of its own, a shadow's width away
        away = cv2.distanceTransform((~main).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
        near = away <= max(1, int(round(gap_px)))
        keep = np.zeros(n, dtype=bool)
        keep[labels[near & mask]] = True
        keep &= others
        keep[big] = True
        main = keep[labels]
    return main


def palm_circle(
    m8: np.ndarray, px_per_m: float, arm: np.ndarray | None, params: Params
) -> tuple[int, int, float]:
    """The palm centre (§2.1): the maximum of the distance transform of the closed hand
    silhouette `m8` (uint8), looked for within `hand_reach_m` of the arm's free end and
    `palm_reach_m` of the hand's thick part's (`arm`: ROI pixel where the arm leaves, or
    None), or the circle nearer that end where the maximum lies on a forearm as wide as a
    fist (`_palm_peak`). Returns (u, v) ROI pixel and the inscribed radius (px)."""
    import cv2

    dt = cv2.distanceTransform(m8, cv2.DIST_L2, cv2.DIST_MASK_5)
    # a mask without any background has no finite distance (OpenCV gives about 1e38)
    np.minimum(dt, float(max(dt.shape)), out=dt)
    full = dt.copy()
    end = _restrict_to_free_end(
        dt, m8, params.hand_reach_m * px_per_m, arm, params.free_end_step_px
    )
    palm_end = _restrict_to_palm_end(dt, m8, px_per_m, arm, params)
    end = palm_end if palm_end is not None else end
    k = int(np.argmax(dt)) if end is None else _palm_peak(dt, full, end, px_per_m, params)
    pv, pu = divmod(k, dt.shape[1])
    return pu, pv, float(dt[pv, pu])


def forearm_direction(
    d: np.ndarray,
    mask: np.ndarray,
    m8: np.ndarray,
    centre: tuple[int, int],
    r_px: float,
    z_ref: float,
    arm: np.ndarray | None,
    params: Params,
    prev_dir: np.ndarray | None,
) -> np.ndarray:
    """The forearm's direction (§2.1): the first principal axis of the silhouette `m8`
    (unit, ROI pixels), pointing from the palm circle (`centre`, `r_px`) toward the forearm:
    toward `arm` (where the arm leaves the blob) when that lies beyond the circle, else by
    `_forearm_sign`'s evidence."""
    import cv2

    pu, pv = centre
    mo = cv2.moments(m8, binaryImage=True)
    cov = np.array([[mo["mu20"], mo["mu11"]], [mo["mu11"], mo["mu02"]]]) / max(mo["m00"], 1.0)
    e1 = np.linalg.eigh(cov)[1][:, 1]
    if arm is not None:
        along = (arm[0] - pu) * e1[0] + (arm[1] - pv) * e1[1]
        if abs(along) > r_px:
            return e1 if along > 0 else -e1
    return _forearm_sign(d, mask, m8, e1, centre, r_px, z_ref, params, prev_dir) * e1


def forearm_cut(
    mask: np.ndarray, centre: tuple[int, int], r_px: float, forearm: np.ndarray
) -> np.ndarray:
    """The PCA forearm cut (§2.1): the hand `mask` without what lies beyond the palm circle's
    tangent on the forearm's side (`forearm` unit ROI pixel direction)."""
    h, w = mask.shape
    vv, uu = np.ogrid[:h, :w]
    return mask & ((uu - centre[0]) * forearm[0] + (vv - centre[1]) * forearm[1] <= r_px)


def carpus_pixel(
    d: np.ndarray,
    mask: np.ndarray,
    centre: tuple[int, int],
    r_px: float,
    forearm: np.ndarray,
    window_px: int,
    default_m: float,
) -> tuple[np.ndarray, float]:
    """The carpus (§2.1): where the forearm cut meets the hand's axis, the palm circle's edge
    on the forearm's side (ROI pixel (u, v)), and its depth, the median within `window_px`
    of it (m; `default_m` where the mask has none)."""
    s = np.array(centre, dtype=np.float64) + forearm * r_px
    su, sv = int(round(s[0])), int(round(s[1]))
    win = d[
        max(sv - window_px, 0) : sv + window_px + 1, max(su - window_px, 0) : su + window_px + 1
    ]
    wm = mask[
        max(sv - window_px, 0) : sv + window_px + 1, max(su - window_px, 0) : su + window_px + 1
    ]
    return s, float(np.median(win[wm])) if wm.any() else default_m


def _preprocess(
    depth_m: np.ndarray,
    camera: Camera,
    loc: HandLocation,
    params: Params,
    prev_forearm_dir: np.ndarray | None,
) -> Preprocessed | None:
    import cv2

    h, w = depth_m.shape
    half = params.roi_half_size_m * camera.fx / loc.z
    u0, u1 = int(max(loc.u - half, 0)), int(min(loc.u + half + 1, w))
    v0, v1 = int(max(loc.v - half, 0)), int(min(loc.v + half + 1, h))
    if u1 - u0 < params.min_roi_size_px or v1 - v0 < params.min_roi_size_px:
        return None
    d = depth_m[v0:v1, u0:u1]
    z_ref = loc.z_near
    px_per_m = camera.fx / loc.z
    mask = hand_mask(d, z_ref, px_per_m, params)
    if mask is None:
        return None
    m8 = cv2.morphologyEx(
        mask.astype(np.uint8), cv2.MORPH_CLOSE, _disc(params.closing_radius_m * px_per_m)
    )
    arm = None if loc.arm_px is None else loc.arm_px - np.array([u0, v0])
    pu, pv, r_px = palm_circle(m8, px_per_m, arm, params)
    if r_px < params.min_palm_radius_px:
        return None
    # palm depth: median valid depth within palm_depth_disc_ratio × the palm radius of the centre
    vv, uu = np.ogrid[: d.shape[0], : d.shape[1]]
    disc = ((uu - pu) ** 2 + (vv - pv) ** 2 <= (params.palm_depth_disc_ratio * r_px) ** 2) & mask
    z_palm = float(np.median(d[disc])) if disc.any() else loc.z
    palm_radius_m = r_px * z_palm / camera.fx
    palm_px = np.array([pu + u0, pv + v0], dtype=np.float64)
    palm_surface = camera.unproject(palm_px[0], palm_px[1], z_palm)
    palm_center = _push(camera, palm_px[0], palm_px[1], z_palm, params.palm_depth_offset_m)
    ef = forearm_direction(d, mask, m8, (pu, pv), r_px, z_ref, arm, params, prev_forearm_dir)
    hand = forearm_cut(mask, (pu, pv), r_px, ef)
    s, z_carp = carpus_pixel(d, mask, (pu, pv), r_px, ef, params.carpus_window_px, z_palm)
    carpus_px = s + np.array([u0, v0])
    carpus = _push(camera, carpus_px[0], carpus_px[1], z_carp, params.palm_depth_offset_m)
    return Preprocessed(
        (u0, v0, u1, v1),
        hand,
        d,
        palm_px,
        r_px,
        palm_radius_m,
        palm_surface,
        palm_center,
        carpus_px,
        carpus,
        ef,
        z_ref,
    )
