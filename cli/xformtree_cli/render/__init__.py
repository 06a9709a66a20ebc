"""Rendering library results as text, csv and json."""
