"""Model configuration (§2.6) frame by frame: global pose by palm ICP with a residual check
and re-initialisation, kinematic alignment of the chains, cone constraints, smoothing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hpe_cli.model.alignment import CASES, align_hand
from hpe_cli.model.global_pose import (
    detected_pose,
    palm_points_near,
    register,
    template_normals,
)
from hpe_cli.model.hand_model import ANGLE_LIMITS, clamp_angles, forward_kinematics, palm_center
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile
from hpe_cli.model.smoothing import OneEuro, smooth_rotation

# The rest of a finger that is not seen (degrees, ANGLE_NAMES order). The segmentation finds
# every finger that reaches out of the palm, so a finger it misses is folded into the palm
# (or hidden behind it): curled, with DIP = 2/3 PIP; the thumb across the palm.
RELAXED_DEG = np.array(
    [30, 10, 35, 25, 65, 0, 85, 57, 65, 0, 85, 57, 65, 0, 85, 57, 65, 0, 85, 57], dtype=float
)


@dataclass
class ModelFrame:
    """The model in one frame (camera coordinates, metres, radians)."""

    status: str
    joints: np.ndarray = field(default_factory=lambda: np.full((21, 3), np.nan))
    angles: np.ndarray = field(default_factory=lambda: np.full(20, np.nan))
    rotation: np.ndarray | None = None
    position: np.ndarray | None = None
    measured: np.ndarray = field(default_factory=lambda: np.zeros(5, bool))
    cases: np.ndarray = field(default_factory=lambda: np.zeros(5, np.uint8))
    icp_fitness: float = float("nan")
    icp_rmse_m: float = float("nan")
    note: str = ""

    @property
    def quaternion(self) -> np.ndarray:
        """Rotation as (w, x, y, z); NaN without a pose."""
        if self.rotation is None:
            return np.full(4, np.nan)
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(self.rotation).as_quat()[[3, 0, 1, 2]]


class ModelTracker:
    """Carries the model from frame to frame for one calibrated hand."""

    def __init__(self, profile: Profile, params: ModelParams | None = None) -> None:
        self.profile = profile
        self.shape = profile.shape
        self.hand = profile.hand
        self.params = params or ModelParams()
        self.relaxed = clamp_angles(np.deg2rad(RELAXED_DEG))
        self._reset()

    def _reset(self) -> None:
        p = self.params
        self.rotation: np.ndarray | None = None
        self.position: np.ndarray | None = None
        self.template: np.ndarray | None = None
        self.last_fit = (float("nan"), float("nan"))
        self.template_weak = True
        self.angles = np.zeros(20)
        self.f_angles = OneEuro(p.smooth_min_cutoff_hz, p.smooth_beta_angle, p.smooth_d_cutoff_hz)
        self.f_pos = OneEuro(p.smooth_min_cutoff_hz, p.smooth_beta_position, p.smooth_d_cutoff_hz)
        self.f_rot = OneEuro(p.smooth_min_cutoff_hz, p.smooth_beta_angle, p.smooth_d_cutoff_hz)

    def _init_from_detection(self, res) -> None:
        rot, pos = detected_pose(
            res, self.hand, self.shape, self.rotation, self.params.min_fingers_for_detection
        )
        self.rotation, self.position = rot, pos
        pts = self._palm_now(res, rot, pos)
        self.template = (pts - pos) @ rot
        self.template_n = template_normals(self.template) if len(pts) >= 3 else None
        self.template_weak = not self._reliable(res) or len(pts) < self.params.min_palm_points
        for f in (self.f_angles, self.f_pos, self.f_rot):
            f.reset()

    def _palm_now(self, res, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """The frame's palm points around the palm predicted by the pose (rot, pos)."""
        pc = palm_center(self.shape, rot, pos)
        band = 0.5 * self.shape.palm_thickness + self.params.palm_band_m
        r = 1.1 * self.shape.extra.get("palm_r", res.pre.palm_radius_m)
        return palm_points_near(res, pc, rot[:, 2], r, band, self.params.palm_template_points)

    def _reliable(self, res) -> bool:
        """Whether the frame's own detection can set the pose: enough fingers to trust the
        palm circle and the thumb's side, and an open palm to build the template from."""
        n_tips = int(np.isfinite(res.fingertips[:, 0]).sum())
        return n_tips >= self.params.min_fingers_for_detection

    def _turn_toward_detection(self, res, rot: np.ndarray) -> np.ndarray:
        """ICP pins the palm's plane and position, but hardly its turn about the palm normal
        (a smooth patch slides on itself): move that turn a fraction of the way toward the
        frame's detected carpus → palm direction."""
        det, _ = detected_pose(
            res, self.hand, self.shape, rot, self.params.min_fingers_for_detection
        )
        z = rot[:, 2]
        y_det = det[:, 1] - z * (det[:, 1] @ z)
        y_det /= np.linalg.norm(y_det)
        phi = np.arctan2(np.cross(rot[:, 1], y_det) @ z, rot[:, 1] @ y_det)
        from scipy.spatial.transform import Rotation

        turn = Rotation.from_rotvec(z * self.params.detection_gain * phi).as_matrix()
        return turn @ rot

    def _track_pose(self, res) -> tuple[str, str]:
        """Global pose from the previous one by ICP of the palm onto the template; else a
        re-initialisation from a reliable detection; else the pose is held."""
        p = self.params
        reliable = self._reliable(res)
        if self.template_weak and reliable:
            self._init_from_detection(res)
            return "reinitialised", "template rebuilt from an open hand"
        pts = self._palm_now(res, self.rotation, self.position)
        self.last_fit = (float("nan"), float("nan"))
        if len(pts) < p.min_palm_points:
            note = f"{len(pts)} palm points"
        else:
            icp = register(self.template, pts, self.rotation, self.position, p, self.template_n)
            self.last_fit = (icp.fitness, icp.rmse_m)
            pc = palm_center(self.shape, icp.rotation, icp.position)
            off = float(np.linalg.norm(pc - res.pre.palm_center))
            if icp.ok and off <= p.max_palm_disagreement_m:
                rot = icp.rotation
                if reliable:
                    rot = self._turn_toward_detection(res, rot)
                pc = palm_center(self.shape, icp.rotation, icp.position)
                self.rotation = rot
                self.position = pc - rot @ (self.shape.mirror @ self.shape.palm_center)
                return "ok", ""
            note = icp.reason or f"ICP palm {off * 1000:.0f} mm from the detected palm"
        if reliable:
            self._init_from_detection(res)
            return "reinitialised", note
        return "held", note + "; global pose held"

    def update(self, res, t_s: float) -> ModelFrame:
        """One pipeline result (hpe_cli.pipeline.tracker.FrameResult) at time t_s (s)."""
        if res.pre is None or res.seg is None:
            self._reset()
            return ModelFrame(res.status)
        p = self.params
        status, note = "ok", ""
        fit = rmse = float("nan")
        if self.template is None:
            self._init_from_detection(res)
            status = "reinitialised"
        else:
            status, note = self._track_pose(res)
            fit, rmse = self.last_fit
        rot, pos = self.rotation, self.position
        paths = self._paths_in_hand_frame(res, rot, pos)
        reach = self.shape.bones.sum(axis=1) + p.max_reach_excess_m
        for f in range(5):
            # a tip beyond the chain's reach belongs to another finger (or to nothing)
            if (
                paths[f] is not None
                and np.linalg.norm(paths[f][0] - self.shape.roots[f]) > reach[f]
            ):
                paths[f] = None
        angles, al = align_hand(self.shape, paths, self.angles)
        measured = np.array([a.case != "none" for a in al])
        decay = 1.0 / max(p.relax_frames, 1)
        for f in np.flatnonzero(~measured):
            s = slice(4 * f, 4 * f + 4)
            angles[s] = self.angles[s] + decay * (self.relaxed[s] - self.angles[s])
        self.angles = angles
        if p.smoothing:
            angles = np.clip(self.f_angles(angles, t_s), ANGLE_LIMITS[:, 0], ANGLE_LIMITS[:, 1])
            pos = self.f_pos(pos, t_s)
            rot = smooth_rotation(self.f_rot, rot, t_s)
        joints, _ = forward_kinematics(self.shape, angles, rot, pos)
        cases = np.array([CASES.index(a.case) for a in al], dtype=np.uint8)
        return ModelFrame(status, joints, angles, rot, pos, measured, cases, fit, rmse, note)

    def _paths_in_hand_frame(self, res, rot: np.ndarray, pos: np.ndarray) -> list:
        """Each finger's centred path moved onto the bone axis and into the right-hand frame,
        tip first, with the tip joint as its first point."""
        m = self.shape.mirror
        off = self.params.finger_axis_offset_m
        out: list[np.ndarray | None] = []
        for f in range(5):
            path = res.paths[f]
            if path is None or len(path) < 2 or not np.isfinite(res.fingertips[f]).all():
                out.append(None)
                continue
            q = np.concatenate([res.fingertips[f][None], path[1:]])
            q = q * (1.0 + off / np.linalg.norm(q, axis=1, keepdims=True))
            out.append(((q - pos) @ rot) @ m)
        return out


__all__ = ["RELAXED_DEG", "ModelFrame", "ModelTracker"]
