"""Rotations in every representation (quaternion, matrix, Euler, axis-angle, rotation
vector), SLERP, the conversion registry behind ``xft rot`` and the dialect table."""
