"""Posture correction: constraint profiles (E, K), the paper's corrector, baselines, metrics.

- ``region.py``:    paper §3.1, referencing K from a pose.
- ``paper.py``:     paper §3.2, correcting one frame (thighs, then shanks).
- ``profile.py``:   the constraint profile file (E(θ), K's area and each leg's reach per level).
- ``provisional.py``: the geometric profile from kimono measurements, before acquisition.
- ``result.py``:    what a corrector gives back (one frame, a clip) and the Corrector protocol.
- ``baselines.py``: no correction, hip angle clamps, per-frame projection.
- ``apply.py``:     write a correction back into a skeleton's joint rotations.
- ``floor.py``:     corrected feet kept above the floor (a clip raised, the try-on's knee bent).
- ``metrics.py``:   figures of merit (violations, continuity, linkage) and their table.
- ``compiled.py``:  mypyc's build of paper.py and region.py, and their source beside it.
"""
