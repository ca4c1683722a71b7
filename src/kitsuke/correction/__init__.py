"""Posture correction: constraint profiles (E, K), the paper's corrector, baselines, metrics.

- ``region.py``:    paper §3.1, referencing K from a pose.
- ``paper.py``:     paper §3.2, correcting one frame (thighs, then shanks).
- ``profile.py``:   the constraint profile file (E(θ) and K's area per level).
- ``baselines.py``: no correction, hip angle clamps, per-frame projection.
- ``apply.py``:     write a correction back into a skeleton's joint rotations.
- ``metrics.py``:   figures of merit (violations, continuity, linkage).
"""
