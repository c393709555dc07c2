"""Scenarios as data: a model, its parameters, initial state, inputs and stop events (TOML).

The names below are imported on first use (PEP 562), so that :mod:`.listing` (``gyrowheel
scenarios``) reads the built-in files without importing the signals' compiled code.
"""

__all__ = [
    "Scenario", "ScenarioError", "Signal", "SignalError", "load", "load_file", "from_dict", "builtin",
    "builtin_names", "builtin_models", "coerce",
]

_FROM = {
    "ScenarioError": "..modelspec",
    "Signal": "..signals",
    "SignalError": "..signals",
    "Scenario": ".scenario",
    "builtin": ".scenario",
    "builtin_models": ".scenario",
    "builtin_names": ".scenario",
    "coerce": ".scenario",
    "from_dict": ".scenario",
    "load": ".scenario",
    "load_file": ".scenario",
}


def __getattr__(name):
    if name in _FROM:
        import importlib

        value = getattr(importlib.import_module(_FROM[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
