"""Model calibration (§2.5): MCP joints from convexity defects, finger lengths, initial pose.

One frame gives a `FrameCalibration` (with a score in 0…1 and, if it does not qualify, the
reason); `combine` averages the best frames into a `Profile`. All positions are metres in
camera coordinates unless the name says `_hand` (the hand frame of `HandShape`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hpe_cli.core.camera import Camera, push_along_rays
from hpe_cli.model.global_pose import detected_rotation
from hpe_cli.model.hand_model import FINGERS, PHALANX_TABLE_MM, HandShape, phalanx_lengths
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile
from hpe_cli.pipeline.preprocess import surface_depth

# Proximal phalanx / (PP + MP + DP) for index…little, and PP / (PP + DP) for the thumb.
_PP_RATIO = np.concatenate(
    [
        [PHALANX_TABLE_MM[0, 1] / (PHALANX_TABLE_MM[0, 1] + PHALANX_TABLE_MM[0, 3])],
        PHALANX_TABLE_MM[1:, 1] / PHALANX_TABLE_MM[1:, 1:].sum(axis=1),
    ]
)


@dataclass
class Defect:
    """Deepest points of the finger-gap convexity defects, pixels (u, v), and depths (m)."""

    webs_px: np.ndarray  # (4, 2): thumb|index, index|middle, middle|ring, ring|little
    depth_m: np.ndarray  # (4,)
    hull_px: np.ndarray  # (H, 2) the convex hull, for drawing


@dataclass
class FrameCalibration:
    """What one frame says about the hand; `ok` if it qualifies for a profile."""

    index: int
    ok: bool
    score: float
    reason: str = ""
    mcps: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    tips: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))
    finger_lengths: np.ndarray = field(default_factory=lambda: np.full(5, np.nan))
    rotation: np.ndarray | None = None
    position: np.ndarray | None = None  # the wrist (hand-frame origin)
    palm_center: np.ndarray | None = None
    palm_radius_m: float = float("nan")
    defects: Defect | None = None
    tip_radii_m: np.ndarray = field(default_factory=lambda: np.full(5, np.nan))
    thumb_side: float = float("nan")  # +1: where a right hand's thumb is, palm to the camera
    bends_deg: np.ndarray = field(default_factory=lambda: np.full(5, np.nan))  # path bends
    thumb_reach: float = float("nan")  # thumb tip ↔ palm centre in its plane, palm radii


def find_defects(
    mask: np.ndarray,
    roi_origin: tuple[int, int],
    tips_px: np.ndarray,
    px_per_m: float,
    params: ModelParams,
) -> Defect | None:
    """The paper's convexity defects of the hand contour, one per gap between adjacent
    fingers: the deepest defect whose two hull ends lie nearest those two fingertips."""
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    cnt = max(contours, key=cv2.contourArea)
    hull = cv2.convexHull(cnt, returnPoints=False)
    if hull is None or len(hull) < 4:  # four finger gaps need four hull points
        return None
    try:
        defects = cv2.convexityDefects(cnt, hull)
    except cv2.error:
        return None
    if defects is None:
        return None
    defects = defects.reshape(-1, 4)
    off = np.asarray(roi_origin, dtype=np.float64)
    ends = cnt[defects[:, :3], 0].astype(np.float64) + off  # (D, 3, 2): start, end, far
    depth_m = defects[:, 3] / 256.0 / px_per_m  # OpenCV: pixels × 256
    near = np.linalg.norm(ends[:, :2, None, :] - tips_px[None, None], axis=-1).argmin(axis=-1)
    gap = np.where(np.abs(near[:, 0] - near[:, 1]) == 1, near.min(axis=1), -1)
    gap[depth_m < params.min_defect_depth_m] = -1
    webs = np.full((4, 2), np.nan)
    wd = np.zeros(4)
    hull_px = cnt[hull.reshape(-1), 0].astype(np.float32)
    inside_m = (
        np.array(
            [
                cv2.pointPolygonTest(hull_px, (float(t[0] - off[0]), float(t[1] - off[1])), True)
                if np.isfinite(t).all()
                else np.inf
                for t in tips_px
            ]
        )
        / px_per_m
    )
    typical = float(np.median(inside_m))  # a tip lies about a finger's radius inside
    contour_px = cnt[:, 0] + off
    seen = np.isfinite(tips_px).all(axis=1)
    near_tip = np.full(len(tips_px), -1)  # each tip's nearest contour point (index)
    if seen.any():
        dist = np.linalg.norm(contour_px[None] - tips_px[seen][:, None], axis=-1)
        near_tip[seen] = dist.argmin(axis=1)
    for g in range(4):
        hit = np.flatnonzero(gap == g)
        if hit.size:
            k = hit[np.argmax(depth_m[hit])]
            webs[g], wd[g] = ends[k, 2], depth_m[k]
        elif max(inside_m[g], inside_m[g + 1]) - typical <= params.max_tip_inside_hull_m:
            # the hull skipped one of the two tips, and only just (a stretched finger looks
            # shorter than its neighbours in a tilted or far hand; a bent one lies deep inside)
            webs[g], wd[g] = _gap_below_chord(contour_px, tips_px, near_tip, g, px_per_m)
            if wd[g] < params.min_defect_depth_m:
                webs[g] = np.nan
    if np.isnan(webs).any():
        return None
    return Defect(webs, wd, hull_px.astype(np.float64) + off)


def _gap_below_chord(
    contour_px: np.ndarray, tips_px: np.ndarray, near_tip: np.ndarray, g: int, px_per_m: float
) -> tuple[np.ndarray, float]:
    """The gap between fingers g and g + 1 where the convex hull skips a fingertip (a finger
    shorter in the image than both its neighbours' line, as a tilted hand or one far away
    shows it): the contour point (u, v) between the two tips' nearest contour points
    (`near_tip`, contour indices, −1 for a tip not found), on the run that passes no other
    tip, farthest from the chord between the tips, and that depth (m); NaNs and 0 without
    one."""
    none = (np.full(2, np.nan), 0.0)
    a, b = tips_px[g], tips_px[g + 1]
    if near_tip[g] < 0 or near_tip[g + 1] < 0 or len(contour_px) < 3:
        return none
    n = len(contour_px)
    ia, ib = near_tip[g], near_tip[g + 1]
    others = np.delete(near_tip, [g, g + 1])
    others = others[others >= 0]
    forward = (np.arange(ia, ia + ((ib - ia) % n) + 1)) % n
    backward = (np.arange(ib, ib + ((ia - ib) % n) + 1)) % n
    runs = [r for r in (forward, backward) if not np.isin(others, r).any()]
    if not runs:
        return none
    run = min(runs, key=len)
    chord = b - a
    length = float(np.linalg.norm(chord))
    if length == 0.0:
        return none
    rel = contour_px[run] - a
    depth = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length
    k = int(np.argmax(depth))
    return contour_px[run[k]].astype(np.float64), float(depth[k] / px_per_m)


def _path_entry(path: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray | None:
    """Where `path` (tip first) first comes within `radius` of `centre`, interpolated between
    its points; None if it starts inside or never enters."""
    d = np.linalg.norm(path - centre, axis=1)
    inside = d < radius
    if inside[0] or not inside.any():
        return None
    i = int(np.argmax(inside))
    t = (d[i - 1] - radius) / (d[i - 1] - d[i])
    return path[i - 1] + t * (path[i] - path[i - 1])


def path_bend_deg(
    path: np.ndarray | None, min_points: int = ModelParams.min_bend_path_points
) -> float:
    """Angle (degrees) between the directions of a centred finger path's (N, 3) m distal and
    proximal thirds (tip first): about 0 for a stretched finger, about its PIP + DIP flexion
    when bent (a path starts where the finger leaves the palm); NaN for a path of fewer than
    `min_points` points, too short to tell."""
    if path is None or len(path) < min_points:
        return float("nan")
    n = len(path) // 3
    a = path[n] - path[0]
    b = path[-1] - path[-1 - n]
    norms = float(np.linalg.norm(a) * np.linalg.norm(b))
    if norms == 0.0:  # points on top of each other: no direction
        return float("nan")
    cos = a @ b / norms
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


# The average adult's finger lengths, MCP → tip (m): Buryanov & Kotiuk's mean phalanges
AVERAGE_FINGER_LENGTHS_M = 0.001 * np.concatenate(
    [
        [PHALANX_TABLE_MM[0, 1] + PHALANX_TABLE_MM[0, 3]],
        PHALANX_TABLE_MM[1:, 1:].sum(axis=1),
    ]
)


def fuse_finger_lengths(
    measured_m: np.ndarray, params: ModelParams, breadth_m: float = float("nan")
) -> np.ndarray:
    """Measured finger lengths (5,) m combined with what the other fingers and the palm's
    breadth say.

    The hand's size is the median of measured / average over the five fingers. Where the
    hand's breadth at the metacarpals is measured (`breadth_m`, uncertain by
    `palm_breadth_noise_m`), it tells the hand's length as well (`anatomy.length_given_breadth`,
    uncertain by the population's spread). The size is then the four fingers' median, whose
    webs can all be seen too far out or in together (fingers that touch above them, a web
    fold of another level; uncertain by `web_level_noise_m`), averaged with the breadth's by
    inverse variances, and the four fingers are rescaled to it. Each finger's expected length
    is that size × the average's, uncertain by the population's spread of finger proportions
    (`thumb_ratio_sd`, `finger_ratio_sd`). A measurement (uncertain by `thumb_length_noise_m`,
    `finger_length_noise_m`) is averaged with its expectation by inverse variances; one
    farther from it than `length_outlier_sigmas` combined deviations is replaced by it."""
    from hpe_cli.model.anatomy import (
        AVERAGE_HAND_LENGTH_MM,
        length_given_breadth,
        length_per_breadth,
    )

    fl = np.asarray(measured_m, dtype=np.float64).copy()
    size = float(np.median(fl / AVERAGE_FINGER_LENGTHS_M))
    if np.isfinite(breadth_m) and np.isfinite(fl[1:]).all():
        size = float(np.median(fl[1:] / AVERAGE_FINGER_LENGTHS_M[1:]))
        length, sd_pop = length_given_breadth(breadth_m)
        sd_span = length_per_breadth() * params.palm_breadth_noise_m
        by_breadth = length / (0.001 * AVERAGE_HAND_LENGTH_MM)
        sd_b = np.hypot(sd_pop, sd_span) / (0.001 * AVERAGE_HAND_LENGTH_MM)
        sd_f = params.web_level_noise_m / (size * AVERAGE_FINGER_LENGTHS_M[2])
        w_b, w_f = 1.0 / sd_b**2, 1.0 / sd_f**2
        both = (w_b * by_breadth + w_f * size) / (w_b + w_f)
        fl[1:] *= both / size
        size = both
    expected = size * AVERAGE_FINGER_LENGTHS_M
    sd_prior = expected * np.array([params.thumb_ratio_sd, *[params.finger_ratio_sd] * 4])
    sd_meas = np.array([params.thumb_length_noise_m, *[params.finger_length_noise_m] * 4])
    w_p, w_m = 1.0 / sd_prior**2, 1.0 / sd_meas**2
    fused = (w_m * fl + w_p * expected) / (w_m + w_p)
    wild = np.abs(fl - expected) > params.length_outlier_sigmas * np.hypot(sd_prior, sd_meas)
    return np.where(wild, expected, fused)


def _average_knuckles_m() -> np.ndarray:
    """The average hand's MCPs of index…little (4, 3) m, hand frame of a right hand, with
    the wrist at the origin (HandShape.default)."""
    return HandShape.default().roots[1:].copy()


def knuckle_depths_m(breadth_m: float) -> np.ndarray:
    """How far (m) the MCPs lie behind the skin seen at the three finger webs (index|middle,
    middle|ring, ring|little) (3,), for a hand `breadth_m` broad at the metacarpals.

    A web's skin continues the palmar surface of the two fingers beside it, and an MCP lies
    on its proximal phalanx's axis: one phalanx radius deep, the mean of the two fingers'
    (the average hand's radii, `HandShape.default`, scaled with the breadth as the flesh of
    adult hands is in `anatomy`)."""
    from hpe_cli.model.anatomy import AVERAGE_HAND_BREADTH_MM

    r = HandShape.default().radii[1:, 0] * breadth_m / (0.001 * AVERAGE_HAND_BREADTH_MM)
    return 0.5 * (r[:-1] + r[1:])


def _fit_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation R (3, 3) that best takes the unit vectors a (N, 3) onto b (N, 3),
    R a ≈ b (Kabsch; N ≥ 2 not all parallel)."""
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def anatomical_wrist(
    mcps: np.ndarray,
    tips: np.ndarray,
    finger_lengths_m: np.ndarray,
    hand: str,
    normal: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wrist (radiocarpal joint, the hand frame's origin) (3,) m in camera coordinates,
    the palm's orientation (3, 3) (hand frame → camera) and the scale (3,) of the average
    hand's frame that fits the calibrated knuckles (radio-ulnar with the side's sign).

    The average hand's MCPs of index…little (HandShape.default: the wrist at the origin) are
    scaled, proximo-distally by the hand's size (the median of the calibrated finger lengths
    (5,) m against the average's; Buchholz et al. 1992 predict the knuckles' axial positions
    from hand length, as they do the phalanges) and radio-ulnarly by the measured knuckle
    span (index → little MCP); turned to fit three directions equally: their span onto the
    measured one, the hand's axis (+y) onto the stretched middle finger (MCP → tip of `mcps`,
    `tips` (5, 3) m; the middle finger's rest direction is the axis of the hand) and the palm
    normal (+z) onto `normal` (unit, toward the back of the hand); and placed on the measured
    knuckles' centroid. The wrist is where that puts the average hand's origin, a palm length
    behind the knuckles. The palm circle's far side (the forearm cut) is not used: the circle
    drifts onto the fingers when they close up (by 60 mm on a broad hand)."""
    avg = HandShape.default().roots[1:]  # (4, 3): index … little MCP
    size = float(np.median(np.asarray(finger_lengths_m) / AVERAGE_FINGER_LENGTHS_M))
    span = mcps[4] - mcps[1]
    breadth = float(np.linalg.norm(span) / np.linalg.norm(avg[3] - avg[0]))
    scale = np.array([-breadth if hand == "left" else breadth, size, size])
    local = avg * scale  # (4, 3) the knuckles, wrist at 0
    a = np.stack([local[3] - local[0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    b = np.stack([span, tips[2] - mcps[2], normal])
    rot = _fit_rotation(
        a / np.linalg.norm(a, axis=1, keepdims=True), b / np.linalg.norm(b, axis=1, keepdims=True)
    )
    return mcps[1:5].mean(axis=0) - rot @ local.mean(axis=0), rot, scale


def average_thumb_cmc(position: np.ndarray, rot: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Where the thumb's CMC joint (3,) m, camera coordinates, lies in the average hand fitted
    to the calibrated knuckles of index…little (`anatomical_wrist`'s wrist `position`,
    orientation `rot` and `scale`): the joint-centre model's CMC (HandShape.default, after
    Buchholz et al. 1992) scaled as the knuckles are."""
    return position + rot @ (HandShape.default().roots[0] * scale)


