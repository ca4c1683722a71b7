"""Pose from images: MediaPipe landmarks to kitsuke's skeleton."""
