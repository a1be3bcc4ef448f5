"""Scenes: ray workloads from real geometry (placeholder docstring, expanded below)."""