def _average_web_levels_m(web_offset_ratio: float) -> np.ndarray:
    """How far distal (m) along the hand's axis the average hand's three finger webs
    (index|middle, middle|ring, ring|little) lie from the wrist: between the two fingers' MCPs
    (HandShape.default, the knuckles of Buchholz et al. 1992), `web_offset_ratio` × the
    fingers' proximal phalanges beyond them. The ring|little web lies about 10 mm proximal of
    the other two (the knuckle arc)."""
    shape = HandShape.default()
    y = shape.roots[1:, 1] + web_offset_ratio * shape.bones[1:, 0] * shape.base_frames[1:, 1, 1]
    return 0.5 * (y[:-1] + y[1:])


def arc_webs(webs: np.ndarray, tips: np.ndarray, params: ModelParams) -> np.ndarray:
    """The three finger webs (3, 3) m (index|middle, middle|ring, ring|little), each moved
    back (toward the wrist, along the hand's axis: the mean direction of the four fingers,
    web midpoints → tips `tips` (5, 3) m) to no more than `web_arc_tolerance_m` distal of
    the knuckle arc through the most proximal of them.

    A web seen is the deepest point of the gap between two fingers. Fingers whose flesh
    touches above the web (broad fingers, little spread) close the gap there, and the gap's
    deepest point is that contact, up the finger: a web is never seen proximal of its place,
    only distal of it. The webs lie on an arc like the knuckles (the average hand's, offset by
    the same amount along the axis for all three, `_average_web_levels_m`), so the most
    proximal web relative to that arc tells where the others are."""
    mid = np.stack([webs[0], *(0.5 * (webs[:-1] + webs[1:])), webs[2]])  # (4, 3) per finger
    axis = (tips[1:] - mid).mean(axis=0)
    axis /= np.linalg.norm(axis)
    level = webs @ axis - _average_web_levels_m(params.web_offset_ratio)  # (3,) arc offsets
    excess = np.maximum(level - (level.min() + params.web_arc_tolerance_m), 0.0)
    return webs - excess[:, None] * axis


