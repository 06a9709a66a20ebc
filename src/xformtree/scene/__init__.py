"""The scene model every reader fills (frames, parents, locals at a time, ops, mesh
sources, findings, metadata), its composition, queries, chain explanations and checks."""
