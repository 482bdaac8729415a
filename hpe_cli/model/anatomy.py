"""Adult hand anatomy: the measurements of one hand, the average one or one drawn from the
ranges of the adult population, turned into a `HandShape`.

The average hand is `HandShape.default()`: the phalanx and metacarpal proportions of Buryanov &
Kotiuk (2010), middle finger 88 mm from MCP to tip, hand length (wrist to middle fingertip)
about 177 mm and breadth across the knuckles about 76 mm. A drawn hand varies what differs from
person to person (docs/hand-model.md, "Anatomies"):

- hand length and breadth, by sex, within the 5th–95th percentiles of British adults aged
  19–65 (Pheasant & Haslegrave, *Bodyspace*, 3rd ed., 2006, table 10.1: hand length men
  173/189/205 mm, women 159/174/189 mm; hand breadth at the metacarpals men 78/87/95 mm, women
  69/76/83 mm), correlated (r ≈ 0.6);
- each finger's length relative to the hand (digit ratios such as 2D:4D vary with a standard
  deviation of about 3 %, Manning et al. 1998), each metacarpal's and each phalanx's;
- where the knuckles and the thumb's CMC joint lie: proximo-distal positions scale with hand
  length and radio-ulnar ones with hand breadth, as in the joint-centre model of Buchholz,
  Armstrong & Goldstein (1992, Ergonomics 35(3):261–273), plus a few millimetres per joint;
- the fingers' rest splay and the thumb's rest direction by a few degrees;
- the flesh: finger radii and palm thickness.

Lengths are metres unless a name says `_mm`.
"""

from __future__ import annotations

import functools
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from hpe_cli.core.errors import HpeError
from hpe_cli.model.hand_model import HandShape, _frame, _rot_x, _rot_z, phalanx_lengths

# The average hand of HandShape.default(): wrist → middle fingertip and knuckle breadth (mm).
AVERAGE_HAND_LENGTH_MM = 177.4
AVERAGE_HAND_BREADTH_MM = 76.0
# Where the frame's palm circle (the palm's largest inscribed circle, pipeline/preprocess.py) has
# its centre in the average hand's frame, mm: the thenar widens the palm on the thumb's side,
# and the circle's centre lies 0.11 × the index–little MCP span (50 mm) toward the thumb from
# the four MCPs' mean (x −0.25), about halfway from the wrist to the middle MCP. Measured with
# bench/palm_circle.py (docs/hand-model.md): −0.10 to −0.15 span per script on both synthetic
# renderers (median −0.112), −0.152 on a real SR305 hand's calibrated open palm.
PALM_CIRCLE_CENTRE_MM = (-6.0, 45.0, 0.0)
# Bodyspace (Pheasant & Haslegrave 2006), British adults 19–65: (5th, 50th, 95th) percentile, mm
HAND_LENGTH_MM = {"male": (173.0, 189.0, 205.0), "female": (159.0, 174.0, 189.0)}
HAND_BREADTH_MM = {"male": (78.0, 87.0, 95.0), "female": (69.0, 76.0, 83.0)}
LENGTH_BREADTH_CORRELATION = 0.6
Z95 = 1.6449  # the 95th percentile of the standard normal distribution
# Person-to-person spread (standard deviations) of what hand length and breadth do not decide
FINGER_LENGTH_SD = 0.035  # a finger's length relative to the hand (digit ratios)
THUMB_LENGTH_SD = 0.05
METACARPAL_SD = 0.03  # a metacarpal's length relative to the hand
PHALANX_SD = 0.04  # a phalanx relative to its finger
KNUCKLE_SD_M = 0.0015  # a knuckle's position in the palm plane
KNUCKLE_DEPTH_SD_M = 0.001
THUMB_CMC_SD_M = 0.003  # the thumb's CMC joint in the palm plane …
THUMB_CMC_DEPTH_SD_M = 0.002  # … and across it
THUMB_TURN_SD_DEG = 6.0  # the thumb's rest direction
SPLAY_SD_DEG = 2.0  # a finger's rest splay
FLESH_SD = 0.06  # all finger radii together …
FINGER_FLESH_SD = 0.04  # … and each finger's
PALM_THICKNESS_SD = 0.08