def calibrate_frame(
    res, camera: Camera, hand: str, params: ModelParams, index: int = 0
) -> FrameCalibration:
    """Calibrate on one pipeline result (hpe_cli.pipeline.frame_pipeline.FrameResult)."""
    if res.pre is None or res.seg is None:
        return FrameCalibration(index, False, 0.0, "no hand")
    tips = res.fingertips
    pre = res.pre
    bends = np.array([path_bend_deg(p, params.min_bend_path_points) for p in res.paths])

    def refused(score: float, reason: str) -> FrameCalibration:
        """A frame that does not qualify, with what it shows of the hand's size."""
        return FrameCalibration(
            index,
            False,
            score,
            reason,
            tips=tips.copy(),
            palm_center=pre.palm_center.copy(),
            palm_radius_m=pre.palm_radius_m,
            bends_deg=bends,
        )

    n_tips = int(np.isfinite(tips[:, 0]).sum())
    if n_tips < 5:
        return refused(params.missing_finger_score * n_tips / 5, f"{n_tips} of 5 fingers found")
    if res.identity is None or not res.identity.confident:
        # five tips, but no gap between them wide enough to tell the thumb
        return refused(params.missing_finger_score, "no gap tells which finger is the thumb")
    # the knuckles are placed on straight lines back from the tips: a bent finger's line
    # runs short and tilts the hand's axis (frames bending 40–70° put the wrist 25–80 mm off)
    bend = np.nanmedian(bends[1:]) if np.isfinite(bends[1:]).any() else np.nan
    if bend > params.max_calibration_bend_deg:
        return refused(0.5, f"fingers bent (median path bend {bend:.0f}°)")
    px_per_m = camera.fx / pre.palm_surface[2]
    tips_px = camera.project(tips)
    d = find_defects(pre.mask, pre.roi[:2], tips_px, px_per_m, params)
    if d is None:
        return refused(0.5, "fingers not spread (no gap between two)")
    # the MCPs of index … little: on each finger's line from its tip, as far back as the webs
    # beside it (the paper's finger-gap defects) plus the web's offset distal of the MCP
    u0, v0 = pre.roi[:2]
    r_px = params.knuckle_depth_radius_m * px_per_m
    web_px = d.webs_px[1:]  # the thumb|index web is not a finger's (see the thumb below)
    z = np.array([surface_depth(pre.depth, pre.mask, p - (u0, v0), r_px) for p in web_px])
    if np.isnan(z).any():
        return refused(0.5, "no depth at the finger webs")
    webs = push_along_rays(
        camera.unproject(web_px[:, 0], web_px[:, 1], z),
        knuckle_depths_m(2.0 * pre.palm_radius_m)[:, None],
    )  # (3, 3): index|middle, middle|ring, ring|little
    webs = arc_webs(webs, tips, params)
    mcps = np.full((5, 3), np.nan)
    fl = np.full(5, np.nan)
    dirs = np.full((5, 3), np.nan)
    # each finger's line: toward the middle of its two webs; the index and the little finger
    # have one, and their line runs half a finger spacing beyond it (the paper's correction)
    toward = {
        1: webs[0] + 0.5 * (webs[0] - webs[1]),
        2: 0.5 * (webs[0] + webs[1]),
        3: 0.5 * (webs[1] + webs[2]),
        4: webs[2] + 0.5 * (webs[2] - webs[1]),
    }
    for f, beside in ((1, (0,)), (2, (0, 1)), (3, (1, 2)), (4, (2,))):
        line = toward[f] - tips[f]
        dirs[f] = line / np.linalg.norm(line)
        depth = (webs[list(beside)] - tips[f]) @ dirs[f]  # how far back each web lies (m)
        # fingers that touch above a web leave it far up the finger: trust the deeper one
        if len(depth) == 2 and abs(depth[0] - depth[1]) > params.max_web_asymmetry_m:
            back = float(depth.max())
        else:
            back = float(depth.mean())
        fl[f] = back / (1.0 - params.web_offset_ratio * _PP_RATIO[f])
        mcps[f] = tips[f] + dirs[f] * fl[f]
    # thumb MCP: where the stretched thumb's centred path (on its bone axis) enters the palm:
    # the sphere of `thumb_mcp_palm_ratio` palm radii around the palm centre (the thenar
    # eminence ends at the thumb's MCP)
    tpath = res.paths[0]
    if tpath is None or len(tpath) < params.min_thumb_path_points:
        return refused(0.5, "no thumb path")
    to_thumb = tips[0] - pre.palm_center
    in_plane = to_thumb - (to_thumb @ res.seg.palm_normal) * res.seg.palm_normal
    ident = res.identity
    thumb_deg = float(ident.angles_deg[ident.slot[0]] * ident.thumb_side)
    thumb_reach = float(np.linalg.norm(in_plane) / pre.palm_radius_m)
    if thumb_reach < params.min_thumb_reach_palm_ratio or thumb_deg > params.max_thumb_angle_deg:
        # its side of the palm and its length would both be wrong
        return refused(0.5, "thumb folded across the palm")
    hit = _path_entry(tpath, pre.palm_center, params.thumb_mcp_palm_ratio * pre.palm_radius_m)
    if hit is None:
        # the tip itself lies within it (thumb folded in)
        return refused(0.5, "thumb does not stretch out of the palm")
    mcps[0] = hit
    fl[0] = np.linalg.norm(tips[0] - mcps[0])
    dirs[0] = (mcps[0] - tips[0]) / fl[0]
    if not np.isfinite(fl).all():
        return refused(0.5, "no depth at the thumb web")
    # one frame's lengths, weighed against the proportions of adult hands (a finger that
    # disagrees with the other four by far more than people differ was mismeasured)
    # the palm circle touches the palm's radial and ulnar borders: its diameter is the
    # hand's breadth at the metacarpals
    fl = fuse_finger_lengths(fl, params, 2.0 * pre.palm_radius_m)
    mcps = tips + dirs * fl[:, None]
    if not np.isfinite(fl).all():
        return refused(0.5, "no depth at the thumb web")
    ratio = fl[2] / (2.0 * pre.palm_radius_m)
    if not params.min_finger_palm_ratio <= ratio <= params.max_finger_palm_ratio:
        # paths over bent fingers (a claw) measure fingers no adult palm of this size has
        return refused(0.5, f"finger lengths do not fit the palm (middle {ratio:.2f} × its width)")
    if (fl < params.min_calibrated_finger_m).any() or (fl > params.max_calibrated_finger_m).any():
        f = int(
            np.argmax((fl < params.min_calibrated_finger_m) | (fl > params.max_calibrated_finger_m))
        )
        return refused(0.5, f"{FINGERS[f]} length {fl[f] * 1000:.0f} mm is implausible")
    # initial pose: direction carpus → palm, up = palm normal toward the back of the hand
    rot = detected_rotation(
        res, hand, None, params.min_fingers_for_detection, params.min_fingers_for_thumb_side
    )
    # the thumb's MCP lies its length back from the tip toward the CMC: the geodesic path runs
    # from the tip straight for the palm centre, inside the thumb's turn toward its CMC, so it
    # enters the palm where the MCP is far but not in its direction
    wrist, palm_rot, palm_scale = anatomical_wrist(mcps, tips, fl, hand, rot[:, 2])
    cmc = average_thumb_cmc(wrist, palm_rot, palm_scale)
    dirs[0] = (cmc - tips[0]) / np.linalg.norm(cmc - tips[0])
    mcps[0] = tips[0] + dirs[0] * fl[0]
    gap = np.minimum(d.depth_m / params.full_gap_depth_m, 1.0).mean()  # deep gaps score in full
    # stretched: the median bend of the four fingers' paths (the thumb's path curves into the
    # palm even when stretched)
    straight = 1.0 - np.clip(bend / params.bent_finger_deg, 0.0, 1.0) if np.isfinite(bend) else 0.5
    score = float(0.5 + 0.5 * gap * straight)
    return FrameCalibration(
        index,
        True,
        score,
        "",
        mcps,
        tips.copy(),
        fl,
        rot,
        wrist,
        pre.palm_center.copy(),
        pre.palm_radius_m,
        d,
        np.array([res.tips.radius_m[j] if j >= 0 else np.nan for j in res.identity.slot]),
        float(res.identity.thumb_side),
        bends,
        thumb_reach,
    )


