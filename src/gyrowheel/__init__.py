"""gyrowheel: a cross-validation workbench for multibody engines on the Gyrover one-wheel robot.

    import gyrowheel
    ref = gyrowheel.reference("paper_robot", duration=1.0)       # Kane at REFERENCE_SETTINGS
    mj = gyrowheel.simulate("paper_robot", "mujoco", duration=1.0, dt=5e-4)
    cmp = gyrowheel.compare("paper_robot", ["mujoco", "exudyn"], duration=1.0)

The API (docs/api.md) lives in :mod:`gyrowheel.api` and is imported on first use, so
``import gyrowheel`` stays fast and imports no engine package.
"""

import os as _os
import sys as _sys

if _sys.argv and _os.path.basename(_sys.argv[0]) == "gyrowheel":  # the script: Ctrl-C, SIGTERM handled from here
    from . import _interrupts

    _interrupts.install()


__all__ = ["__version__", "load_scenario", "simulate", "reference", "compare", "description_files",
           "engine_names", "capabilities", "REFERENCE_SETTINGS", "Trajectory", "Scenario", "verdicts", "score",
           "advise", "check", "report", "modes", "sweep"]

_API = {"load_scenario", "simulate", "reference", "compare", "description_files", "model_files", "engine_names",
        "capabilities", "REFERENCE_SETTINGS", "verdicts", "score", "advise", "check", "report", "modes", "sweep"}


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("gyrowheel")
    except metadata.PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name):  # PEP 562: the API (and the version, read from the install) on first use
    if name == "__version__":
        return _version()
    if name in _API:
        from . import api

        return getattr(api, name)
    if name == "Trajectory":
        from .trajectory import Trajectory

        return Trajectory
    if name == "Scenario":
        from .scenarios import Scenario

        return Scenario
    raise AttributeError(f"module 'gyrowheel' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
