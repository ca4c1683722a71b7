"""Coarse settings the tests share, where the default resolution would take minutes."""

from kitsuke.acquisition.sweep import SweepSettings

# A coarse garment: skirt 8 x 24, sleeves 4 columns x (2 * 4 + 1) rows each, then the skinned
# upper body (10 rings of 48) and obi (2 rings of 48): 192 + 72 = 264 simulated, 840 in all.
COARSE_MESH = {"skirt_rows": 8, "skirt_cols": 24, "sleeve_cols": 4, "sleeve_drop_rows": 4}
COARSE_N_SIM, COARSE_N = 264, 840

# The acquisition's sweeps on a 16 x 36 skirt (the `kitsuke acquire --coarse` mesh).
COARSE_SWEEP = SweepSettings(mesh=(("skirt_rows", 16), ("skirt_cols", 36), ("sleeve_cols", 5), ("sleeve_drop_rows", 5)))
