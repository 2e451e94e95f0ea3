"""Vectorised kinematics of the UR family and pose helpers on (N,4,4) arrays."""
