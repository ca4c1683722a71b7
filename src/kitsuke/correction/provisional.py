"""The provisional profile, derived geometrically from kimono measurements.

Stands in until acquisition measures E and K from the cloth simulation.

Model (one horizontal cross-section of the skirt at knee or ankle height):
- The dressed skirt is a closed tube of perimeter P (the hip girth plus ease
  at knee height, narrowed toward the hem), of fabric that stretches at most ε.
- Two legs of radius r at distance s apart need a perimeter 2 s + 2 π r (the
  taut cloth wraps their convex hull): laterally s_max = (P (1 + ε) − 2 π r) / 2.
- Forward/backward the front layers (上前 over 下前) may part at the hem: a
  fraction f_part of the overlap (sewn hem width minus P) adds to the ankles'
  separation. At the knees the layers stay closed.
- E(θ) blends the two as an ellipse in polar form:
  1 / E² = cos² θ / E_lat² + sin² θ / E_fwd².
- K's rest ellipse: the tube itself, semi-axes in ratio ``aspect``
  (front-back / lateral), perimeter P (Ramanujan's approximation).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from kitsuke.correction.profile import ConstraintProfile, LevelRegion
from kitsuke.ellipse import semi_axes_m


@dataclass(frozen=True)
class KimonoMeasures:
    """Standard measurements of a women's komon, size M (metres)."""

    back_width_m: float = 0.30  # 後幅
    front_width_m: float = 0.24  # 前幅
    overlap_panel_m: float = 0.15  # 衽幅
    hip_girth_m: float = 0.92  # body
    ease_m: float = 0.06  # worn tube at knee height = hip girth + ease
    hem_taper: float = 0.90  # tube at ankle height / at knee height (裾つぼまり)
    stretch_limit: float = 0.03  # woven silk
    knee_radius_m: float = 0.055
    ankle_radius_m: float = 0.035
    part_fraction: float = 0.30  # share of the hem's front overlap that may part (ankles only)
    aspect: float = 0.75  # tube cross-section, front-back over lateral

    @property
    def sewn_hem_m(self) -> float:
        """The hem as sewn, all panels laid flat: twice back, front and overlap widths, metres."""
        return 2.0 * (self.back_width_m + self.front_width_m + self.overlap_panel_m)


def provisional_profile(m: KimonoMeasures = KimonoMeasures(), n_theta: int = 36) -> ConstraintProfile:
    """Profile from the tube model above, E on ``n_theta`` directions over [0, π)."""
    theta = np.arange(n_theta) * math.pi / n_theta
    levels = {}
    for name, perim, radius in (
        ("knee", m.hip_girth_m + m.ease_m, m.knee_radius_m),
        ("ankle", (m.hip_girth_m + m.ease_m) * m.hem_taper, m.ankle_radius_m),
    ):
        if m.sewn_hem_m < perim:
            raise ValueError(f"{name}: sewn hem {m.sewn_hem_m:.2f} m narrower than the {perim:.2f} m tube")
        e_lat = (perim * (1.0 + m.stretch_limit) - 2.0 * math.pi * radius) / 2.0
        if e_lat <= 0.0:  # squared below, a negative E would come out positive
            raise ValueError(f"{name}: legs of radius {radius} m do not fit a tube of {perim:.3f} m")
        parting = m.part_fraction * (m.sewn_hem_m - perim) if name == "ankle" else 0.0
        e_fwd = e_lat + parting
        e = 1.0 / np.sqrt(np.cos(theta) ** 2 / e_lat**2 + np.sin(theta) ** 2 / e_fwd**2)
        levels[name] = LevelRegion(e, np.array(semi_axes_m(perim, 1.0 / m.aspect)))
    return ConstraintProfile(
        name="komon-M-provisional",
        knee=levels["knee"],
        ankle=levels["ankle"],
        provisional=True,
        provenance={
            "method": "geometric tube model (kitsuke.correction.provisional), not cloth simulation",
            "note": "PROVISIONAL: replace with a profile acquired from the cloth simulation",
            "garment": "komon",
            "body": "M",
            "measures": asdict(m),
        },
    )
