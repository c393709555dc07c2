"""A stub benchmark model added by docs/model_contract.md's checklist alone: a planar pendulum.

A point mass m on a massless rod of length l under gravity g, hinged at the origin; theta the
angle from the downward vertical (rad), omega = theta dot (rad/s). An optional hinge torque
``tau`` (N m) is the model's input. Energy E = m l^2 omega^2 / 2 - m g l cos theta is its
invariant. The "fall" event is |theta| reaching ``events.max_angle_deg`` (it swings over).
Its small-swing frequency sqrt(g / l) / (2 pi) is the linearised frequency. Nothing in the
core of gyrowheel names it: tests/test_model_contract.py registers it with one line.
"""
