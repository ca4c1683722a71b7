"""Sinks: BVH export, reports (JSON, table), atomic file writing."""
