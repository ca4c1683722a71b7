"""Sinks: BVH export, reports (JSON, table), cloth files (npz, meshes, preview), video and PNG, atomic writes."""
