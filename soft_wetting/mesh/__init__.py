"""Meshes: gmsh builders (lengths in ℓ), physical tags, scene adapters and output."""
