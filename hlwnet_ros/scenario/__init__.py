"""Scenario configuration: the :class:`Scenario` dataclass, presets and YAML loading."""

from hlwnet_ros.scenario.config import PHYSICS_FIELDS, Scenario, allowed_values, field_docs
from hlwnet_ros.scenario.presets import PRESETS, load_scenario, parse_overrides

__all__ = ['PHYSICS_FIELDS', 'PRESETS', 'Scenario', 'allowed_values', 'field_docs',
           'load_scenario', 'parse_overrides']