def _min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation that takes unit vector a to unit vector b."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-9:
        return np.eye(3) if c > 0 else -np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def shape_from_calibrations(
    cals: list[FrameCalibration], hand: str, radius_frames: list[FrameCalibration] | None = None
) -> HandShape:
    """Average frames into a hand shape (right-hand frame): medians of lengths and roots; the
    fingertip radii over `radius_frames` (default `cals`: a finger's width does not depend on
    how straight it is, so every qualifying frame measures it)."""
    m = np.diag([-1.0, 1.0, 1.0]) if hand == "left" else np.eye(3)
    fl = np.median([c.finger_lengths for c in cals], axis=0)
    bones = phalanx_lengths(fl)
    mcp_h = np.median([(c.mcps - c.position) @ c.rotation for c in cals], axis=0) @ m
    tip_h = np.median([(c.tips - c.position) @ c.rotation for c in cals], axis=0) @ m
    pc_h = np.median([(c.palm_center - c.position) @ c.rotation for c in cals], axis=0) @ m
    default = HandShape.default(scale=float(fl[2] / HandShape.default().finger_lengths[2]))
    roots = mcp_h.copy()
    frames = default.base_frames.copy()
    for f in range(5):
        y = tip_h[f] - mcp_h[f]
        y /= np.linalg.norm(y)
        frames[f] = _min_rotation(default.base_frames[f][:, 1], y) @ default.base_frames[f]
    # the thumb's root is its CMC, one metacarpal behind the MCP along the stretched thumb
    roots[0] = mcp_h[0] - frames[0][:, 1] * bones[0, 0]
    palm_r = float(np.median([c.palm_radius_m for c in cals]))
    # the fingertip radii the pipeline measured; the other bones in the average hand's
    # proportion to them
    tip_r = np.array([c.tip_radii_m for c in (radius_frames or cals)])
    radii = default.radii.copy()
    for f in np.flatnonzero(np.isfinite(tip_r).any(axis=0)):
        radii[f] *= np.nanmedian(tip_r[:, f]) / default.radii[f, 2]
    shape = HandShape(
        roots, frames, bones, radii, pc_h, default.palm_thickness, hand, {"palm_r": palm_r}
    )
    return shape


