"""The 26-DoF hand model of the paper (§2.4): skeleton, phalanx ratios, joint-angle ranges.

Hand frame (metres): origin at the wrist (joint 0); +y from the wrist toward the middle
finger's MCP (the paper's direction vector d, carpus → palm); +z the palm normal pointing
out of the back of the hand (the paper's up vector u); +x = y × z. For a right hand +x points
to the little-finger side; a left hand is the mirror image (x → −x) with the same angles.

Degrees of freedom: 6 global (position of the wrist, rotation of the hand frame in camera
coordinates) + 20 joint angles: for index…little MCP flexion and abduction, PIP and DIP
flexion; for the thumb CMC flexion and abduction, MCP and IP flexion. Flexion is positive
toward the palm, abduction positive toward the thumb (radial).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

FINGERS = ("thumb", "index", "middle", "ring", "little")

JOINT_NAMES = (
    "wrist",
    "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
    "index_mcp", "index_pip", "index_dip", "index_tip",
    "middle_mcp", "middle_pip", "middle_dip", "middle_tip",
    "ring_mcp", "ring_pip", "ring_dip", "ring_tip",
    "little_mcp", "little_pip", "little_dip", "little_tip",
)  # fmt: skip
PARENTS = np.array([-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19])
TIP_JOINTS = np.array([4, 8, 12, 16, 20])
# Joint index of each finger's chain root, first moving joint and the three joints after it.
CHAINS = np.array([[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16], [17, 18, 19, 20]])

ANGLE_NAMES = (
    "thumb_cmc_flex", "thumb_cmc_abd", "thumb_mcp_flex", "thumb_ip_flex",
    "index_mcp_flex", "index_mcp_abd", "index_pip_flex", "index_dip_flex",
    "middle_mcp_flex", "middle_mcp_abd", "middle_pip_flex", "middle_dip_flex",
    "ring_mcp_flex", "ring_mcp_abd", "ring_pip_flex", "ring_dip_flex",
    "little_mcp_flex", "little_mcp_abd", "little_pip_flex", "little_dip_flex",
)  # fmt: skip

# Joint-angle ranges in degrees (min, max), after Aristidou & Lasenby (2010) and the
# active ranges of motion they build on; see docs/hand-model.md for the table and sources.
ANGLE_LIMITS_DEG = np.array(
    [
        [-20, 50], [-15, 60], [-10, 60], [-15, 80],  # thumb CMC flex, CMC abd, MCP, IP
        [-20, 90], [-20, 20], [0, 110], [0, 90],  # index
        [-20, 90], [-15, 15], [0, 110], [0, 90],  # middle
        [-20, 90], [-15, 15], [0, 110], [0, 90],  # ring
        [-20, 90], [-25, 25], [0, 110], [0, 90],  # little
    ],
    dtype=np.float64,
)  # fmt: skip
ANGLE_LIMITS = np.deg2rad(ANGLE_LIMITS_DEG)

# Mean bone lengths in mm from Buryanov & Kotiuk (2010), "Proportions of Hand Segments",
# Int. J. Morphol. 28(3):755–758: metacarpal, proximal, middle, distal phalanx
# (the thumb has no middle phalanx). Only the ratios within a finger are used.
PHALANX_TABLE_MM = np.array(
    [
        [46.22, 31.57, 0.00, 21.67],  # thumb
        [68.12, 39.78, 22.38, 15.82],  # index
        [64.60, 44.63, 26.33, 17.40],  # middle
        [58.00, 41.37, 25.65, 17.30],  # ring
        [53.69, 32.57, 18.11, 15.96],  # little
    ]
)


def phalanx_lengths(finger_lengths_m: np.ndarray) -> np.ndarray:
    """Finger lengths (5,) m → the three moving bones of each chain (5, 3) m.

    Finger length is MCP → tip for index…little (PP + MP + DP) and MCP → tip for the thumb
    (PP + DP). Rows: thumb (MC, PP, DP), fingers (PP, MP, DP); the thumb's metacarpal is
    scaled by the same Buryanov & Kotiuk ratio MC / (PP + DP).
    """
    fl = np.asarray(finger_lengths_m, dtype=np.float64)
    t = PHALANX_TABLE_MM
    out = np.empty((5, 3))
    thumb_len = t[0, 1] + t[0, 3]
    out[0] = fl[0] * np.array([t[0, 0], t[0, 1], t[0, 3]]) / thumb_len
    f = t[1:, 1:]
    out[1:] = fl[1:, None] * f / f.sum(axis=1, keepdims=True)
    return out


def _rot_x(a: np.ndarray) -> np.ndarray:
    if np.ndim(a) == 0:  # one angle: built directly (the stacked form costs 10× as much)
        c, s = math.cos(a), math.sin(a)
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(a.shape + (3, 3))


def _rot_z(a: np.ndarray) -> np.ndarray:
    if np.ndim(a) == 0:
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(a.shape + (3, 3))


def _frame(y: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """Rotation whose columns are x, y, z with y along `y` and z as close to `z_hint`."""
    y = y / np.linalg.norm(y)
    z = z_hint - y * np.dot(z_hint, y)
    z = z / np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z], axis=1)


@dataclass
class HandShape:
    """A user's hand in the hand frame of a right hand (metres); `side` mirrors it.

    `roots` (5, 3): thumb CMC and the MCPs of index…little; `base_frames` (5, 3, 3): each
    chain's rest orientation (columns x, y, z, y along the bone at zero angles);
    `bones` (5, 3): the lengths of the three moving bones of each chain;
    `radii` (5, 3): flesh radius of those bones; `palm_center` (3,).
    """

    roots: np.ndarray
    base_frames: np.ndarray
    bones: np.ndarray
    radii: np.ndarray
    palm_center: np.ndarray
    palm_thickness: float
    side: str = "right"
    extra: dict = field(default_factory=dict)

    @property
    def mirror(self) -> np.ndarray:
        return np.diag([-1.0, 1.0, 1.0]) if self.side == "left" else np.eye(3)

    @property
    def finger_lengths(self) -> np.ndarray:
        """MCP → tip per finger (5,) m (thumb: PP + DP)."""
        fl = self.bones.sum(axis=1)
        fl[0] = self.bones[0, 1:].sum()
        return fl

    def bone_lengths(self) -> np.ndarray:
        """Length of the bone from each joint's parent to the joint (21,) m; 0 for the wrist."""
        out = np.zeros(21)
        out[CHAINS[:, 0]] = np.linalg.norm(self.roots, axis=1)
        out[CHAINS[:, 1:]] = self.bones
        return out

    @classmethod
    def default(cls, scale: float = 1.0, side: str = "right") -> HandShape:
        """An average adult hand (middle finger MCP → tip ≈ 88 mm) scaled by `scale`."""
        s = float(scale)
        mm = 0.001 * s
        finger_lengths = np.array(
            [
                PHALANX_TABLE_MM[0, 1] + PHALANX_TABLE_MM[0, 3],
                *PHALANX_TABLE_MM[1:, 1:].sum(axis=1),
            ]
        )
        bones = phalanx_lengths(finger_lengths * mm)
        roots = (
            np.array(
                [
                    [-22.0, 28.0, -12.0],  # thumb CMC
                    [-26.0, 86.0, 0.0],  # index MCP
                    [-8.0, 89.0, 2.0],  # middle MCP
                    [9.0, 84.0, 0.0],  # ring MCP
                    [24.0, 75.0, -3.0],  # little MCP
                ]
            )
            * mm
        )
        # Rest directions: the fingers fan out slightly; the thumb points radially and
        # distally, its nail turned toward the radial side so that flexion crosses the palm.
        splay = np.deg2rad([0.0, 6.0, 0.0, -6.0, -13.0])
        frames = np.empty((5, 3, 3))
        for i in range(1, 5):
            frames[i] = _rot_z(np.array(splay[i]))
        y_t = np.array([-0.62, 0.74, -0.26])
        x1 = np.cross(y_t / np.linalg.norm(y_t), [0.0, 0.0, 1.0])
        frames[0] = _frame(y_t, 0.6 * np.array([0.0, 0.0, 1.0]) - 0.8 * x1 / np.linalg.norm(x1))
        radii = (
            np.array(
                [
                    [12.0, 10.0, 9.0],
                    [9.5, 8.5, 7.5],
                    [10.0, 9.0, 7.8],
                    [9.3, 8.3, 7.4],
                    [8.3, 7.5, 6.8],
                ]
            )
            * mm
        )
        palm_center = np.array([-1.0, 45.0, 0.0]) * mm
        return cls(roots, frames, bones, radii, palm_center, 26.0 * mm, side)


