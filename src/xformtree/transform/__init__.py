"""Affine 4x4 matrices, transform operations (TRS, ordered ops, pivots) and keyframes."""
