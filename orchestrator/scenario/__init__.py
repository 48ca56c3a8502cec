"""Scenario YAML -> Scenario (validated, defaults filled, agents placed)."""

from .load import Scenario, load_scenario

__all__ = ["Scenario", "load_scenario"]