def _walk_chains(
    base: np.ndarray, roots: np.ndarray, bones: np.ndarray, a: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each moving bone's frame and end point (hand frame, m) along kinematic chains: the
    first joint has two DoF (flexion about x, abduction about z), then two hinges about x.
    `base` (C.., 3, 3), `roots` (C.., 3), `bones` (C.., 3) m and angles `a` (..., C.., 4) rad,
    for one chain (no C axis) or several; returns three (frames (..., C.., 3, 3), ends
    (..., C.., 3))."""
    r = base @ _rot_z(a[..., 1]) @ _rot_x(-a[..., 0])
    p = np.broadcast_to(roots, a.shape[:-1] + (3,))
    out = []
    for k in range(3):
        if k:
            r = r @ _rot_x(-a[..., k + 1])
        p = p + r[..., :, 1] * bones[..., k, None]
        out.append((r, p))
    return out


def forward_kinematics(
    shape: HandShape,
    angles: np.ndarray,
    rotation: np.ndarray | None = None,
    position: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions and bone frames from the 26 parameters, vectorised over frames.

    angles (..., 20) rad in ANGLE_NAMES order; rotation (..., 3, 3) hand frame → camera;
    position (..., 3) m, the wrist in camera coordinates. Returns joints (..., 21, 3) m and
    frames (..., 21, 3, 3): the orientation of the bone that ends at each joint (tips: the
    distal bone; roots and wrist: the hand frame), both in camera coordinates (or in the
    hand frame when rotation and position are None).
    """
    angles = np.asarray(angles, dtype=np.float64)
    batch = angles.shape[:-1]
    a = angles.reshape(batch + (5, 4))
    joints = np.zeros(batch + (21, 3))
    frames = np.broadcast_to(np.eye(3), batch + (21, 3, 3)).copy()
    joints[..., CHAINS[:, 0], :] = shape.roots
    bones = _walk_chains(shape.base_frames, shape.roots, shape.bones, a)  # all five at once
    for k, (r, p) in enumerate(bones):
        joints[..., CHAINS[:, k + 1], :] = p
        frames[..., CHAINS[:, k + 1], :, :] = r
    m = shape.mirror
    if shape.side == "left":
        joints = joints @ m
        frames = m @ frames @ m
    if rotation is not None:
        rotation = np.asarray(rotation, dtype=np.float64)
        joints = joints @ np.swapaxes(rotation, -1, -2)
        frames = rotation[..., None, :, :] @ frames
    if position is not None:
        joints = joints + np.asarray(position, dtype=np.float64)[..., None, :]
    return joints, frames


def chain_positions(
    shape: HandShape,
    f: int,
    chains: np.ndarray,
    rotation: np.ndarray | None = None,
    position: np.ndarray | None = None,
) -> np.ndarray:
    """Root … tip positions (..., 4, 3) m of chain f (0 thumb … 4 little) alone, for chain
    angles (..., 4) rad: what `forward_kinematics` gives for that chain (camera coordinates
    with rotation and position, else the hand frame), without computing the other four."""
    a = np.asarray(chains, dtype=np.float64)
    batch = a.shape[:-1]
    out = np.empty(batch + (4, 3))
    out[..., 0, :] = shape.roots[f]
    for k, (_, p) in enumerate(
        _walk_chains(shape.base_frames[f], shape.roots[f], shape.bones[f], a)
    ):
        out[..., k + 1, :] = p
    if shape.side == "left":
        out = out @ shape.mirror
    if rotation is not None:
        out = out @ np.swapaxes(np.asarray(rotation, dtype=np.float64), -1, -2)
    if position is not None:
        out = out + np.asarray(position, dtype=np.float64)[..., None, :]
    return out


def palm_center(shape: HandShape, rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """The palm centre (..., 3) m in camera coordinates: a fixed point of the hand frame."""
    pc = shape.mirror @ shape.palm_center
    return np.asarray(position) + np.asarray(rotation) @ pc


def wrist_for_palm_center(shape: HandShape, rotation: np.ndarray, center: np.ndarray) -> np.ndarray:
    """The wrist position (3,) m that puts `shape`'s palm centre at `center` (camera) with the
    hand frame turned by `rotation`: the inverse of `palm_center`."""
    return np.asarray(center) - np.asarray(rotation) @ (shape.mirror @ shape.palm_center)


def clamp_angles(angles: np.ndarray) -> np.ndarray:
    """Angles (..., 20) rad clipped to ANGLE_LIMITS."""
    return np.clip(angles, ANGLE_LIMITS[:, 0], ANGLE_LIMITS[:, 1])
