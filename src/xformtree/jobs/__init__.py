"""Jobs over scenes and files: apply (bake a scene), batch (many files), points, convert."""
