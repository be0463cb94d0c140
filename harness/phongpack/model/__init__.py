"""Scenes, meshes, cameras and resolved frames: what is drawn, independent of how."""
