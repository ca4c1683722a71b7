"""One Euro filter (Casiez, Roussel, Vogel, CHI 2012) for landmark jitter, with visibility holds.

Written here rather than taken from a package: the available One Euro packages
filter one scalar at a time, and kitsuke needs it vectorised over joints with
one adaptive cutoff per joint (speed = norm of the 3-D derivative) and
visibility/NaN holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OneEuroParams:
    """Parameters of a One Euro filter.

    Attributes
    ----------
    min_cutoff_hz
        Cutoff frequency at rest (Hz): lower = less jitter when still.
    beta_per_m
        Speed coefficient, Hz per m/s (1/m): ``cutoff_hz = min_cutoff_hz + beta_per_m * speed_m_per_s``.
        Higher = less lag when moving fast.
    d_cutoff_hz
        Cutoff of the low-pass on the derivative that feeds the speed (Hz).
    """

    min_cutoff_hz: float
    beta_per_m: float
    d_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        if not (self.min_cutoff_hz > 0 and self.d_cutoff_hz > 0 and self.beta_per_m >= 0):
            raise ValueError(
                "OneEuroParams needs min_cutoff_hz > 0, d_cutoff_hz > 0 and beta_per_m >= 0, "
                f"got {self}"
            )


#: Tuned for MediaPipe world landmarks of the legs at 30 fps (see LandmarkSmoother).
DEFAULT = OneEuroParams(min_cutoff_hz=0.1, beta_per_m=1.5, d_cutoff_hz=1.0)


def _alpha(cutoff_hz: np.ndarray | float, dt_s: float) -> np.ndarray | float:
    """Smoothing factor of a first-order low-pass sampled every ``dt_s``."""
    tau_s = 1.0 / (2.0 * np.pi * cutoff_hz)
    return 1.0 / (1.0 + tau_s / dt_s)


@dataclass
class _FilterState:
    """What a :class:`LandmarkSmoother` carries from one call to the next."""

    x: np.ndarray  # (N, 3) filtered positions, metres; NaN = never seen
    dx: np.ndarray  # (N, 3) filtered derivative, m/s
    seen_s: np.ndarray  # (N,) last time each joint was visible, seconds
    t_s: float  # the last call's time, seconds


class LandmarkSmoother:
    """One Euro filter over N joints (one adaptive cutoff per joint) with visibility holds.

    A joint is *invisible* when its visibility is below ``visibility_min`` or any
    of its coordinates is NaN. An invisible joint is held at its last filtered
    position (its derivative set to zero) for up to ``hold_s`` after it was last
    visible; after that a finite measurement is followed again (filtered). When
    a joint is followed again the filter continues from the held value, so it
    eases towards the measurement instead of jumping. A joint with no finite
    value yet is NaN in the output; its first finite measurement is returned as is.

    Timestamps must increase; a call whose ``t_s`` is not after the previous
    call's updates nothing and returns the previous output.

    DEFAULT = ``OneEuroParams(min_cutoff_hz=0.1, beta_per_m=1.5, d_cutoff_hz=1.0)``,
    chosen by a sweep on synthetic leg signals at 30 fps (tests/test_pose_filter.py,
    ``_jitter_reduction`` and ``_kick``), measured over 24 noise seeds:

    (a) still joint + Gaussian noise, sigma 8 mm per axis: jitter std drops
        **5.3x** (goal >= 4x; 4.6x with 12 mm noise);
    (b) kick, 0.6 m smoothstep ramp in 0.25 s (peak 3.6 m/s) + the same noise:
        lag at the 50 % crossing **1.06 frames (35 ms)** mean, 1.17 frames worst
        seed (goal <= 1.5 frames); overshoot past 0.6 m 2.8 mm mean. A slower
        1 s ramp (peak 0.9 m/s) lags 1.5 frames.

    Sweep, 12 seeds (jitter reduction / mean lag in frames at 30 fps)::

        min_cutoff  beta |  d_cutoff 0.5 Hz |  d_cutoff 1 Hz  |  d_cutoff 2 Hz
        0.1         0.5  |  7.3x  2.63      |  7.0x  2.01     |  6.5x  1.62
        0.1         1.0  |  6.7x  1.82      |  6.0x  1.36     |  5.3x  1.07
        0.1         1.5  |  6.0x  1.46      |  5.3x  1.06 <-  |  4.6x  0.82
        0.1         2.0  |  5.5x  1.23      |  4.8x  0.89     |  4.1x  0.68
        0.1         3.0  |  4.8x  0.96      |  4.1x  0.68     |  3.6x  0.51
        0.2         1.5  |  5.3x  1.43      |  4.7x  1.05     |  4.3x  0.81
        0.3         1.5  |  4.7x  1.40      |  4.3x  1.03     |  4.0x  0.80
        0.5         1.5  |  4.0x  1.35      |  3.8x  1.00     |  3.5x  0.78
        1.0         1.5  |  3.1x  1.22      |  3.0x  0.93     |  2.9x  0.74
        0.3         5    |                  |  3.2x  0.47     |  2.8x  0.34
        0.3        20    |                  |  2.1x  0.16     |  1.8x  0.11

    At rest the cutoff is set mostly by the noise itself (8 mm noise at 30 fps
    reads as ~0.3 m/s after the derivative filter), so beta must stay small;
    min_cutoff matters less. The default has about 30 % margin on both goals
    and keeps the paper's 1 Hz derivative cutoff.

    Parameters
    ----------
    params
        One Euro parameters.
    visibility_min
        Visibility (MediaPipe, [0, 1]) below which a joint is not trusted.
    hold_s
        How long an untrusted joint is held at its last filtered position.
    """

    def __init__(
        self,
        params: OneEuroParams = DEFAULT,
        visibility_min: float = 0.5,
        hold_s: float = 0.5,
    ) -> None:
        if hold_s < 0:
            raise ValueError(f"hold_s must be >= 0, got {hold_s}")
        self.params = params
        self.visibility_min = float(visibility_min)
        self.hold_s = float(hold_s)
        self.reset()

    def reset(self) -> None:
        """Forget all state: the next call returns its input."""
        self._state: _FilterState | None = None

    def __call__(
        self, points_m: np.ndarray, t_s: float, visibility: np.ndarray | None = None
    ) -> np.ndarray:
        """Filter one frame.

        Parameters
        ----------
        points_m
            (N, 3) joint positions, metres; NaN rows are invisible.
        t_s
            Time of the frame, seconds, increasing from call to call.
        visibility
            (N,) visibility in [0, 1], or None (all visible).

        Returns
        -------
        (N, 3) float64 filtered positions, metres (a new array).
        """
        p = np.asarray(points_m, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points_m must be (N, 3), got shape {p.shape}")
        n = p.shape[0]
        finite = np.isfinite(p).all(axis=1)
        visible = finite.copy()
        if visibility is not None:
            vis = np.asarray(visibility, dtype=np.float64)
            if vis.shape != (n,):
                raise ValueError(f"visibility must be ({n},), got shape {vis.shape}")
            visible &= vis >= self.visibility_min  # NaN visibility compares False

        st = self._state
        if st is None:
            st = self._state = _FilterState(np.where(finite[:, None], p, np.nan), np.zeros((n, 3)),
                                            np.where(visible, t_s, -np.inf), float(t_s))
            return st.x.copy()
        if n != st.x.shape[0]:
            raise ValueError(
                f"points_m must be ({st.x.shape[0]}, 3) as before, got shape {p.shape}"
            )

        dt_s = float(t_s) - st.t_s
        if not dt_s > 0:  # repeated, backwards or NaN time: no update
            return st.x.copy()

        known = np.isfinite(st.x[:, 0])
        new = ~known & finite
        expired = (t_s - st.seen_s) > self.hold_s
        follow = known & finite & (visible | expired)
        held = known & ~follow

        x, dx = st.x, st.dx
        if follow.any():
            pr, xr = p[follow], x[follow]
            prm = self.params
            d = (pr - xr) / dt_s
            dxr = dx[follow] + _alpha(prm.d_cutoff_hz, dt_s) * (d - dx[follow])
            cutoff_hz = prm.min_cutoff_hz + prm.beta_per_m * np.linalg.norm(dxr, axis=1)
            a = np.asarray(_alpha(cutoff_hz, dt_s))[:, None]
            x[follow] = xr + a * (pr - xr)
            dx[follow] = dxr
        x[new] = p[new]
        dx[new | held] = 0.0
        st.seen_s[visible] = t_s
        st.t_s = float(t_s)
        return x.copy()
