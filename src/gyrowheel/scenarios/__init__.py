"""Scenarios as data: a model, its parameters, initial state, inputs and stop events (TOML)."""

from ..modelspec import ScenarioError
from ..signals import Signal, SignalError
from .scenario import Scenario, builtin, builtin_models, builtin_names, from_dict, load, load_file

__all__ = [
    "Scenario", "ScenarioError", "Signal", "SignalError", "load", "load_file", "from_dict", "builtin",
    "builtin_names", "builtin_models",
]
