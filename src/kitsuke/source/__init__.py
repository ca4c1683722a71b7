"""Sources of motion: BVH files (camera, video and image come with the live issue)."""
