"""Readers and writers of scene formats (one subpackage per format, each registering its
reader in :mod:`xformtree.io.registry`), plus atomic file output and streamed text rows."""
