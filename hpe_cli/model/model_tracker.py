"""Model configuration (§2.6) frame by frame: global pose by palm ICP with a residual check
and re-initialisation, kinematic alignment of the chains, cone constraints, smoothing."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hpe_cli.model.alignment import (
    COUPLING,
    align_hand,
    chain_reach,
    curl_angles,
    hidden_curl,
    hidden_thumb,
)
from hpe_cli.model.global_pose import (
    detected_pose,
    detected_rotation,
    palm_points_near,
    register,
    stretch_shift,
    template_normals,
)
from hpe_cli.model.hand_model import (
    ANGLE_LIMITS,
    CHAINS,
    clamp_angles,
    forward_kinematics,
    palm_center,
    wrist_for_palm_center,
)
from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import Profile
from hpe_cli.model.smoothing import OneEuro, smooth_rotation

if TYPE_CHECKING:
    from hpe_cli.core.camera import Camera

# The rest of a finger that is not seen (degrees, ANGLE_NAMES order). The segmentation finds
# every finger that reaches out of the palm, so a finger it misses is folded into the palm
# (or hidden behind it): curled, with DIP = 2/3 PIP; the thumb across the palm.
RELAXED_DEG = np.array(
    [30, 10, 35, 25, 65, 0, 85, 57, 65, 0, 85, 57, 65, 0, 85, 57, 65, 0, 85, 57], dtype=float
)


# each chain's first joint's (flexion, abduction) ranges (5, 2, 2) rad (min, max)
_FIRST_JOINT_RANGES = ANGLE_LIMITS.reshape(5, 4, 2)[:, :2]


def _extended(
    path: np.ndarray, arc: np.ndarray, length_m: float, step_m: float, jump_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """A fingertip path (N, 3) m, tip first, with its arc lengths (N,) m, cut before its
    first step longer than `jump_m` and then continued straight (in its tip → end direction)
    to `length_m` of arc in steps of `step_m`; unchanged if it has no such step.

    A geodesic path ends at the palm centre. When the palm circle sits off the palm (on a
    folded thumb, on fingers held together), a stretched finger's path leaves the finger
    halfway down in one long step to that centre, and only the finger's own line, continued,
    passes the knuckle it comes from."""
    jump = np.flatnonzero(np.diff(arc) > jump_m)
    if not len(jump):
        return path, arc
    # the path's step to a palm centre far off the finger is not on the finger
    path, arc = path[: jump[0] + 1], arc[: jump[0] + 1]
    if len(path) < 2 or arc[-1] >= length_m or step_m <= 0:
        return path, arc
    d = path[-1] - path[0]
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        return path, arc
    s = np.arange(step_m, length_m - arc[-1] + step_m, step_m)
    more = path[-1] + s[:, None] * (d / n)
    return np.concatenate([path, more]), np.concatenate([arc, arc[-1] + s])


@dataclass
class ModelFrame:
    """The model in one frame (camera coordinates, metres, radians)."""

    status: str
    joints: np.ndarray = field(default_factory=lambda: np.full((21, 3), np.nan))
    angles: np.ndarray = field(default_factory=lambda: np.full(20, np.nan))
    rotation: np.ndarray | None = None
    position: np.ndarray | None = None
    measured: np.ndarray = field(default_factory=lambda: np.zeros(5, bool))
    cases: tuple[str, ...] = ("none",) * 5  # alignment case per finger (alignment.CASES)
    icp_fitness: float = float("nan")
    icp_rmse_m: float = float("nan")
    note: str = ""
    fingertips: np.ndarray = field(default_factory=lambda: np.full((5, 3), np.nan))

    @property
    def quaternion(self) -> np.ndarray:
        """Rotation as (w, x, y, z); NaN without a pose."""
        if self.rotation is None:
            return np.full(4, np.nan)
        from hpe_cli.model.rotations import quaternion_xyzw

        return quaternion_xyzw(self.rotation)[[3, 0, 1, 2]]


class ModelTracker:
    """Carries the model from frame to frame for one calibrated hand."""

    def __init__(
        self, profile: Profile, params: ModelParams | None = None, camera: Camera | None = None
    ) -> None:
        """`camera` (the capture's) lets a finger that is not seen curl to fit the depth."""
        self.profile = profile
        self.camera = camera
        self.shape = profile.shape
        self.hand = profile.hand
        self.params = params or ModelParams()
        self.relaxed = clamp_angles(np.deg2rad(RELAXED_DEG))
        # the hand curled as a fit start tries it (a curl of 1 is a fist)
        p = self.params
        curls = np.linspace(p.fit_start_min_curl, 1.0, p.fit_start_curl_steps)
        curled = np.repeat(self.relaxed[None], len(curls), axis=0)
        for f in range(1, 5):
            curled[:, 4 * f : 4 * f + 4] = curl_angles(f, curls, 0.0)
        self.curled_joints, _ = forward_kinematics(self.shape, curled)
        self._fit_now = False  # start_by_fit: a fresh start may fit the depth
        reach = [chain_reach(self.shape, f, p.reach_grid_steps) for f in range(5)]
        self.nearest = np.array([r[0] for r in reach])
        # the ranges (5, 2, 2) rad (flexion, abduction; min, max) a candidate's direction from
        # each chain's root must fit: the first joint's, but for the thumb the flexion its tip
        # reaches with the MCP and IP flexed as well (its first bone is the metacarpal)
        self.first_ranges = _FIRST_JOINT_RANGES.copy()
        self.first_ranges[0, 0] = reach[0][1]
        self._reset()

    def _reset(self) -> None:
        p = self.params
        self.rotation: np.ndarray | None = None
        self.position: np.ndarray | None = None
        self.template: np.ndarray | None = None
        self.normals: np.ndarray | None = None
        self.last_fit = (float("nan"), float("nan"))
        self.refused = False
        self.template_weak = True
        self.fitted = False  # the template is the hand's whole visible surface (a fit start)
        self.last_t = float("nan")
        self.last: ModelFrame | None = None
        self.angles = np.zeros(20)
        self.f_angles = OneEuro(p.smooth_min_cutoff_hz, p.smooth_beta_angle, p.smooth_d_cutoff_hz)
        self.f_pos = OneEuro(p.smooth_min_cutoff_hz, p.smooth_beta_position, p.smooth_d_cutoff_hz)
        # quaternion components change at about half the rotation's angular speed
        self.f_rot = OneEuro(
            p.smooth_min_cutoff_hz, 2.0 * p.smooth_beta_angle, p.smooth_d_cutoff_hz
        )

    def _init_from_detection(self, res, keep_palm: bool = False) -> None:
        """Pose, palm template and filters from the frame's own detection; with `keep_palm`,
        the palm centre stays where the tracked pose has it (only the orientation is
        detected)."""
        prev_pc = None
        if keep_palm and self.rotation is not None:
            prev_pc = palm_center(self.shape, self.rotation, self.position)
        p = self.params
        rot, pos = self._detected(res, self.rotation)
        if prev_pc is not None:
            pos = wrist_for_palm_center(self.shape, rot, prev_pc)
        elif p.side_test and self.camera is not None:
            rot, pos = self._better_side(res, rot, pos)
        self._init_pose(res, rot, pos)

    def _init_pose(self, res, rot: np.ndarray, pos: np.ndarray, fitted: bool = False) -> None:
        """Pose (rot, pos), palm template and filters, the template from the frame's palm
        points around that pose; with `fitted` (a fit start: the palm may be hidden behind
        the fingers), from the hand's whole visible surface there."""
        p = self.params
        self.rotation, self.position, self.fitted = rot, pos, fitted
        pts = self._palm_now(res, rot, pos)
        self.template = (pts - pos) @ rot
        self.normals = (
            template_normals(self.template, p.palm_normal_radius_m, p.palm_normal_neighbours)
            if len(pts) >= p.min_template_normal_points
            else None
        )
        self.template_weak = not self._reliable(res) or len(pts) < p.min_palm_points
        for f in (self.f_angles, self.f_pos, self.f_rot):
            f.reset()

    def _palm_now(self, res, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """The frame's palm points around the palm predicted by the pose (rot, pos)."""
        pc = palm_center(self.shape, rot, pos)
        band = 0.5 * self.shape.palm_thickness + self.params.palm_band_m
        if self.fitted:
            band += self.params.fit_start_depth_m
        r = self.params.palm_search_ratio * self.shape.extra.get("palm_r", res.pre.palm_radius_m)
        return palm_points_near(res, pc, rot[:, 2], r, band, self.params.palm_template_points)

    def _out_of_palm(
        self,
        res,
        tips: np.ndarray,
        fraction: float,
        centre: np.ndarray | None = None,
        radius_m: float | None = None,
    ) -> np.ndarray:
        """Which tips (N, 3) lie farther from the palm centre than the palm radius plus
        `fraction` of a finger (a NaN tip does not); the frame's palm circle unless `centre`
        (3,) m and `radius_m` are given."""
        finger = float(np.median(self.shape.finger_lengths))
        if centre is None or radius_m is None:
            centre, radius_m = res.pre.palm_center, res.pre.palm_radius_m
        reach = radius_m + fraction * finger
        with np.errstate(invalid="ignore"):
            return np.linalg.norm(tips - centre, axis=1) >= reach

    def _n_stretched(self, res) -> int:
        """How many of the frame's fingertip candidates are stretched out of the palm."""
        if res.tips is None or not len(res.tips.tips):
            return 0
        tips = np.asarray(res.tips.tips)
        return int(self._out_of_palm(res, tips, self.params.stretched_fraction).sum())

    def _reliable(self, res) -> bool:
        """Whether the frame's own detection can set the pose: enough fingers stretched out
        of the palm (tips farther from the palm centre than the palm radius plus
        `stretched_fraction` of a finger) to trust the palm circle, its direction and the
        thumb's side. Knuckles of a fist are candidates too, but they lie close to the palm."""
        return self._n_stretched(res) >= self.params.min_fingers_for_detection

    def _keep_stretched_tips(
        self,
        res,
        tips: np.ndarray,
        rot: np.ndarray,
        pos: np.ndarray,
        knuckles: np.ndarray | None = None,
    ) -> np.ndarray:
        """The fingertips to report: the model's assignment, plus each pipeline tip that is
        clearly a finger stretched out of the palm and not yet reported (the model declined
        to align it, or aligned it as a knuckle that its chain could not reach as a tip), in
        its pipeline slot if free, else in the nearest free slot; not one of `knuckles`
        (K, 3), the path ends the model aligned as knuckles within their chains' reach.

        Out of the palm means out of the frame's palm circle, and, where that circle lies
        off the model's palm at (rot, pos) by more than its calibrated radius, out of the
        model's palm too: under a fist the frame's circle may lie on the forearm, and the
        fist's knuckles then lie a finger's length from it."""
        out = tips.copy()
        p = self.params
        same = p.same_tip_m
        far = self._out_of_palm(res, res.fingertips, p.reported_fraction)
        pc = palm_center(self.shape, rot, pos)
        palm_r = self.shape.extra.get("palm_r", res.pre.palm_radius_m)
        if np.linalg.norm(res.pre.palm_center - pc) > palm_r:
            far &= self._out_of_palm(res, res.fingertips, p.reported_fraction, pc, palm_r)
        for f in np.flatnonzero(far):
            t = res.fingertips[f]
            used = np.isfinite(out[:, 0])
            if used.any() and np.linalg.norm(out[used] - t, axis=1).min() < same:
                continue
            if knuckles is not None and len(knuckles):
                if np.linalg.norm(knuckles - t, axis=1).min() < same:
                    continue
            free = np.flatnonzero(~used)
            if free.size:
                out[free[np.argmin(np.abs(free - f))]] = t
        return out

    def _could_start(self, res) -> bool:
        """Whether a fresh detection may start the model: fingers stretched out of the palm
        around a palm circle of the calibrated size (a head found while the hand is away has
        a larger one). A hand that enters as a fist is picked up once it opens."""
        palm_r = self.shape.extra.get("palm_r")
        if palm_r is not None:
            ratio = res.pre.palm_radius_m / palm_r
            if abs(ratio - 1.0) > self.params.max_palm_radius_change:
                return False
        return self._reliable(res)

    def _turn_toward_detection(self, res, rot: np.ndarray) -> np.ndarray:
        """ICP pins the palm's plane and position, but hardly its turn about the palm normal
        (a smooth patch slides on itself): move that turn a fraction of the way toward the
        frame's detected carpus → palm direction."""
        from hpe_cli.model.rotations import matrix_of_rotvec

        p = self.params
        det = detected_rotation(
            res, self.hand, rot, p.min_fingers_for_detection, p.min_fingers_for_thumb_side
        )
        z = rot[:, 2]
        y_det = det[:, 1] - z * (det[:, 1] @ z)
        y_det /= np.linalg.norm(y_det)
        phi = np.arctan2(np.cross(rot[:, 1], y_det) @ z, rot[:, 1] @ y_det)
        turn = matrix_of_rotvec(z * p.detection_gain * phi)
        return turn @ rot

    def _slide_toward(self, pc: np.ndarray, detected: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """ICP of a smooth palm patch also hardly pins where along the palm's plane it lies
        (point to plane, it slides on itself): move the palm centre pc (3,) m that fraction
        `detection_gain` of the way toward the detected one, within the plane of unit
        `normal`."""
        d = detected - pc
        return pc + self.params.detection_gain * (d - (d @ normal) * normal)

    def _track_pose(self, res, dt_s: float) -> tuple[str, str]:
        """Global pose from the previous one by ICP of the palm onto the template; else a
        re-initialisation from a reliable detection (or from a fit start that explains the
        depth better, `_fit_instead`, as on a fresh start); else the pose moved to fit the
        depth (`_fit_held`); else it is held."""
        p = self.params
        self.last_fit = (float("nan"), float("nan"))
        self.refused = False  # a detection was refused: it fits the depth worse
        reliable = self._reliable(res)
        # a fitted start's pose gives way to a detection only if that explains the depth as
        # well (a fist's knuckles around a palm circle on the forearm look like fingers)
        if self.template_weak and reliable and (not self.fitted or self._detection_explains(res)):
            self._init_from_detection(res)
            return "reinitialised", "template rebuilt from an open hand"
        pts = self._palm_now(res, self.rotation, self.position)
        if len(pts) < p.min_palm_points:
            note = f"{len(pts)} palm points"
        else:
            icp = register(self.template, pts, self.rotation, self.position, p, self.normals, dt_s)
            self.last_fit = (icp.fitness, icp.rmse_m)
            pc = palm_center(self.shape, icp.rotation, icp.position)
            det = self._detected(res, self.rotation)
            det_pc = palm_center(self.shape, *det)
            d = pc - det_pc
            if self.fitted:
                # the detected palm centre lies on the fingers in front of a hidden palm
                ray = det_pc / np.linalg.norm(det_pc)
                d = d - (d @ ray) * ray
            off = float(np.linalg.norm(d))
            if icp.ok and off <= p.max_palm_disagreement_m:
                rot = icp.rotation
                if reliable:
                    rot = self._turn_toward_detection(res, rot)
                    pc = self._slide_toward(pc, det_pc, rot[:, 2])
                self.rotation = rot
                self.position = wrist_for_palm_center(self.shape, rot, pc)
                return "ok", ""
            note = icp.reason or f"ICP palm {off * 1000:.0f} mm from the detected palm"
            if icp.ok:
                # the palm fits where the hand was, but the frame's palm circle lies elsewhere
                # (on the forearm, the wrist, folded fingers): the fingers tell which is the
                # hand. The fitted palm is kept unless the detection explains as many more
                # fingers, and as many in all, as a detected pose needs to override the
                # tracked one (a fist's knuckles fit as fingertips of a palm on the forearm),
                # and explains the depth as well (`_fits_worse`)
                n_icp = self._n_fit(res, icp.rotation, icp.position)
                n_det = self._n_fit(res, *det)
                fits = f"{n_icp} fingers fit it, {n_det} the detection"
                if n_det - n_icp < p.override_extra_fingers or n_det < p.min_fingers_to_override:
                    self.rotation, self.position = icp.rotation, icp.position
                    return "ok", f"{note}: kept, {fits}"
                if self._fits_worse(res, (icp.rotation, icp.position), det):
                    self.rotation, self.position = icp.rotation, icp.position
                    self.refused = True
                    return "ok", f"{note}: kept, {fits}, which fits the depth worse"
                note += f": {fits}"
        prev_pc = palm_center(self.shape, self.rotation, self.position)
        jump = float(np.linalg.norm(res.pre.palm_center - prev_pc))
        if jump > p.max_hand_speed_m_s * dt_s + p.max_palm_disagreement_m:
            # a hand does not jump that far in one frame: this is something else (the head,
            # the other hand); the model stops until the hand is found again
            return "lost", f"detection {jump * 1000:.0f} mm from the hand"
        if reliable and self._could_start(res):
            n_held = self._n_fit(res, self.rotation, self.position)
            det = self._detected(res, self.rotation)
            n_det = self._n_fit(res, *det)
            # a detection whose own pose explains fewer fingers than a fresh start needs
            # (its palm circle on the forearm, its forearm the wrong way) does not restart
            if n_det >= max(n_held, p.min_fingers_for_detection):
                if not self._fits_worse(res, (self.rotation, self.position), det):
                    self._init_from_detection(res)
                    # as a fresh start does: a fist's knuckles around a palm circle on the
                    # forearm look like stretched fingers, and a fit may explain it better
                    started = self._start_instead(res)
                    return "reinitialised", f"{note}; {started}" if started else note
                # a fist's knuckles around a palm circle on the forearm fit as fingers
                self.refused = True
                return "held", f"{note}; the detection fits the depth worse: global pose held"
            note += f"; {n_held} fingers fit the held pose, {n_det} the detection"
        fitted = self._fit_held(res) if p.held_fit and self.camera is not None else None
        if fitted is not None:
            return "ok", f"{note}; fitted to the depth ({fitted * 1000:.1f} mm)"
        return "held", note + "; global pose held"

    def _fit_held(self, res) -> float | None:
        """The tracked pose, which neither the palm ICP nor a detection could place, moved
        by the fit start's local search on the depth both ways (`_polish`, its fingers
        posed the way that fits the held pose best) where that agrees better by
        `held_fit_margin_m`: a palm turning edge-on leaves ICP too few palm points, and the
        hand turns on. Sets the pose and returns its disagreement (m); None: hold it."""
        fit = self._fit_frame(res)
        if fit is None:
            return None
        costs, _ = self._fit_costs(res, self.rotation, self.position, fit)
        way = int(np.argmin(costs))
        held = costs[way]
        cost, _, rot, pos = self._polish(res, fit, held, None, self.rotation, self.position, (way,))
        if cost > held - self.params.held_fit_margin_m:
            return None
        self.rotation, self.position = rot, pos
        return cost

    def _detection_explains(self, res) -> bool:
        """Whether the frame's detected pose agrees with the depth (`_fit_cost`) at least as
        well as the tracked pose."""
        seen = self._fit_frame(res)
        if seen is None:
            return True
        rot, pos = self._detected(res, self.rotation)
        held = self._fit_cost(res, self.rotation, self.position, seen)
        return self._fit_cost(res, rot, pos, seen) <= held

    def _detected(self, res, prev_rotation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The frame's own detected pose (rotation, wrist position, camera m)."""
        p = self.params
        rot, pos = detected_pose(
            res,
            self.hand,
            self.shape,
            prev_rotation,
            p.min_fingers_for_detection,
            p.min_fingers_for_thumb_side,
        )
        return rot, self._shifted(res, rot, pos)

    def _better_side(self, res, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The detected pose (rot, pos) or the same hand turned 180° about its axis (the other
        face toward the camera), whichever explains the frame's hand surface better by more
        than `side_margin_m` (model.explained_depth): the thumb that sets the side may be
        another finger (a little finger when the thumb is folded). The other face must also
        fit as many of the fingertip candidates: curled, the fingers it leaves without one
        can lie over the depth about as well as the fingers that reach them."""
        alt = rot @ np.diag([-1.0, 1.0, -1.0])
        alt_pos = self._shifted(
            res, alt, wrist_for_palm_center(self.shape, alt, res.pre.palm_center)
        )
        cost, n_fit = self._unexplained(res, rot, pos)
        cost_alt, n_fit_alt = self._unexplained(res, alt, alt_pos)
        if cost_alt < cost - self.params.side_margin_m and n_fit_alt >= n_fit:
            return alt, alt_pos
        return rot, pos

    def _unexplained(self, res, rot: np.ndarray, pos: np.ndarray) -> tuple[float, int]:
        """Mean distance (m) of the frame's hand points to the model posed at (rot, pos), its
        fingers aligned to the candidates they fit and the others curled to fit the depth,
        and how many fingers fit a candidate."""
        from hpe_cli.model.explained_depth import unexplained_m

        paths, tips = self._assign(res, rot, pos, thumb_reach=False)
        angles, *_ = self._pose_chains(res, rot, pos, paths, tips, self.relaxed, gain=1.0)
        joints, _ = forward_kinematics(self.shape, angles, rot, pos)
        far = unexplained_m(self.shape, joints, res.seg.points, self.params.unexplained_clip_m)
        return far, sum(q is not None for q in paths)

    def start_by_fit(self, res, t_s: float) -> ModelFrame | None:
        """Start the model on this frame (res at t_s s) even if it shows fewer stretched
        fingers than a detection needs, by fitting the depth (`_fit_start`): the frame's
        model, or None (and no start) when no placement fits."""
        if self.template is not None:
            return None
        self._fit_now = True
        try:
            mf = self.update(res, t_s)
        finally:
            self._fit_now = False
        return mf if mf.rotation is not None else None

    def _fit_start(
        self, res, fit=None, polish: bool = True
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """A start for a hand with fewer stretched fingers than a detection needs (a fist, a
        pointing hand): the placement (rotation, wrist) of the model, the detected
        orientation (and the one along the forearm's axis, `fit_start_forearm_axis`) turned
        about the palm normal and about the hand's axis, moved along the axis and away from
        the camera, that agrees best with the frame's depth both ways
        (`_fit_cost`), and that disagreement (m). A coarse grid of placements is scored
        with the fingers curled (explained_depth.rigid_fit_costs, from
        `fit_start_min_curl` to a fist), the best `fit_start_refine` refined by a local
        search, and those scored again with their fingers aligned to the candidates they
        fit and the others curled to fit the depth; the best of them, with `polish` (and
        `fit_start_polish`), moved by a local search on that score (`_polish`). None when
        even the best disagrees by more than `fit_start_max_cost_m` or leaves more than
        `fit_start_max_far_fraction` of the hand's points farther than `fit_start_far_m`
        from the model (not a hand: a desk edge, an arm, a lap), or when the palm circle is
        not of the calibrated size. `fit`: the frame's `_fit_frame`, if already made."""
        from hpe_cli.model.explained_depth import model_capsules, surface_distance
        from hpe_cli.model.rotations import matrices_about, turn_deg

        p, pre = self.params, res.pre
        if not p.fit_start or self.camera is None or res.seg is None:
            return None
        palm_r = self.shape.extra.get("palm_r")
        if palm_r is not None and abs(pre.palm_radius_m / palm_r - 1.0) > p.max_palm_radius_change:
            return None
        fit = fit if fit is not None else self._fit_frame(res)
        if fit is None:
            return None
        pts = fit[0]
        forearm = (p.forearm_radius_m, p.forearm_length_m)
        base = detected_rotation(
            res, self.hand, None, p.min_fingers_for_detection, p.min_fingers_for_thumb_side
        )
        # with a few fingertips found, the detected orientation keeps the palm normal and
        # squares to it the axis from the carpus to the palm circle's centre; on a fist or a
        # pointing hand the normal is measured partly on the folded fingers and the circle
        # may lie on them, and either tilts the axis toward or away from the camera, a turn
        # the grid does not try. The forearm's axis in the image (as with fewer fingertips)
        # is a second guess unless within a tilt step of it
        guesses = [base]
        if p.fit_start_forearm_axis:
            # more fingertips than a frame has: the axis from the forearm
            n_all = len(res.fingertips) + 1
            arm = detected_rotation(res, self.hand, None, n_all, p.min_fingers_for_thumb_side)
            if turn_deg(arm @ base.T) >= p.fit_start_tilt_step_deg:
                guesses.append(arm)
        # a fist's or a pointing hand's outline does not tell which side of the palm faces
        # the camera: each guess and the other side, turned about the hand's axis
        bases = np.stack([g for b in guesses for g in (b, b @ np.diag([-1.0, 1.0, -1.0]))])
        ray = pre.palm_center / np.linalg.norm(pre.palm_center)
        mpc = self.shape.mirror @ self.shape.palm_center

        def place(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Placements (rotations, wrists) of q (K, 5): turn about the palm normal and
            about the hand's axis (rad), shift along the axis and depth behind the surface,
            and the base (`bases`: each guess's detected palm side, then its other side)."""
            rot = np.empty((len(q), 3, 3))
            for side, b in enumerate(bases):
                k = q[:, 4] == side
                rot[k] = matrices_about(b[:, 2], q[k, 0]) @ matrices_about(b[:, 1], q[k, 1]) @ b
            pc = pre.palm_center + q[:, 2:3] * rot[:, :, 1] + q[:, 3:4] * ray
            return rot, pc - rot @ mpc

        def costs(q: np.ndarray, joints: np.ndarray) -> np.ndarray:
            rots, poss = place(q)
            return np.stack([self._rigid_costs(j, rots, poss, fit) for j in joints]).min(axis=0)

        # a coarse grid (steps doubled, fingers three quarters curled), then each of the
        # best placements refined by a local search that halves its steps twice
        lo = np.array([-p.fit_start_turn_deg, -p.fit_start_tilt_deg, 0.0, 0.0])
        hi = np.array(
            [p.fit_start_turn_deg, p.fit_start_tilt_deg, p.fit_start_shift_m, p.fit_start_depth_m]
        )
        lo[:2], hi[:2] = np.deg2rad(lo[:2]), np.deg2rad(hi[:2])
        lo[2] = -hi[2]
        # the palm circle of a fist may lie on the forearm: the palm centre lies anywhere
        # up to its distance from the knuckles short of the hand's free end
        free_end = float(((pts - pre.palm_center) @ base[:, 1]).max())
        knuckles = float(self.shape.roots[2, 1] - self.shape.palm_center[1])
        hi[2] = max(hi[2], free_end - knuckles)
        step = np.array(
            [
                np.deg2rad(p.fit_start_turn_step_deg),
                np.deg2rad(p.fit_start_tilt_step_deg),
                p.fit_start_step_m,
                p.fit_start_step_m,
            ]
        )
        # a step of 0 leaves its axis unsearched
        axes = [
            np.arange(lo[i], hi[i] + 1e-9, 2 * step[i]) if step[i] > 0 else np.zeros(1)
            for i in range(4)
        ] + [np.arange(len(bases), dtype=np.float64)]
        grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        mid = self.curled_joints[len(self.curled_joints) // 2][None]
        coarse = costs(grid, mid)
        lo, hi, step = np.append(lo, 0.0), np.append(hi, len(bases) - 1.0), np.append(step, 0.0)
        moves = np.concatenate([np.eye(5), -np.eye(5)])[[0, 1, 2, 3, 5, 6, 7, 8]]
        found = []
        # the best of each side: a side's best may lie just off the grid of the other's
        order = np.argsort(coarse)
        sides = range(len(bases))
        best_k = [order[grid[order, 4] == side][: p.fit_start_refine] for side in sides]
        for k in np.concatenate(best_k):
            q, c = grid[k], costs(grid[k][None], self.curled_joints)[0]
            for h in (step, step / 2, step / 4):
                while True:
                    near = np.clip(q + moves * h, lo, hi)
                    cn = costs(near, self.curled_joints)
                    if cn.min() >= c:
                        break
                    q, c = near[int(np.argmin(cn))], float(cn.min())
            found.append(q)
        rots, poss = place(np.array(found))
        best = min(
            (
                (*self._fit_cost(res, rot, pos, fit, joints=True), rot.copy(), pos.copy())
                for rot, pos in zip(rots, poss, strict=True)
            ),
            key=lambda b: b[0],
        )
        cost, joints, rot, pos = best
        if polish and p.fit_start_polish:
            cost, joints, rot, pos = self._polish(res, fit, cost, joints, rot, pos)
        if cost > p.fit_start_max_cost_m:
            return None
        # a hand's points lie on the hand: a fit that leaves many far from it is on
        # something else (an arm, a lap) that the curled model happens to cover in part
        far = surface_distance(pts, *model_capsules(self.shape, pos + joints @ rot.T, *forearm))
        if np.mean(far > p.fit_start_far_m) > p.fit_start_max_far_fraction:
            return None
        return cost, rot, pos

    def _polish(
        self,
        res,
        fit: tuple,
        cost: float,
        joints: np.ndarray | None,
        rot: np.ndarray,
        pos: np.ndarray,
        ways: tuple[int, ...] = (0, 1),
    ) -> tuple[float, np.ndarray | None, np.ndarray, np.ndarray]:
        """A fit start's best placement (rot, wrist pos, its `_fit_cost` and joints, or None
        where the caller needs no joints back) moved by a local search on `_fit_cost` itself,
        fingers aligned and curled to fit as they are posed: turns about the hand's three
        axes through the palm centre and shifts along them, `fit_start_turn_step_deg` and
        `fit_start_step_m`, halved twice. The grid before it scores a rigid curled hand,
        whose optimum lies off the posed hand's (a fist's thumb folded otherwise, a palm
        thicker than the model's). `ways`: how `_fit_costs` may pose the fingers. Returns the
        same four (the joints None only if given None and nothing moved)."""
        from hpe_cli.model.rotations import matrices_about

        p = self.params
        turn, shift = np.deg2rad(p.fit_start_turn_step_deg), p.fit_start_step_m
        for k in (1.0, 0.5, 0.25):
            while True:
                pc = palm_center(self.shape, rot, pos)
                tries = []
                for ax in range(3):
                    for sign in (1.0, -1.0):
                        r2 = matrices_about(rot[:, ax], np.array([sign * k * turn]))[0] @ rot
                        tries.append((r2, wrist_for_palm_center(self.shape, r2, pc)))
                        tries.append((rot, pos + sign * k * shift * rot[:, ax]))
                scored = [(*self._fit_cost(res, r, w, fit, True, ways), r, w) for r, w in tries]
                c, j, r, w = min(scored, key=lambda b: b[0])
                if c >= cost:
                    break
                cost, joints, rot, pos = c, j, r, w
        return cost, joints, rot, pos

    def _fit_instead(self, res) -> tuple[float, np.ndarray, np.ndarray] | None:
        """A fit start (`_fit_start`) for a fresh start or a re-initialisation on a
        detection, when it explains the depth better than the detected pose just set by
        `fit_instead_margin_m`: a fist's knuckles and thumb around a palm circle on the
        forearm look like stretched fingers. The two are compared before the fit's polish
        (`_polish`, which the detection does not get); the fit taken is polished. The grid's
        best must be a hand (`_fit_start`'s checks) before its polish: checked after it
        instead, 10 more fits replaced detections on seeds 9300… and 9400…, two nearer the
        truth (by 50 and 12 mm), three farther (by 67, 25 and 16 mm; 2026-12-25). None: keep
        the detection."""
        p = self.params
        if not p.fit_instead:
            return None
        fit = self._fit_frame(res)
        if fit is None:
            return None
        start = self._fit_start(res, fit, polish=False)
        if start is None:
            return None
        det = self._fit_cost(res, self.rotation, self.position, fit)
        if start[0] >= det - p.fit_instead_margin_m:
            return None
        if not p.fit_start_polish:
            return start
        cost, _, rot, pos = self._polish(res, fit, start[0], None, start[1], start[2])
        return cost, rot, pos

    def _start_instead(self, res) -> str:
        """The pose just set from a detection replaced by a fit start where `_fit_instead`
        finds one: what the note says of it ("" when the detection stays)."""
        start = self._fit_instead(res)
        if start is None:
            return ""
        self._init_pose(res, start[1], start[2], fitted=True)
        return f"started by fitting the depth ({start[0] * 1000:.1f} mm)"

    def _fits_worse(self, res, held: tuple, other: tuple) -> bool:
        """Whether the pose `other` (rotation, wrist) explains the frame's depth worse than
        the tracked pose `held` by `override_depth_margin_m` (`_fit_cost`); False without a
        fit. Within the margin the depth does not tell (a flat open hand fits about as well
        turned over), and the fingers that fit decide."""
        p = self.params
        fit = self._fit_frame(res) if p.fit_instead else None
        if fit is None:
            return False
        worse = self._fit_cost(res, *other, fit) - self._fit_cost(res, *held, fit)
        return worse > p.override_depth_margin_m

    def depth_fit_m(self, res, joints: np.ndarray) -> float:
        """Both-way disagreement (m) of the model posed as `joints` (21, 3) camera m with the
        frame (`_fit_frame`, `rigid_fit_costs` in place): its hand points to the model with
        its forearm, and the model's surface to the depth; nan without enough points."""
        fit = self._fit_frame(res) if res.seg is not None else None
        if fit is None or not np.isfinite(joints).all():
            return float("nan")
        return float(self._rigid_costs(joints, np.eye(3)[None], np.zeros((1, 3)), fit)[0])

    def _rigid_costs(
        self, joints_hand: np.ndarray, rots: np.ndarray, poss: np.ndarray, fit: tuple
    ) -> np.ndarray:
        """`rigid_fit_costs` (K,) m of the hand posed as `joints_hand` (21, 3) m in the hand
        frame, placed K ways (rots (K, 3, 3), wrists poss (K, 3) camera m), against the frame's
        `_fit_frame`, with the tracker's tolerances and its forearm."""
        from hpe_cli.model.explained_depth import rigid_fit_costs

        p = self.params
        pts, args = fit
        look = (p.unexplained_clip_m, p.hidden_depth_tolerance_m, p.hidden_miss_m)
        forearm = (p.forearm_radius_m, p.forearm_length_m)
        return rigid_fit_costs(self.shape, joints_hand, rots, poss, pts, *args, *look, forearm)

    def _fit_frame(self, res) -> tuple[np.ndarray, tuple] | None:
        """What a fit compares a placement with: at most `fit_start_points` of the frame's
        hand points (N, 3) m, and (depth, mask, project) of its hand crop; None with fewer
        points than `min_palm_points`."""
        p, pre = self.params, res.pre
        pts = np.asarray(res.seg.points, dtype=np.float64)
        if len(pts) < p.min_palm_points:
            return None
        if len(pts) > p.fit_start_points:
            pts = pts[:: -(-len(pts) // p.fit_start_points)]
        return pts, (pre.depth, pre.mask, self._crop_projection(res))

    def _crop_projection(self, res):
        """Camera points (..., 3) m → pixels (..., 2) of the frame's hand crop (`pre.roi`)."""
        cam = self.camera
        origin = np.array(res.pre.roi[:2], dtype=np.float64)

        def project(q: np.ndarray) -> np.ndarray:
            return cam.project(q) - origin

        return project

    def _fit_cost(
        self,
        res,
        rot: np.ndarray,
        pos: np.ndarray,
        fit: tuple,
        joints: bool = False,
        ways: tuple[int, ...] = (0, 1),
    ):
        """Both-way disagreement (m) of the model placed at (rot, pos) with the frame
        (`_fit_frame`), its fingers aligned to the candidates they fit and the others curled
        (the thumb folded) to fit the depth, or every finger curled where that agrees better
        (a fist's knuckles may be taken for fingertips); with `joints`, also those joints
        (21, 3) m in the hand frame."""
        costs, both = self._fit_costs(res, rot, pos, fit, ways)
        k = int(np.argmin(costs))
        return (float(costs[k]), both[k]) if joints else float(costs[k])

    def _fit_costs(
        self, res, rot: np.ndarray, pos: np.ndarray, fit: tuple, ways: tuple[int, ...] = (0, 1)
    ) -> tuple[list[float], np.ndarray]:
        """`_fit_cost`'s disagreements (m) of the ways the model's fingers are posed at (rot,
        pos), and their joints (len(ways), 21, 3) m in the hand frame: way 0 aligns the
        fingers to the candidates they fit and curls the others, way 1 curls every finger."""
        paths, tips = self._assign(res, rot, pos, thumb_reach=False)
        none = [None] * 5
        posed = [
            self._pose_chains(res, rot, pos, none if w else paths, tips, self.relaxed, gain=1.0)[0]
            for w in ways
        ]
        both, _ = forward_kinematics(self.shape, np.stack(posed))
        costs = [float(self._rigid_costs(j, rot[None], pos[None], fit)[0]) for j in both]
        return costs, both

    def _shifted(self, res, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """The wrist of a detected pose (rot, pos) moved along the hand's axis until its most
        stretched finger is straight (global_pose.stretch_shift): the palm circle that placed
        it slides along the palm with the pose."""
        p = self.params
        if not p.stretch_shift or res.fingertips is None:
            return pos
        stretched = self._out_of_palm(res, res.fingertips, p.stretched_fraction)
        tips = res.fingertips[1:][stretched[1:]]  # the thumb's slot: its tip is any finger's
        limit = p.max_shift_palm_ratio * res.pre.palm_radius_m
        dy = stretch_shift(self.shape, rot, pos, tips, limit, p.min_fingers_for_shift)
        return pos + dy * rot[:, 1]

    def _n_fit(self, res, rot: np.ndarray, pos: np.ndarray) -> int:
        """How many of the frame's fingertip candidates fit the model's chains posed by
        (rot, pos), by the plain assignment (`_assign` without gating, where a candidate that
        fits no finger may take one and then fail it): the more cautious count for deciding
        between two poses (gated, a fist's knuckles fit as four fingers of a palm on the
        forearm)."""
        paths, _ = self._assign(res, rot, pos, gate=False, thumb_reach=False)
        return sum(q is not None for q in paths)

    def update(self, res, t_s: float) -> ModelFrame:
        """One pipeline result (hpe_cli.pipeline.frame_pipeline.FrameResult) at time t_s (s)."""
        if res.pre is None or res.seg is None:
            held = self._hold(res, t_s)
            if held is not None:
                return held
            self._reset()
            return ModelFrame(res.status)
        p = self.params
        status, note = "ok", ""
        fit = rmse = float("nan")
        fresh = self.template is None
        fitted = False
        if fresh:
            if not self._could_start(res):
                start = self._fit_start(res) if self._fit_now else None
                if start is None:
                    return ModelFrame("no_hand", note="not the calibrated hand")
                self._init_pose(res, start[1], start[2], fitted=True)
                fitted = True
                note = f"started by fitting the depth ({start[0] * 1000:.1f} mm)"
            else:
                self._init_from_detection(res)
            status = "reinitialised"
        else:
            dt = (
                t_s - self.last_t
                if np.isfinite(t_s - self.last_t) and t_s > self.last_t
                else p.default_frame_interval_s
            )
            status, note = self._track_pose(res, dt)
            if status == "lost":
                self._reset()
                return ModelFrame("no_hand", note=note)
            fit, rmse = self.last_fit
        self.last_t = t_s
        rot, pos = self.rotation, self.position
        paths, tips = self._assign(res, rot, pos)
        n_fit = sum(q is not None for q in paths)
        if (
            status == "ok"
            and self._n_stretched(res) - n_fit >= p.min_unexplained_to_retry
            and self._could_start(res)
        ):
            # the tracked pose leaves `min_unexplained_to_retry` or more stretched fingers
            # unexplained: the hand moved more than ICP followed, or turned: try the frame's
            # detected orientation about the tracked palm centre, and the whole detection (a
            # palm centre drifts onto fingers that fold); keep the one that explains the most
            # fingers, the tracked palm centre on a tie, if it explains `override_extra_fingers`
            # more than the tracked pose (one more is as likely a false candidate that happens
            # to fit) and `min_fingers_to_override`, most of a hand (a few stretched fingers,
            # knuckles among them, also fit a wrong turn)
            rot_d, pos_d = self._detected(res, rot)
            pc = palm_center(self.shape, rot, pos)
            pos_k = wrist_for_palm_center(self.shape, rot_d, pc)
            best = None
            n_held = self._n_fit(res, rot, pos)
            for keep_palm, p_c in ((True, pos_k), (False, pos_d)):
                n_c = self._n_fit(res, rot_d, p_c)
                more = n_c - n_held >= p.override_extra_fingers if best is None else n_c > best[0]
                if n_c >= p.min_fingers_to_override and more:
                    best = (n_c, keep_palm, p_c)
            if best is not None and self._fits_worse(res, (rot, pos), (rot_d, best[2])):
                # more candidates fit the detection, but it explains the depth worse: a
                # fist's knuckles around a palm circle on the forearm fit as fingers
                note = f"{n_held} fingers fit the tracked pose, {best[0]} the detected one, "
                note += "which fits the depth worse: kept"
                best = None
                self.refused = True
            if best is not None:
                n_c, keep_palm, pos = best
                paths, tips = self._assign(res, rot_d, pos)
                self._init_from_detection(res, keep_palm=keep_palm)
                status = "reinitialised"
                what = "orientation" if keep_palm else "pose"
                note = f"{n_held} fingers fit the tracked pose, {n_c} the detected {what}"
                rot, n_fit = rot_d, sum(q is not None for q in paths)
        if (
            p.depth_refine
            and status in ("ok", "held")
            and not fresh
            and self.camera is not None
            and (self.refused or not self._reliable(res))
        ):
            refined = self._refine_by_depth(res, rot, pos)
            if refined is not None:
                rot, pos = self.rotation, self.position = refined
                paths, tips = self._assign(res, rot, pos)
                n_fit = sum(q is not None for q in paths)
                note = (note + "; " if note else "") + "refined on the depth"
        if fresh and not fitted and n_fit < p.min_fingers_for_detection:
            # a fresh start must show a hand: enough fingertips that fit the model's chains
            self._reset()
            return ModelFrame("no_hand", note=f"{n_fit} fingers fit the calibrated hand")
        if fresh and not fitted:
            # a start the detection shows (not clutter that fits no hand) may still be a fist
            # whose knuckles look like fingers around a palm circle on the forearm
            started = self._start_instead(res)
            if started:
                note = started
                rot, pos = self.rotation, self.position
                paths, tips = self._assign(res, rot, pos)
        # a fresh start has no previous frame to move the hidden fingers from: they take the
        # curl that fits the depth at once, from the relaxed hand (as the start's fit posed them)
        prev, gain = (self.relaxed, 1.0) if fresh else (self.angles, None)
        angles, al, cases, tips, measured = self._pose_chains(
            res, rot, pos, paths, tips, prev, gain=gain
        )
        if p.aligned_depth_check and p.hidden_fit and self.camera is not None:
            angles, tips, measured, cases = self._curl_where_depth_says(
                res, rot, pos, angles, tips, measured, cases
            )
        if p.folded_thumb_tip and self.camera is not None and not np.isfinite(tips[0]).all():
            tips = self._depth_tip(res, angles, rot, pos, tips)
        if p.pathless_tips and self.camera is not None:
            tips = self._pathless_tips(res, angles, rot, pos, tips, measured)
        self.angles = angles
        if p.smoothing:
            angles = np.clip(self.f_angles(angles, t_s), ANGLE_LIMITS[:, 0], ANGLE_LIMITS[:, 1])
            pos = self.f_pos(pos, t_s)
            rot = smooth_rotation(self.f_rot, rot, t_s)
        joints, _ = forward_kinematics(self.shape, angles, rot, pos)
        self.last = ModelFrame(
            status, joints, angles, rot, pos, measured, tuple(cases), fit, rmse, note, tips
        )
        return self.last

    def _refine_by_depth(self, res, rot: np.ndarray, pos: np.ndarray):
        """One step of a local search from the pose (rot, pos): turned about the palm normal
        through the palm centre by ±`depth_refine_turn_step_deg`, or moved across or along
        the palm by ±`depth_refine_shift_step_m`, whichever agrees best with the frame's
        depth both ways (`_fit_costs`: the candidates assigned and aligned again at each
        placement, the other fingers posed the way that fits best at (rot, pos), curled or
        all curled); None unless that is better than the pose by `depth_refine_margin_m`.
        Taken frame after frame, the steps follow a hand whose few stretched fingers ICP on
        the palm cannot orient: the step that moves a pointing finger's path onto another
        chain changes which finger it is."""
        from hpe_cli.model.rotations import matrices_about

        p = self.params
        fit = self._fit_frame(res)
        if fit is None:
            return None
        pc = palm_center(self.shape, rot, pos)
        step = np.array(
            [
                np.deg2rad(p.depth_refine_turn_step_deg),
                p.depth_refine_shift_step_m,
                p.depth_refine_shift_step_m,
            ]
        )
        # the neighbours pose the fingers the way that fits best here (a fist's knuckles
        # may fit as fingertips, and then every finger curled fits better)
        costs, _ = self._fit_costs(res, rot, pos, fit)
        way = (int(np.argmin(costs)),)
        best = start = min(costs)
        found = None
        for q in np.concatenate([np.eye(3), -np.eye(3)]) * step:
            r = matrices_about(rot[:, 2], q[:1])[0] @ rot
            w = wrist_for_palm_center(self.shape, r, pc + q[1] * rot[:, 0] + q[2] * rot[:, 1])
            c = self._fit_costs(res, r, w, fit, way)[0][0]
            if c < best:
                best, found = c, (r, w)
        return found if best <= start - p.depth_refine_margin_m else None

    def _curl_where_depth_says(self, res, rot, pos, angles, tips, measured, cases):
        """Each finger aligned to a partial path (alignment cases 2a, 2b: not measured to its
        tip), curled (the thumb folded) to fit the depth instead where the whole hand then
        agrees better with the frame's depth both ways (`rigid_fit_costs`) by
        `aligned_depth_margin_m`: a path that was a knuckle's, or another finger's, or ran
        where the joint cones let no chain follow it. A path the whole chain fits (case 1)
        is evidence enough: curling relaxed fingers there cost more than it gained. Angles (20,)
        rad, tips (5, 3) m, measured (5,) and cases (5) as `_pose_chains` returns them; a
        curled finger's tip is no longer reported unless it lies out of the palm as far as
        a stretched finger's (a fingertip, if not this chain's). With `hidden_hook`, index …
        little are hooked instead of curled (the MCP extended) where that agrees better, and
        each hidden one is hooked where the hand agrees better so by the same margin."""
        from hpe_cli.model.explained_depth import capsule_terms, model_capsules, terms_cost

        p = self.params
        fit = self._fit_frame(res)
        if fit is None:
            return angles, tips, measured, cases
        pts, args = fit
        look = (p.hidden_depth_tolerance_m, p.hidden_miss_m)
        joints, _ = forward_kinematics(self.shape, angles, rot, pos)
        caps = model_capsules(self.shape, joints, p.forearm_radius_m, p.forearm_length_m)
        dist, far = capsule_terms(*caps, pts, *args, *look)
        n_hand = len(caps[2]) - (p.forearm_radius_m > 0)  # the forearm is not looked for
        base = terms_cost(dist, far[:n_hand], p.unexplained_clip_m)
        angles, tips, measured, cases = angles.copy(), tips.copy(), measured.copy(), list(cases)

        def posed(f: int, hook: bool = False):
            """Finger f fitted to the depth instead: the angles, the whole hand's cost and
            its terms (only the finger's three bones move: capsules 4f … 4f + 2)."""
            moved = slice(4 * f, 4 * f + 3)
            alt = angles.copy()
            alt[4 * f : 4 * f + 4] = self._hidden(res, f, rot, pos, angles, hook=hook)
            j_alt, _ = forward_kinematics(self.shape, alt, rot, pos)
            a, b, r = model_capsules(self.shape, j_alt)
            d_f, far_f = capsule_terms(a[moved], b[moved], r[moved], pts, *args, *look)
            d_alt, far_alt = dist.copy(), far.copy()
            d_alt[:, moved], far_alt[moved] = d_f, far_f
            return alt, terms_cost(d_alt, far_alt[:n_hand], p.unexplained_clip_m), d_alt, far_alt

        for f in np.flatnonzero(measured):
            if (f == 0 and not p.hidden_thumb_fit) or cases[f] == "case1":
                continue
            alt, c, d_alt, far_alt = posed(f)
            if f > 0 and p.hidden_hook:
                hooked = posed(f, hook=True)
                if hooked[1] < c:
                    alt, c, d_alt, far_alt = hooked
            if c < base - p.aligned_depth_margin_m:
                angles, base, dist, far = alt, c, d_alt, far_alt
                measured[f], cases[f] = False, "hidden"
                if not self._out_of_palm(res, tips[f : f + 1], p.stretched_fraction)[0]:
                    tips[f] = np.nan
        # a hidden finger curled as in a fist may be hooked instead, its MCP extended (a claw):
        # the depth one way cannot tell (what the hook hides behind its middle phalanx is
        # free), the hand's points both ways can
        for f in range(1, 5):
            if not p.hidden_hook or cases[f] != "hidden":
                continue
            alt, c, d_alt, far_alt = posed(f, hook=True)
            if c < base - p.aligned_depth_margin_m:
                angles, base, dist, far = alt, c, d_alt, far_alt
        return angles, tips, measured, cases

    def _depth_tip(self, res, angles, rot, pos, tips: np.ndarray, f: int = 0) -> np.ndarray:
        """The fingertips to report (5, 3) m with finger f's (the thumb's unless told), which
        no path reported, measured where the depth shows the end of the posed finger's distal
        phalanx (model/folded_thumb.py); unchanged if it shows none, or if that end is another
        reported tip's (within `same_tip_m`; for index … little, within the two fingertips'
        radii: two fingertips lie no nearer)."""
        from hpe_cli.model.folded_thumb import folded_thumb_tip
        from hpe_cli.model.hand_model import chain_positions

        p = self.params
        chain = chain_positions(self.shape, f, angles[4 * f : 4 * f + 4], rot, pos)
        tip = folded_thumb_tip(
            res.pre.depth,
            res.pre.mask,
            self._crop_projection(res),
            chain[2],
            chain[3],
            float(self.shape.radii[f, 2]),
            p.folded_thumb_step_m,
            p.folded_thumb_seen_m,
            p.folded_thumb_start_fraction,
            p.folded_thumb_reach_radii,
            p.folded_thumb_sample_m,
            p.folded_thumb_across_samples,
        )
        if tip is None:
            return tips
        others = np.delete(tips, f, axis=0)
        gap = np.full(4, p.same_tip_m)
        if f > 0:
            gap = np.maximum(gap, np.delete(self.shape.radii[:, 2], f) + self.shape.radii[f, 2])
        seen = np.isfinite(others).all(-1)
        if (np.linalg.norm(others[seen] - tip, axis=1) < gap[seen]).any():
            return tips
        out = tips.copy()
        out[f] = tip
        return out

    def _pathless_tips(self, res, angles, rot, pos, tips: np.ndarray, measured) -> np.ndarray:
        """The fingertips to report (5, 3) m with those of index … little that no path reached
        but the depth fit posed stretched (PIP + DIP flexion at most `pathless_max_bend_deg`:
        fingers held together, whose tips the silhouette does not part), each measured where
        the depth shows the end of its posed distal phalanx (`_depth_tip`). Not where that end
        lies in the palm (less than `stretched_fraction` of a finger beyond the model's palm
        circle), nor on another finger (`_on_another_finger`): the depth fit may lay a hidden
        finger over a stretched one."""
        p = self.params
        joints = None
        pc = palm_center(self.shape, rot, pos)
        palm_r = self.shape.extra.get("palm_r", res.pre.palm_radius_m)
        for f in range(1, 5):
            bend_deg = np.rad2deg(angles[4 * f + 2 : 4 * f + 4].sum())
            if measured[f] or np.isfinite(tips[f]).all() or bend_deg > p.pathless_max_bend_deg:
                continue
            new = self._depth_tip(res, angles, rot, pos, tips, f)
            if new is tips:
                continue
            if joints is None:
                joints, _ = forward_kinematics(self.shape, angles, rot, pos)
            inside = not self._out_of_palm(res, new[f : f + 1], p.stretched_fraction, pc, palm_r)[0]
            if not inside and not self._on_another_finger(res, joints, measured, new[f], f):
                tips = new
        return tips

    def _on_another_finger(self, res, joints: np.ndarray, measured, tip: np.ndarray, f) -> bool:
        """Whether `tip` (3,) m, measured for finger f, lies on another finger: within the two
        fingers' radii of the bones of a finger the model measured (joints (21, 3) camera m),
        or within two of f's radii of a fingertip candidate's centred path."""
        from hpe_cli.model.explained_depth import capsule_distances

        r = float(self.shape.radii[f, 2])
        others = [q for q in np.flatnonzero(measured) if q != f]
        if others:
            bones = CHAINS[others]  # (K, 4) joints: each chain's three bones
            a, b = joints[bones[:, :-1]].reshape(-1, 3), joints[bones[:, 1:]].reshape(-1, 3)
            radius = np.repeat(self.shape.radii[others, 2], 3)  # as thick as its fingertip
            if capsule_distances(tip[None], a, b, radius).min() < r:
                return True
        paths = [] if res.tips is None else [q for q in res.tips.paths if q is not None and len(q)]
        return any(np.linalg.norm(np.asarray(q) - tip, axis=1).min() < 2.0 * r for q in paths)

    def _hold(self, res, t_s: float) -> ModelFrame | None:
        """The last pose, held, for a frame where the pipeline found no hand (a palm seen
        edge-on, its circle under `min_palm_radius_m`) but the localisation found the hand's
        blob within reach of where the hand was, for at most `max_hold_s` after the last
        tracked frame; None otherwise."""
        p, last, loc = self.params, self.last, res.location
        if last is None or loc is None or self.camera is None or self.rotation is None:
            return None
        dt = t_s - self.last_t
        if not (np.isfinite(dt) and 0 < dt <= p.max_hold_s):
            return None
        seen = self.camera.unproject(loc.u, loc.v, loc.z)
        was = palm_center(self.shape, self.rotation, self.position)
        off = float(np.linalg.norm(seen - was))
        if off > p.max_hand_speed_m_s * dt + p.max_palm_disagreement_m:
            return None
        return ModelFrame(
            "held",
            last.joints,
            last.angles,
            last.rotation,
            last.position,
            np.zeros(5, bool),
            ("none",) * 5,
            note=f"no hand found {off * 1000:.0f} mm from the hand's palm; pose held",
        )

    def _pose_chains(
        self,
        res,
        rot: np.ndarray,
        pos: np.ndarray,
        paths: list,
        tips: np.ndarray,
        prev: np.ndarray,
        gain: float | None = None,
    ):
        """The chains' angles (20,) rad at the global pose (rot, pos): each finger with a path
        aligned to it, the others moved from `prev` toward a curl (a thumb fold) that fits the
        depth, by `hidden_gain` per frame (or `gain`); also the alignments, the alignment case
        per finger, the fingertips to report (5, 3) and which fingers were measured."""
        p = self.params
        angles, al = align_hand(self.shape, paths, prev)
        if not p.partial_path_tips:
            # a path that ends within a chain's first bones (case 2b) ends on a knuckle (a
            # fist's PIPs, a claw's, a thumb folding over them): the finger is measured, but
            # the end of its path is not its tip (unless it lies as far out of the palm as a
            # stretched finger's: `_keep_stretched_tips` puts it back)
            partial = np.array([a.case == "case2b" for a in al])
            # so does one that bends a finger's PIP far more than its DIP follows (θ_DIP =
            # 2/3 θ_PIP): the path turns at a curled finger's knuckle and runs on across it
            off = np.abs(angles[3::4] - COUPLING * angles[2::4])
            partial[1:] |= off[1:] > np.deg2rad(p.knuckle_coupling_deg)
            # a knuckle stands out in front of the palm; a path end in the palm's plane is a
            # stretched finger's whose chain the pose misplaces, unless it lies no farther
            # from its root than a PIP: a curled finger's PIP is one proximal phalanx from
            # its MCP whatever the flexion, and a tip that close is curled into the palm
            with np.errstate(invalid="ignore"):
                local = ((tips - pos) @ rot) @ self.shape.mirror
                bones = self.shape.bones
                reach = np.linalg.norm(local - self.shape.roots, axis=1)
                pip = reach <= bones[:, 0] + p.knuckle_pip_middle_fraction * bones[:, 1]
                pip &= p.pip_knuckles
                pip[0] = False  # the thumb's first bone is its metacarpal
                front = local[:, 2] < -(0.5 * self.shape.palm_thickness + p.knuckle_front_m)
                partial &= front | pip
                # a knuckle lies within its chain's reach without the last bone (a thumb's IP,
                # a finger's PIP or DIP); a path end farther out is a tip after all
                knuckle = partial & (reach <= bones[:, :2].sum(axis=1))
            knuckles = tips[knuckle]
            tips = np.where(partial[:, None], np.nan, tips)
        else:
            knuckles = np.zeros((0, 3))
        tips = self._keep_stretched_tips(res, tips, rot, pos, knuckles)
        measured = np.array([a.case != "none" for a in al])
        cases = [a.case for a in al]
        decay = 1.0 / max(p.relax_frames, 1)
        for f in np.flatnonzero(~measured):
            s = slice(4 * f, 4 * f + 4)
            target, g = self.relaxed[s], decay
            if p.hidden_fit and self.camera is not None and (f > 0 or p.hidden_thumb_fit):
                target, g = self._hidden(res, f, rot, pos, prev), p.hidden_gain
                cases[f] = "hidden"
            g = g if gain is None else gain
            angles[s] = prev[s] + g * (target - prev[s])
        return angles, al, cases, tips, measured

    def _hidden(
        self, res, f: int, rot: np.ndarray, pos: np.ndarray, prev: np.ndarray, hook: bool = False
    ) -> np.ndarray:
        """Chain angles (4,) of finger f, seen in no path, curled (the thumb folded; with
        `hook`, index … little hooked, their MCPs extended) to fit the frame's depth."""
        p, pre = self.params, res.pre
        project = self._crop_projection(res)
        if f == 0:
            folded = np.deg2rad(
                [p.thumb_fold_cmc_flex_deg, p.thumb_fold_mcp_flex_deg, p.thumb_fold_ip_flex_deg]
            )
            chain, _ = hidden_thumb(
                self.shape,
                prev[:4],
                rot,
                pos,
                pre.depth,
                pre.mask,
                project,
                folded,
                (np.deg2rad(p.thumb_fold_min_abd_deg), np.deg2rad(p.thumb_fold_max_abd_deg)),
                p.thumb_fold_steps,
                p.thumb_abduction_steps,
                p.hidden_depth_tolerance_m,
                p.hidden_miss_m,
                p.hidden_prior_m,
                p.hidden_points_per_bone,
            )
            return chain
        chain, _ = hidden_curl(
            self.shape,
            f,
            prev[4 * f : 4 * f + 4],
            rot,
            pos,
            pre.depth,
            pre.mask,
            project,
            p.hidden_curl_steps,
            p.hidden_depth_tolerance_m,
            p.hidden_miss_m,
            p.hidden_prior_m,
            p.hidden_points_per_bone,
            hook,
        )
        return chain

    def _candidates(self, res, rot: np.ndarray, pos: np.ndarray):
        """Fingertip candidates (tip joints, camera m) and their paths (on the finger's axis)
        in the right-hand frame, tip first with the tip joint as first point."""
        m = self.shape.mirror
        if res.tips is not None and len(res.tips.tips):
            tips, raw = list(res.tips.tips), list(res.tips.paths)
        else:
            keep = [f for f in range(5) if res.paths[f] is not None]
            tips, raw = [res.fingertips[f] for f in keep], [res.paths[f] for f in keep]
        paths = []
        for tip, path in zip(tips, raw, strict=True):
            q = np.concatenate([np.asarray(tip)[None], path[1:]]) if len(path) > 1 else tip[None]
            paths.append(((q - pos) @ rot) @ m)
        return np.array(tips).reshape(-1, 3), paths

    def _assign(
        self, res, rot: np.ndarray, pos: np.ndarray, gate: bool = True, thumb_reach: bool = True
    ):
        """Fingertip candidates to fingers with the model: the direction from each chain's
        root to a candidate must fit that chain's first-joint ranges (flexion, abduction; with
        `thumb_reach`, the thumb's flexion as far round as its tip reaches: `first_ranges`)
        and lie within its reach; optimal assignment, an empty slot rather than a poor match.
        What decides between two poses (the depth they explain, the fingers they fit) keeps
        the thumb to its CMC's range: in the wider one a fist's knuckle beside the palm fits
        a wrong pose's thumb and tips the choice. Returns the per-finger paths (hand frame)
        and tips (camera)."""
        from scipy.optimize import linear_sum_assignment

        from hpe_cli.model.alignment import first_angles_all

        p = self.params
        tips, paths = self._candidates(res, rot, pos)
        out_p: list[np.ndarray | None] = [None] * 5
        out_t = np.full((5, 3), np.nan)
        if not len(paths):
            return out_p, out_t
        length = self.shape.bones.sum(axis=1)
        reach = length + p.max_reach_excess_m
        # nor is one nearer its root than the chain can fold its tip (the thumb's CMC)
        closest = self.nearest - p.max_reach_excess_m
        cost = np.full((len(paths), 5), np.inf)
        side = np.zeros((len(paths), 5))
        wide = np.zeros((len(paths), 5))
        roots, bases = self.shape.roots, self.shape.base_frames
        lim = self.first_ranges if thumb_reach else _FIRST_JOINT_RANGES
        prev_abd = self.angles[1::4]
        for c, q in enumerate(paths):
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
            q, arc = _extended(
                q, arc, float(length.max()), p.path_extension_step_m, p.max_path_step_m
            )
            rel = q[0] - roots  # (5, 3): every chain's root → the candidate
            dist = np.linalg.norm(rel, axis=1)
            ok = (dist <= reach) & (dist >= np.maximum(closest, 1e-6))
            if not ok.any():
                continue
            fa = first_angles_all(bases, rel)  # (5, 2)
            out = np.linalg.norm(fa - np.clip(fa, lim[..., 0], lim[..., 1]), axis=1)
            # a finger's path runs past its own root: how far it passes from this one,
            # within one chain length of the tip, as an angle seen from the tip (depth
            # below the palm's plane counts beyond the joints' uncertain depth only)
            near = q[:, None, :] - roots[None]  # (M, 5, 3)
            dz = np.maximum(np.abs(near[..., 2]) - p.joint_depth_offset_m, 0.0)
            gap = np.sqrt((near[..., :2] ** 2).sum(axis=2) + dz**2)
            miss = np.where(arc[:, None] <= length[None], gap, np.inf).min(axis=0)
            cost[c] = np.where(
                ok, out + p.identity_continuity * np.abs(fa[:, 1] - prev_abd), cost[c]
            )
            side[c] = np.where(ok, p.identity_root_weight * miss / length, 0.0)
            wide[c] = np.where(
                ok, p.identity_root_weight * np.maximum(miss - p.finger_width_m, 0) / length, 0.0
            )
        big = 1e6
        # the root's side decides between fingers; a path that passes more than a finger's
        # width from the root is not that finger's at all. A pair that fits worse than
        # `max_identity_cost_rad` is no option (gating): a candidate that fits no finger (a
        # knuckle) must not move another candidate off the finger it fits best
        fits = np.isfinite(cost) & (cost + wide <= p.max_identity_cost_rad)
        rows, cols = linear_sum_assignment(
            np.where(fits if gate else np.isfinite(cost), cost + side, big)
        )
        for c, f in zip(rows, cols, strict=True):
            if fits[c, f]:
                out_p[f], out_t[f] = paths[c], tips[c]
        return out_p, out_t


__all__ = ["RELAXED_DEG", "ModelFrame", "ModelTracker"]