def combine(
    cals: list[FrameCalibration],
    hand: str,
    params: ModelParams,
    name: str = "user",
    camera: Camera | None = None,
    source: str = "",
) -> tuple[Profile, list[FrameCalibration]]:
    """The best qualifying frames (score within the margin of the best, at most
    max_calibration_frames) averaged into a profile; returns the profile and those frames.

    Frames whose thumb tip lies at least `stretched_thumb_reach_palm_ratio` palm radii out of
    the palm centre come first: where any does, the others (a thumb close beside the palm,
    which `calibrate_frame` lets qualify down to `min_thumb_reach_palm_ratio`) are set aside.

    Stretched fingers are the longest a capture shows: a frame in which any finger's MCP → tip
    distance is more than `bent_length_margin` short of that finger's
    `stretched_length_percentile` (90th) percentile over the qualifying frames has that finger
    bent, and is set aside (ok = False, with the reason). Before that, a frame with a finger
    more than `length_outlier_margin` longer than that finger's `length_outlier_percentile`
    (75th) percentile is a mis-detection (a path that strayed), and is set aside too."""
    good = [c for c in cals if c.ok]
    if not good:
        raise ValueError("no frame qualifies")
    # a thumb close beside the palm is measured less well than one stretched out of it: such
    # frames count only where no frame shows the thumb out
    out = [c for c in good if c.thumb_reach >= params.stretched_thumb_reach_palm_ratio]
    if out:
        for c in good:
            if c.thumb_reach < params.stretched_thumb_reach_palm_ratio:
                c.ok, c.reason = False, "thumb close to the palm (other frames show it out)"
        good = out
    qualified = list(good)
    n_qualified = len(good)
    lengths = np.array([c.finger_lengths for c in good])
    usual = np.percentile(lengths, params.length_outlier_percentile, axis=0)
    wild = lengths > (1.0 + params.length_outlier_margin) * usual
    for c, w in zip(good, wild, strict=True):
        if w.any():
            c.ok = False
            c.reason = f"{FINGERS[int(np.argmax(w))]} far longer than in other frames (misdetected)"
    if wild.any(axis=1).all():  # no consensus at all: keep them, the medians decide
        wild[:] = False
        for c in good:
            c.ok, c.reason = True, ""
    good = [c for c, w in zip(good, wild, strict=True) if not w.any()]
    lengths = lengths[~wild.any(axis=1)]
    ref = np.percentile(lengths, params.stretched_length_percentile, axis=0)
    rel = lengths / ref
    for c, r in zip(good, rel, strict=True):
        short = r < 1.0 - params.bent_length_margin
        if short.any():
            c.ok = False
            c.reason = f"{FINGERS[int(np.argmax(short))]} is bent (shorter than in other frames)"
        c.score = float(c.score * 0.5 + 0.5 * np.clip(r.mean(), 0.0, 1.0))
    stretched = [c for c in good if c.ok]
    if not stretched:  # every frame has some finger short of another frame's: the straightest
        best = good[int(np.argmax(rel.min(axis=1)))]
        best.ok, best.reason = True, ""
        stretched = [best]
    good = sorted(stretched, key=lambda c: -c.score)
    best = good[0].score
    used = [c for c in good if c.score >= best - params.calibration_score_margin]
    used = sorted(used[: params.max_calibration_frames], key=lambda c: c.index)
    shape = shape_from_calibrations(used, hand, qualified)
    lengths = np.array([c.finger_lengths for c in used])
    from scipy.spatial.transform import Rotation

    first = used[0]
    q = Rotation.from_matrix(first.rotation).as_quat()[[3, 0, 1, 2]]
    quality = {
        "frames_scored": len(cals),
        "frames_qualified": n_qualified,
        "frames_stretched": len(good),
        "scores": {str(c.index): round(c.score, 3) for c in used},
        "finger_length_spread_mm": {
            f: round(float(lengths[:, i].std() * 1000), 2) for i, f in enumerate(FINGERS)
        },
        "palm_radius_m": round(float(shape.extra["palm_r"]), 5),
    }
    prof = Profile(
        shape,
        name=name,
        camera=camera.to_dict() if camera is not None else None,
        source={"path": source, "frames": [int(c.index) for c in used], "method": "hpe calibrate"},
        quality=quality,
        initial_pose={
            "position_m": [round(float(x), 6) for x in first.position],
            "rotation_wxyz": [round(float(x), 6) for x in q],
        },
    )
    return prof, used