@dataclass(frozen=True)
class Anatomy:
    """One hand's measurements relative to the average hand (HandShape.default()).

    `length_scale` and `breadth_scale` scale the hand's proximo-distal and radio-ulnar
    dimensions; the `*_factor` arrays multiply a finger's length (thumb … little), its
    metacarpal, each moving bone (5, 3) and its flesh radius; `knuckle_offset_m` (5, 3) moves
    the thumb's CMC and the four MCPs (hand frame of a right hand); `splay_deg` (5,) turns each
    chain's rest direction about the palm normal, `thumb_turn_deg` (2,) the thumb's about the
    palm normal and across the palm; `palm_thickness_m` None keeps the average's, scaled.
    """

    length_scale: float = 1.0
    breadth_scale: float = 1.0
    finger_factor: tuple[float, ...] = (1.0,) * 5
    metacarpal_factor: tuple[float, ...] = (1.0,) * 5
    phalanx_factor: tuple[tuple[float, ...], ...] = ((1.0,) * 3,) * 5
    radius_factor: tuple[float, ...] = (1.0,) * 5
    knuckle_offset_m: tuple[tuple[float, ...], ...] = ((0.0,) * 3,) * 5
    splay_deg: tuple[float, ...] = (0.0,) * 5
    thumb_turn_deg: tuple[float, ...] = (0.0, 0.0)
    palm_thickness_m: float | None = None
    sex: str = "average"
    name: str = field(default="average", compare=False)

    @property
    def is_average(self) -> bool:
        return self == Anatomy(self.length_scale, self.length_scale, sex=self.sex)

    @property
    def hand_length_m(self) -> float:
        """Wrist to middle fingertip (m), as anthropometry measures it (approximately)."""
        s = self.to_shape()
        return float(np.linalg.norm(s.roots[2]) + s.finger_lengths[2])

    @property
    def hand_breadth_m(self) -> float:
        """Across the knuckles of index and little finger, skin to skin (m), approximately."""
        return AVERAGE_HAND_BREADTH_MM * 0.001 * self.breadth_scale

    def scaled(self, k: float) -> Anatomy:
        """The same hand k times as large."""
        d = asdict(self)
        d["length_scale"] *= k
        d["breadth_scale"] *= k
        d["knuckle_offset_m"] = (np.array(self.knuckle_offset_m) * k).tolist()
        if self.palm_thickness_m is not None:
            d["palm_thickness_m"] = self.palm_thickness_m * k
        return Anatomy.from_dict(d)

    def to_shape(self, side: str = "right") -> HandShape:
        """The hand shape of these measurements (the average one is HandShape.default)."""
        if self.is_average:
            return HandShape.default(scale=self.length_scale, side=side)
        base = HandShape.default()
        ls, bs = self.length_scale, self.breadth_scale
        fl = base.finger_lengths * ls * np.asarray(self.finger_factor)
        bones = phalanx_lengths(fl) * np.asarray(self.phalanx_factor)
        # a thumb's length is PP + DP (the metacarpal is its own factor, below)
        own = np.where(np.arange(5) == 0, bones[:, 1:].sum(axis=1), bones.sum(axis=1))
        bones[0, 1:] *= fl[0] / own[0]
        bones[1:] *= (fl[1:] / own[1:])[:, None]
        bones[0, 0] *= np.asarray(self.metacarpal_factor)[0]
        axes = np.array([bs, ls, bs])
        roots = base.roots * axes
        roots[1:, 1] *= np.asarray(self.metacarpal_factor)[1:]
        roots = roots + np.asarray(self.knuckle_offset_m)
        frames = base.base_frames.copy()
        splay = np.deg2rad(np.asarray(self.splay_deg, dtype=np.float64))
        for f in range(1, 5):
            frames[f] = _rot_z(np.array(splay[f])) @ frames[f]
        turn = np.deg2rad(np.asarray(self.thumb_turn_deg, dtype=np.float64))
        y_t = _rot_z(np.array(turn[0] + splay[0])) @ _rot_x(np.array(turn[1])) @ frames[0][:, 1]
        frames[0] = _frame(y_t, frames[0][:, 2])
        radii = base.radii * bs * np.asarray(self.radius_factor)[:, None]
        thickness = self.palm_thickness_m or base.palm_thickness * bs
        return HandShape(roots, frames, bones, radii, base.palm_center * axes, thickness, side)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hand_length_mm"] = round(self.hand_length_m * 1000, 2)
        d["hand_breadth_mm"] = round(self.hand_breadth_m * 1000, 2)
        return d

    @classmethod
    def from_dict(cls, d: dict, source: str = "anatomy") -> Anatomy:
        """From `to_dict`'s keys (the derived hand_length_mm and hand_breadth_mm are ignored)."""
        if not isinstance(d, dict):
            raise HpeError(f"{source}: an anatomy is a JSON object")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(d) - known - {"hand_length_mm", "hand_breadth_mm", "format"})
        if unknown:
            raise HpeError(f"{source}: unknown anatomy key {unknown[0]!r}")

        def tup(v):
            return tuple(tup(x) for x in v) if isinstance(v, (list, tuple)) else float(v)

        kw = {}
        for k, v in d.items():
            if k not in known:
                continue
            if k in ("sex", "name"):
                kw[k] = str(v)
            elif v is None:
                kw[k] = None
            else:
                try:
                    kw[k] = tup(v)
                except (TypeError, ValueError):
                    raise HpeError(f"{source}: anatomy key {k!r} must be numbers") from None
        a = cls(**kw)
        shapes = {
            "finger_factor": (5,),
            "metacarpal_factor": (5,),
            "phalanx_factor": (5, 3),
            "radius_factor": (5,),
            "knuckle_offset_m": (5, 3),
            "splay_deg": (5,),
            "thumb_turn_deg": (2,),
        }
        for k, shape in shapes.items():
            arr = np.asarray(getattr(a, k), dtype=np.float64)
            if arr.shape != shape or not np.isfinite(arr).all():
                raise HpeError(f"{source}: anatomy key {k!r} must be {shape} finite numbers")
        factors = [a.length_scale, a.breadth_scale, *a.finger_factor, *a.metacarpal_factor]
        factors += [*np.ravel(a.phalanx_factor), *a.radius_factor]
        if not all(0.5 <= x <= 2.0 for x in factors):
            raise HpeError(f"{source}: anatomy scales and factors must lie within 0.5–2")
        return a


