"""Cloth stage: the kimono on the corrected body (garment, body, XPBD solver)."""
