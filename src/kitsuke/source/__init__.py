"""Sources: BVH files (``bvh``) and images, video files and cameras (``frames``)."""
