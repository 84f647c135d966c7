"""Scene configuration: schema (frozen dataclasses), loading/validation, derived groups."""

from soft_wetting.config.loader import (
    load_scene,
    parse_override,
    scene_to_dict,
    scene_to_toml,
    scene_warnings,
)
from soft_wetting.config.scales import DerivedGroups, derived_groups
from soft_wetting.config.schema import Scene

__all__ = [
    "DerivedGroups",
    "Scene",
    "derived_groups",
    "load_scene",
    "parse_override",
    "scene_to_dict",
    "scene_to_toml",
    "scene_warnings",
]
