"""Baselines share the corrector interface and do what they claim."""

import math

import numpy as np
import pytest

from kitsuke.core.lower_body import HIP, KNEE, heading_frames, lower_body_from_motion
from kitsuke.core.mapping import find_mapping
from kitsuke.correction.baselines import METHODS, HipClampCorrector, NoCorrection, make_corrector
from kitsuke.correction.profile import load_profile
from kitsuke.experiment.paper_motions import PAPER_MOTIONS, paper_motion


def _lower(name):
    m = paper_motion(name)
    return lower_body_from_motion(m, find_mapping(m.skeleton, name))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("motion", PAPER_MOTIONS)
def test_stream_equals_batch(method, motion):
    lower = _lower(motion)
    c = make_corrector(method, load_profile())
    batch = c.correct(lower)
    c.reset()
    stream = np.stack([c.step(p).positions_m for p in lower.positions_m])
    assert np.abs(stream - batch.positions_m).max() < 1e-12
    assert batch.method == method


def test_clamp_takes_a_knee_at_its_hip_without_a_warning():
    """A knee at its hip divided 0 by 0 (a RuntimeWarning on every such frame); it is left as it is."""
    import warnings

    lower = _lower("front_lift")
    pose = lower.positions_m[:1].copy()
    pose[0, KNEE["l"]] = pose[0, HIP["l"]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = HipClampCorrector().step(pose[0])
    assert np.isfinite(out.positions_m).all()
    np.testing.assert_array_equal(out.positions_m[KNEE["l"]], pose[0, KNEE["l"]])


def test_none_is_identity():
    lower = _lower("side_spread")
    r = NoCorrection().correct(lower)
    assert np.array_equal(r.positions_m, lower.positions_m)
    assert not r.changed.any()


def test_clamp_keeps_thigh_within_limits():
    lower = _lower("front_lift")
    clamp = HipClampCorrector(flexion_max_rad=math.radians(30))
    r = clamp.correct(lower)
    _, fwd = heading_frames(r.positions_m)
    u = r.positions_m[:, KNEE["r"]] - r.positions_m[:, HIP["r"]]
    flex = np.degrees(np.arctan2(np.einsum("fi,fi->f", u, fwd), -u[:, 1]))
    assert flex.max() <= 30.0 + 1e-6
    assert r.changed.any()
    # The raw lift went far beyond it.
    u0 = lower.positions_m[:, KNEE["r"]] - lower.positions_m[:, HIP["r"]]
    assert np.degrees(np.arctan2(np.einsum("fi,fi->f", u0, fwd), -u0[:, 1])).max() > 70


def test_unknown_method():
    profile = load_profile()
    with pytest.raises(ValueError, match="unknown method 'magic'"):
        make_corrector("magic", profile)
