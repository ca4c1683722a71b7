"""Small canonical lower bodies with feet, shared by the floor and foot-turn tests (metres, Y up, forward +Z)."""

from __future__ import annotations

import numpy as np

from kitsuke.core.lower_body import ANKLE, HEEL, HIP, KNEE, PELVIS, TOE


def standing_pose(pelvis_y: float, ankle_drop: float = 0.42) -> np.ndarray:
    """(11, 3) both legs straight down from hips 0.2 m apart, feet flat, toes 0.15 m ahead of the ankles."""
    p = np.zeros((11, 3))
    for s, x in (("l", 0.1), ("r", -0.1)):
        p[HIP[s]] = [x, pelvis_y, 0.0]
        p[KNEE[s]] = [x, pelvis_y - 0.42, 0.02]
        p[ANKLE[s]] = [x, pelvis_y - 0.42 - ankle_drop, 0.0]
        p[HEEL[s]] = p[ANKLE[s]] + [0.0, -0.05, -0.05]
        p[TOE[s]] = p[ANKLE[s]] + [0.0, -0.05, 0.15]
    p[PELVIS] = [0.0, pelvis_y, 0.0]
    return p


def standing_clip(n: int = 40) -> np.ndarray:
    """(n, 11, 3) the standing pose held: toes 3 cm above the floor, pointing forward."""
    return np.repeat(standing_pose(0.92)[None], n, axis=0)


def pointed(raw: np.ndarray, frames: np.ndarray, drop_m: np.ndarray, ahead_m: np.ndarray | None = None) -> np.ndarray:
    """A copy of (F, 11, 3) ``raw`` with the right toe ``drop_m`` below its ankle on ``frames`` (the
    foot's length kept): forward of the ankle, or ``ahead_m`` forward (negative: behind), the
    rest of the length sideways."""
    cor = raw.copy()
    length = np.linalg.norm(raw[0, TOE["r"]] - raw[0, ANKLE["r"]])
    for i, (f, d) in enumerate(zip(frames, drop_m)):
        z = np.sqrt(length**2 - d**2) if ahead_m is None else ahead_m[i]
        x = np.sqrt(max(0.0, length**2 - d**2 - z**2))
        cor[f, TOE["r"]] = raw[f, ANKLE["r"]] + [-x, -d, z]
    return cor
