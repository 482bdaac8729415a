"""Global pose (§2.6): the hand frame from the frame's own detection, and from the previous
frame by ICP of the rigid palm.

A pose is (rotation (3, 3) hand frame → camera, position (3,) of the wrist, metres). The
palm template is a set of palm points in the hand frame; each frame's palm points are
registered onto the template moved by the previous pose (open3d ICP: point to plane, point to
point when that slides), so the pose follows the palm without drifting from the template.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hpe_cli.model.hand_model import wrist_for_palm_center
from hpe_cli.model.params import ModelParams
from hpe_cli.model.rotations import turn_deg


def frame_from_axes(direction: np.ndarray, up: np.ndarray, keep: str = "z") -> np.ndarray:
    """Rotation with y along `direction` (carpus → palm) and z along `up` (the palm normal);
    the axis named by `keep` is exact and the other is made orthogonal to it."""
    z = np.asarray(up, dtype=np.float64)
    y = np.asarray(direction, dtype=np.float64)
    if keep == "z":
        z = z / np.linalg.norm(z)
        y = y - z * (y @ z)
        y = y / np.linalg.norm(y)
    else:
        y = y / np.linalg.norm(y)
        z = z - y * (z @ y)
        z = z / np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z], axis=1)


def palm_points_near(
    res,
    centre: np.ndarray,
    normal: np.ndarray,
    radius_m: float,
    band_m: float,
    max_points: int | None = None,
) -> np.ndarray:
    """Palm points (M, 3) m around a predicted palm: outside every finger cluster, within
    `radius_m` of `centre` across the palm and within `band_m` of its plane (so that fingers
    folded in front of the palm are left out)."""
    seg = res.seg
    pts = seg.points[seg.cluster < 0]
    rel = pts - centre
    h = rel @ normal
    across = np.linalg.norm(rel - h[:, None] * normal, axis=1)
    pts = pts[(across <= radius_m) & (np.abs(h) <= band_m)]
    if max_points is not None and len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).astype(np.int64)]
    return pts


def detected_rotation(
    res,
    hand: str,
    prev_rotation: np.ndarray | None = None,
    min_fingers: int = ModelParams.min_fingers_for_detection,
    min_fingers_thumb: int = ModelParams.min_fingers_for_thumb_side,
) -> np.ndarray:
    """The paper's initial orientation from one frame (rotation (3, 3) hand frame → camera):
    y = carpus → palm, z = palm normal toward the back of the hand (its sign from the thumb's
    side when the thumb is seen, else the previous pose, else the palm facing the camera).

    With fewer than `min_fingers` fingertips the palm circle drifts onto the folded fingers,
    so y comes from the forearm's axis (the PCA direction of §2.1) instead. With a previous
    pose, the thumb sets the sign only when at least `min_fingers_thumb` fingertips are seen."""
    pre, seg = res.pre, res.seg
    d = pre.palm_center - pre.carpus
    keep = "z"
    if np.isfinite(res.fingertips[:, 0]).sum() < min_fingers:
        # the image-plane forearm axis, toward the hand (square pixels assumed); the palm
        # normal is then measured on folded fingers and only fixes the tilt about y
        d = np.array([-pre.forearm_dir[0], -pre.forearm_dir[1], 0.0])
        keep = "y"
    rot = frame_from_axes(d, -seg.palm_normal, keep)
    thumb = res.fingertips[0]
    n_tips = int(np.isfinite(res.fingertips[:, 0]).sum())
    trust_thumb = np.isfinite(thumb).all() and (
        prev_rotation is None or n_tips >= min_fingers_thumb
    )
    if trust_thumb:
        x_thumb = (thumb - pre.palm_center) @ rot[:, 0]
        if (x_thumb > 0) == (hand == "right"):
            rot = frame_from_axes(d, seg.palm_normal, keep)
    elif prev_rotation is not None and rot[:, 2] @ prev_rotation[:, 2] < 0:
        rot = frame_from_axes(d, seg.palm_normal, keep)
    return rot


def detected_pose(
    res,
    hand: str,
    shape,
    prev_rotation: np.ndarray | None = None,
    min_fingers: int = ModelParams.min_fingers_for_detection,
    min_fingers_thumb: int = ModelParams.min_fingers_for_thumb_side,
) -> tuple[np.ndarray, np.ndarray]:
    """`detected_rotation` and the wrist position that puts `shape`'s palm centre on the
    frame's detected palm centre (camera, m)."""
    rot = detected_rotation(res, hand, prev_rotation, min_fingers, min_fingers_thumb)
    return rot, wrist_for_palm_center(shape, rot, res.pre.palm_center)


def stretch_shift(
    shape,
    rotation: np.ndarray,
    position: np.ndarray,
    tips: np.ndarray,
    max_shift_m: float,
    min_fingers: int = ModelParams.min_fingers_for_shift,
) -> float:
    """The shift (m, along the hand frame's y axis, toward the fingers) that makes the most
    stretched finger straight: the stretched fingertips `tips` (K, 3) camera m (NaN rows are
    ignored), each one finger length from the MCP of the index…little finger that reaches it
    soonest, none farther. Identity-free (a tip of the ring finger taken for the little finger's
    would pull the hand by the difference of their lengths). 0 with fewer than `min_fingers`
    tips; clipped to ±`max_shift_m`.

    For a tip at a from a root, that root moved by dy along y lies one length L away where
    dy = a·y − √((a·y)² − |a|² + L²); every tip is within reach for the largest over tips of
    the smallest over fingers."""
    tips = np.asarray(tips, dtype=np.float64).reshape(-1, 3)
    tips = tips[np.isfinite(tips).all(axis=1)]
    if len(tips) < min_fingers:
        return 0.0
    y = rotation[:, 1]
    roots = position + (rotation @ (shape.mirror @ shape.roots[1:].T)).T
    a = tips[:, None, :] - roots[None, :, :]  # (K, 4, 3)
    ay = a @ y
    length = shape.bones[1:].sum(axis=1)
    disc = ay**2 - (a * a).sum(axis=2) + length[None, :] ** 2
    dy = np.where(disc >= 0, ay - np.sqrt(np.maximum(disc, 0.0)), np.inf).min(axis=1)
    dy = dy[np.isfinite(dy)]
    if len(dy) < min_fingers:
        return 0.0
    return float(np.clip(dy.max(), -max_shift_m, max_shift_m))


