"""Temporal smoothing without lag on real motion: the One-Euro filter (Casiez, Roussel &
Vogel, CHI 2012), vectorised over the channels of one signal."""

from __future__ import annotations

import numpy as np

from hpe_cli.model.params import ModelParams


def _alpha(cutoff_hz: np.ndarray | float, dt_s: float) -> np.ndarray:
    tau = 1.0 / (2.0 * np.pi * np.asarray(cutoff_hz))
    return 1.0 / (1.0 + tau / dt_s)


class OneEuro:
    """Low-pass whose cutoff rises with speed: cutoff = min_cutoff + beta · |dx/dt|.

    Units: cutoffs in Hz, `beta` in Hz per (signal unit / s); time stamps in seconds.
    """

    def __init__(
        self,
        min_cutoff_hz: float,
        beta: float,
        d_cutoff_hz: float = ModelParams.smooth_d_cutoff_hz,
    ) -> None:
        self.min_cutoff = min_cutoff_hz
        self.beta = beta
        self.d_cutoff = d_cutoff_hz
        self.x: np.ndarray | None = None
        self.dx: np.ndarray | None = None
        self.t: float | None = None

    def reset(self) -> None:
        self.x = self.dx = self.t = None

    def __call__(self, x: np.ndarray, t_s: float) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self.x is None or self.t is None or not np.isfinite(t_s) or t_s <= self.t:
            self.x, self.dx, self.t = x.copy(), np.zeros_like(x), t_s
            return x.copy()
        dt = t_s - self.t
        dx = (x - self.x) / dt
        self.dx = self.dx + _alpha(self.d_cutoff, dt) * (dx - self.dx)
        cutoff = self.min_cutoff + self.beta * np.abs(self.dx)
        self.x = self.x + _alpha(cutoff, dt) * (x - self.x)
        self.t = t_s
        return self.x.copy()


def smooth_rotation(filt: OneEuro, rotation: np.ndarray, t_s: float) -> np.ndarray:
    """Filter a rotation matrix through its quaternion (sign kept continuous)."""
    from hpe_cli.model.rotations import matrix_of_xyzw, quaternion_xyzw

    q = quaternion_xyzw(rotation)
    if filt.x is not None and q @ filt.x < 0:
        q = -q
    qs = filt(q, t_s)
    return matrix_of_xyzw(qs)


__all__ = ["OneEuro", "smooth_rotation"]