def _average_tip_reach() -> np.ndarray:
    """Palm circle's centre → fingertip distances (5,) m of the average hand, fingers
    stretched."""
    from hpe_cli.model.anatomy import PALM_CIRCLE_CENTRE_MM
    from hpe_cli.model.hand_model import TIP_JOINTS, forward_kinematics

    joints, _ = forward_kinematics(HandShape.default(), np.zeros(20))
    return np.linalg.norm(joints[TIP_JOINTS] - 0.001 * np.array(PALM_CIRCLE_CENTRE_MM), axis=1)


def average_profile(
    cals: list[FrameCalibration],
    hand: str,
    params: ModelParams,
    name: str = "average",
    camera: Camera | None = None,
    source: str = "",
) -> Profile:
    """A profile for a capture with no calibration frame: the average adult hand (model/
    anatomy.py) scaled to what the capture shows.

    Each finger is scaled by how far its tip reaches from the palm centre where it is
    stretched: its path bends less than `bent_finger_deg` / 2 and its tip reaches at least
    `min_stretched_reach_ratio` of the average hand's (a curled finger's knuckle, or a thumb
    folded over a fist, reaches less than any adult's stretched finger); the
    `stretched_length_percentile` of those frames. The hand's scale, for the fingers never
    seen stretched, is the median of those fingers' scales and of the palm's inscribed
    radius against the average hand's breadth (one vote among them: a fist shows no
    finger, a pointing hand one); all kept within `min_average_scale` … `max_average_scale`.
    Under curled fingers the circle is the closed hand's, smaller (median radius 0.82 × half
    the drawn breadth, 76 mm × the anatomy's breadth scale, on the mesh hand's fists, 0.86
    on its pointing hands; 0.94 and 0.95 on the capsule hand's), but leaving those frames
    out (the average hand for a fist, the stretched fingers alone for a pointing hand)
    tracked worse on seeds 9400… (pointing mesh hands 18.2 → 25.6 mm, fists as before on
    average, single captures 5–35 mm either way; 2026-12-25).
    The frame's palm circle has its centre where it lies on a hand, toward the thumb
    (`anatomy.PALM_CIRCLE_CENTRE_MM`, docs/hand-model.md)."""
    from hpe_cli.model.anatomy import AVERAGE_HAND_BREADTH_MM, PALM_CIRCLE_CENTRE_MM

    reach = _average_tip_reach()
    seen = [c for c in cals if c.palm_center is not None and np.isfinite(c.palm_radius_m)]
    per_finger = np.full(5, np.nan)
    counts = np.zeros(5, int)
    for f in range(5):
        r = np.array(
            [
                np.linalg.norm(c.tips[f] - c.palm_center) / reach[f]
                for c in seen
                if np.isfinite(c.tips[f]).all() and c.bends_deg[f] < 0.5 * params.bent_finger_deg
            ]
        )
        r = r[r >= params.min_stretched_reach_ratio]
        counts[f] = len(r)
        if len(r) >= params.min_average_frames:
            per_finger[f] = np.percentile(r, params.stretched_length_percentile)
    lo, hi = params.min_average_scale, params.max_average_scale
    measured = per_finger[np.isfinite(per_finger)]
    if seen:
        palm_r = float(np.median([c.palm_radius_m for c in seen]))
        palm_scale = palm_r / (0.5 * 0.001 * AVERAGE_HAND_BREADTH_MM)
        hand_scale = float(np.median(np.append(measured, palm_scale)))
        cue = f"{len(measured)} stretched finger{'s' * (len(measured) != 1)} and the palm width"
    else:
        hand_scale, cue = 1.0, "nothing (no hand seen)"
    hand_scale = float(np.clip(hand_scale, lo, hi))
    scale = np.clip(np.where(np.isfinite(per_finger), per_finger, hand_scale), lo, hi)
    shape = HandShape.default(scale=hand_scale, side=hand)
    shape.palm_center[:] = 0.001 * hand_scale * np.array(PALM_CIRCLE_CENTRE_MM)
    fl = fuse_finger_lengths(HandShape.default().finger_lengths * scale, params)
    shape.bones[:] = phalanx_lengths(fl)
    quality = {
        "frames_scored": len(cals),
        "frames_with_hand": len(seen),
        "scale": round(hand_scale, 4),
        "finger_scales": [round(float(x), 4) for x in scale],
        "stretched_frames_per_finger": {n: int(k) for n, k in zip(FINGERS, counts, strict=True)},
        "scaled_by": cue,
    }
    return Profile(
        shape,
        name=name,
        camera=camera.to_dict() if camera is not None else None,
        source={"path": source, "method": "average adult hand scaled to the capture"},
        quality=quality,
    )


__all__ = [
    "average_profile",
    "Defect",
    "FrameCalibration",
    "calibrate_frame",
    "combine",
    "find_defects",
    "shape_from_calibrations",
]
