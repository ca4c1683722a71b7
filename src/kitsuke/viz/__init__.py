"""Pictures: floor-plane regions and trajectories, joint heights (matplotlib)."""