@functools.cache
def _length_on_breadth() -> tuple[float, float, float, float]:
    """The pooled regression of hand length on breadth (mm): mean length, mean breadth,
    slope and the residual standard deviation, in a population of as many men as women, each
    sex normal with Bodyspace's percentiles and `LENGTH_BREADTH_CORRELATION`."""
    moments = []
    for sex in ("male", "female"):
        lo, mid, hi = HAND_LENGTH_MM[sex]
        blo, bmid, bhi = HAND_BREADTH_MM[sex]
        sl, sb = (hi - lo) / (2 * Z95), (bhi - blo) / (2 * Z95)
        moments.append((mid, bmid, sl, sb))
    mu = np.array([[m[0], m[1]] for m in moments])
    mean = mu.mean(axis=0)
    dev = mu - mean
    var_l = float(np.mean([m[2] ** 2 for m in moments]) + np.mean(dev[:, 0] ** 2))
    var_b = float(np.mean([m[3] ** 2 for m in moments]) + np.mean(dev[:, 1] ** 2))
    cov = float(
        np.mean([LENGTH_BREADTH_CORRELATION * m[2] * m[3] for m in moments])
        + np.mean(dev[:, 0] * dev[:, 1])
    )
    slope = cov / var_b
    return float(mean[0]), float(mean[1]), slope, float(np.sqrt(var_l - slope * cov))


def length_given_breadth(breadth_m: float) -> tuple[float, float]:
    """The hand length (m) expected of an adult hand `breadth_m` broad at the metacarpals, and
    the spread (standard deviation, m) of lengths among hands that broad: the linear
    regression of length on breadth in a population of as many men as women, each sex
    normal with Bodyspace's percentiles and `LENGTH_BREADTH_CORRELATION` (the sexes' different
    means make the pooled correlation stronger, about 0.77)."""
    mean_l, mean_b, slope, sd_mm = _length_on_breadth()
    length_mm = mean_l + slope * (1000.0 * breadth_m - mean_b)
    return 0.001 * length_mm, 0.001 * sd_mm


