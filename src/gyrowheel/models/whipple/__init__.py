"""The Whipple bicycle benchmark (Meijaard, Papadopoulos, Ruina, Schwab 2007): the workbench's second model.

Derived with Kane's method (``derive``, needs sympy), printed into compiled scalar functions
(``codegen`` -> ``equations``), assembled into a first-order system (``dynamics``) integrated by a
compiled DOP853 (``integrator``), linearised about the upright straight run (``linear``), and
checked against Meijaard's Appendix A closed forms coded independently (``benchmark``).
README.md in this folder: coordinates, signs, inputs, parameters, what the tests anchor to.
"""

from .benchmark import canonical_matrices as benchmark_matrices
from .dynamics import (N_STATE, STATE_NAMES, accelerations, energy, pitch, reduced, residuals, rhs, rhs_py,
                       state_speeds, upright_state)
from .integrator import Run, simulate
from .linear import (Linear, bifurcation_speed, canonical_matrices, capsize_speed, eigenvalues, eigenvalues_vs_speed,
                     input_matrix, jacobian, state_matrix, weave_speed)
from .packed import P_LEN, pack, set_torques, unpack
from .params import BENCHMARK, FIELDS, TABLE, Params, ParamsError

__all__ = [
    "Params", "ParamsError", "BENCHMARK", "FIELDS", "TABLE",
    "pack", "unpack", "set_torques", "P_LEN",
    "rhs", "rhs_py", "pitch", "reduced", "accelerations", "state_speeds", "energy", "residuals", "upright_state",
    "N_STATE", "STATE_NAMES",
    "simulate", "Run",
    "Linear", "canonical_matrices", "state_matrix", "input_matrix", "eigenvalues", "eigenvalues_vs_speed",
    "weave_speed", "capsize_speed", "bifurcation_speed", "jacobian",
    "benchmark_matrices",
]