@dataclass
class IcpResult:
    rotation: np.ndarray
    position: np.ndarray
    fitness: float
    rmse_m: float
    ok: bool
    reason: str = ""
    slipped: bool = False  # a good fit that moved or turned the palm faster than a hand


def template_normals(
    template_hand: np.ndarray,
    radius_m: float = ModelParams.palm_normal_radius_m,
    max_neighbours: int = ModelParams.palm_normal_neighbours,
) -> np.ndarray:
    """Unit surface normals (M, 3) of a palm template (hand frame, m), for point-to-plane
    ICP: each fitted to at most `max_neighbours` template points within `radius_m`."""
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(template_hand))
    search = o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=max_neighbours)
    pc.estimate_normals(search)
    return np.asarray(pc.normals)


def _open3d():
    """open3d, its parallel loops on one thread: a multi-threaded reduction sums in an order
    that depends on the load, and ICP then ends differently on the same frames (the same
    capture tracked 14 or 32 mm off); `track` runs the pipeline on the other core."""
    import open3d as o3d

    if o3d.utility.get_max_threads() != 1:
        o3d.utility.set_max_threads(1)
    return o3d


def register(
    template_hand: np.ndarray,
    points: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    params: ModelParams,
    normals_hand: np.ndarray | None = None,
    dt_s: float | None = None,
) -> IcpResult:
    """ICP of the frame's palm `points` (camera, m) onto the template (hand frame, m) posed
    by (rotation, position). Returns the updated pose and the fit figures.

    With the template's normals, point to plane (it converges on a smooth palm where point
    to point crawls); a point-to-plane solve that slides the palm farther than
    `icp_max_speed_m_s` × `dt_s`, or turns it faster than `icp_max_turn_deg_s` (a small,
    flat patch leaves it free along the plane and about its normal), is redone point to
    point; a step that still does is not taken. A point-to-plane solve that fails outright
    is not redone: on a small, nearly flat patch the solve is nearly singular along the
    plane and may throw the palm far off, fitting nothing (470 of 1982 palm ICPs on the
    captures of `bench/accuracy.py --first-seed 9400` end with fitness 0), and point to
    point then fits the partial palm wrongly, where the tracker's fallbacks (a detection,
    the depth fit) place the hand better (the mean 21-joint error of `hidden` on those
    seeds: 20.3 mm redone, 17.1 not; 2026-12-25).
    `dt_s` (s) is the time since the previous frame, `params.default_frame_interval_s` if
    not given."""
    o3d = _open3d()

    if dt_s is None:
        dt_s = params.default_frame_interval_s

    reg = o3d.pipelines.registration
    vec = o3d.utility.Vector3dVector
    tgt = o3d.geometry.PointCloud(vec(template_hand @ rotation.T + position))
    src = o3d.geometry.PointCloud(vec(np.asarray(points, np.float64)))
    if normals_hand is not None:
        tgt.normals = vec(normals_hand @ rotation.T)
        est = reg.TransformationEstimationPointToPlane()
        res = _icp(src, tgt, rotation, position, params, est, dt_s)
        if res.ok or not res.slipped:
            return res
    est = reg.TransformationEstimationPointToPoint()
    return _icp(src, tgt, rotation, position, params, est, dt_s)


def _icp(src, tgt, rotation, position, params: ModelParams, estimation, dt_s: float) -> IcpResult:
    o3d = _open3d()

    reg = o3d.pipelines.registration
    r = reg.registration_icp(
        src,
        tgt,
        params.icp_max_distance_m,
        np.eye(4),
        estimation,
        reg.ICPConvergenceCriteria(
            relative_fitness=params.icp_relative_change,
            relative_rmse=params.icp_relative_change,
            max_iteration=params.icp_max_iterations,
        ),
    )
    t = np.asarray(r.transformation)
    # the transform moves the frame onto the template: the hand moved by its inverse
    inv_r = t[:3, :3].T
    inv_t = -inv_r @ t[:3, 3]
    new_rot = inv_r @ rotation
    new_pos = inv_r @ position + inv_t
    step = float(np.linalg.norm(new_pos - position))
    turn = turn_deg(inv_r)
    ok = r.fitness >= params.icp_min_fitness and r.inlier_rmse <= params.icp_max_rmse_m
    reason = "" if ok else f"ICP fitness {r.fitness:.2f}, rmse {r.inlier_rmse * 1000:.1f} mm"
    slipped = False
    if ok and step > params.icp_max_speed_m_s * dt_s:
        ok, slipped, reason = False, True, f"ICP moved the palm {step * 1000:.0f} mm in one frame"
    elif ok and turn > params.icp_max_turn_deg_s * dt_s:
        ok, slipped, reason = False, True, f"ICP turned the palm {turn:.0f}° in one frame"
    return IcpResult(new_rot, new_pos, float(r.fitness), float(r.inlier_rmse), ok, reason, slipped)


__all__ = [
    "IcpResult",
    "detected_pose",
    "detected_rotation",
    "frame_from_axes",
    "palm_points_near",
    "register",
    "template_normals",
]
