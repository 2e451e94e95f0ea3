"""Meshcat drawing of the guidance voxels, tool arrow and ghost robot."""
