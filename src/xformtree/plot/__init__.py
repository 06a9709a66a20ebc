"""Pictures of scenes (matplotlib, imported lazily)."""
