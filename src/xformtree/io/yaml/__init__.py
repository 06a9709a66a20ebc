"""YAML scenes: the YAML 1.2 parser with locations, the scene reader and the writer."""

from ..registry import register_reader

register_reader("yaml", (".yaml", ".yml"), "xformtree.io.yaml.read:load_yaml_scene")