def length_per_breadth() -> float:
    """How much longer (m) an adult hand is expected to be per metre broader
    (`length_given_breadth`'s slope)."""
    return _length_on_breadth()[2]


def average_anatomy(scale: float = 1.0) -> Anatomy:
    """The average adult hand, `scale` times as large."""
    return Anatomy(float(scale), float(scale))


def _truncated(rng: np.random.Generator, size=None, limit: float = Z95) -> np.ndarray:
    """Standard normal values within ±limit (resampled until inside)."""
    z = rng.standard_normal(size)
    bad = np.abs(z) > limit
    while np.any(bad):
        z = np.where(bad, rng.standard_normal(np.shape(z)), z)
        bad = np.abs(z) > limit
    return z


def random_anatomy(rng: np.random.Generator, sex: str | None = None) -> Anatomy:
    """An adult hand drawn from the population ranges (5th–95th percentile), for `sex`
    'male', 'female' or None (either, equally likely)."""
    sex = sex or ("male" if rng.random() < 0.5 else "female")
    lo, mid, hi = HAND_LENGTH_MM[sex]
    blo, bmid, bhi = HAND_BREADTH_MM[sex]
    z_l, z_b = _truncated(rng, 2)
    z_b = LENGTH_BREADTH_CORRELATION * z_l + np.sqrt(1 - LENGTH_BREADTH_CORRELATION**2) * z_b
    z_b = float(np.clip(z_b, -Z95, Z95))
    length = mid + z_l * (hi - lo) / (2 * Z95)
    breadth = bmid + z_b * (bhi - blo) / (2 * Z95)
    ls = float(length / AVERAGE_HAND_LENGTH_MM)
    bs = float(breadth / AVERAGE_HAND_BREADTH_MM)
    sd = np.array([THUMB_LENGTH_SD, *[FINGER_LENGTH_SD] * 4])
    finger = 1.0 + sd * _truncated(rng, 5, 2.0)
    metacarpal = 1.0 + METACARPAL_SD * _truncated(rng, 5, 2.0)
    phalanx = 1.0 + PHALANX_SD * _truncated(rng, (5, 3), 2.0)
    radius = (1.0 + FLESH_SD * _truncated(rng, None, 2.0)) * (
        1.0 + FINGER_FLESH_SD * _truncated(rng, 5, 2.0)
    )
    knuckle = np.zeros((5, 3))
    knuckle[1:, :2] = KNUCKLE_SD_M * _truncated(rng, (4, 2), 2.0)
    knuckle[1:, 2] = KNUCKLE_DEPTH_SD_M * _truncated(rng, 4, 2.0)
    knuckle[0, :2] = THUMB_CMC_SD_M * _truncated(rng, 2, 2.0)
    knuckle[0, 2] = THUMB_CMC_DEPTH_SD_M * _truncated(rng, None, 2.0)
    splay = SPLAY_SD_DEG * _truncated(rng, 5, 2.0)
    splay[0] = 0.0
    turn = THUMB_TURN_SD_DEG * _truncated(rng, 2, 2.0)
    thickness = 0.026 * bs * (1.0 + PALM_THICKNESS_SD * float(_truncated(rng, None, 2.0)))
    return Anatomy(
        ls,
        bs,
        tuple(finger.tolist()),
        tuple(metacarpal.tolist()),
        tuple(map(tuple, phalanx.tolist())),
        tuple(np.asarray(radius).tolist()),
        tuple(map(tuple, knuckle.tolist())),
        tuple(splay.tolist()),
        tuple(turn.tolist()),
        thickness,
        sex,
        name="random",
    )


def load_anatomy(path: str | Path) -> Anatomy:
    """An anatomy JSON (the `anatomy` attribute of a synth ground truth, `Anatomy.to_dict`)."""
    from hpe_cli.core.json_file import read_json

    return Anatomy.from_dict(read_json(path, "anatomy"), source=str(path))


def anatomy_json(a: Anatomy) -> str:
    return json.dumps(a.to_dict(), indent=2) + "\n"
