"""Motion data: skeleton, motion (forward kinematics), the canonical lower body."""
