"""Offline acquisition: the constraint regions E and K measured from the cloth simulation."""
