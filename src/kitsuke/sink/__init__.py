"""Sinks: BVH export, reports (JSON), cloth files (npz, meshes, preview), video and PNG, atomic writes."""
