"""Params: Meijaard's Table 1 names and values, units and ranges, the errors name the field."""

import math

import numpy as np
import pytest

from gyrowheel.models.whipple import dynamics as dyn
from gyrowheel.models.whipple.packed import OFFSET, P_LEN, pack, param, unpack
from gyrowheel.models.whipple.params import FIELDS, TABLE, Params, ParamsError

# Meijaard et al. 2007 Table 1, as typed in moorepants/DynamicistToolKit dtk/bicycle.py:
# benchmark_parameters (and hazelnusse/OBD whipple/bikeparameters/benchmark.txt)
TABLE1 = {
    "w": 1.02, "c": 0.08, "lam": math.pi / 10.0, "g": 9.81, "rR": 0.3, "mR": 2.0, "IRxx": 0.0603, "IRyy": 0.12,
    "xB": 0.3, "zB": -0.9, "mB": 85.0, "IBxx": 9.2, "IByy": 11.0, "IBzz": 2.8, "IBxz": 2.4,
    "xH": 0.9, "zH": -0.7, "mH": 4.0, "IHxx": 0.05892, "IHyy": 0.06, "IHzz": 0.00708, "IHxz": -0.00756,
    "rF": 0.35, "mF": 3.0, "IFxx": 0.1405, "IFyy": 0.28,
}


def test_fields_and_defaults_are_table1():
    assert Params.field_names() == FIELDS == tuple(TABLE1)
    assert Params().as_dict() == TABLE1  # exact: the same decimal literals
    assert set(TABLE) == set(FIELDS)
    assert all(TABLE[n].unit for n in FIELDS)
    assert Params.units()["lam"] == "rad" and Params.units()["IBxz"] == "kg m^2"
    assert Params().outside_validated() == []


def test_validated_ranges_lie_inside_hard_ranges():
    for n, info in TABLE.items():
        lo, hi = info.validated
        hlo, hhi = info.hard
        assert lo <= TABLE1[n] <= hi, n  # the benchmark is validated
        assert (hlo <= lo if info.closed_lo else hlo < lo) and hi < hhi, n


@pytest.mark.parametrize("change, field", [
    ({"mR": -1.0}, "mR"),
    ({"mB": -0.1}, "mB"),
    ({"rR": 0.0}, "rR"),
    ({"rF": -0.35}, "rF"),
    ({"w": 0.0}, "w"),
    ({"lam": math.pi / 2}, "lam"),
    ({"g": -9.81}, "g"),
    ({"IRxx": -0.01}, "IRxx"),
    ({"IRyy": 0.2}, "IRyy"),  # > 2 IRxx: a wheel thinner than a flat disk
    ({"IFyy": 0.3}, "IFyy"),
    ({"IBxz": 6.0}, "IBxz"),  # IBxz^2 > IBxx IBzz: not positive semi-definite
    ({"IByy": 13.0}, "IByy"),  # > the sum of the other two principal moments (10 + 2)
    ({"IByy": 7.0}, "IByy"),  # < their difference (10 - 2)
    ({"IHyy": 0.07}, "IHyy"),
    ({"zB": float("nan")}, "zB"),
    ({"xH": float("inf")}, "xH"),
    ({"c": "0.08"}, "c"),
    ({"mF": True}, "mF"),
])
def test_hard_violations_name_the_field(change, field):
    with pytest.raises(ParamsError, match=rf"^params\.{field}:"):
        Params(**change)
    assert issubclass(ParamsError, ValueError)


def test_limits_that_are_allowed():
    # zero masses and inertias and gravity are physical (a massless wheel, no gravity); a flat
    # disk wheel (IRyy = 2 IRxx) and a negative trail too
    P = Params(mR=0.0, IRxx=0.06, IRyy=0.12, g=0.0, c=-0.02)
    assert P.outside_validated() == ["mR"]  # g = 0 is validated (K0 is formed with g = 1), mR = 0 not
    assert Params(w=3.0).outside_validated() == ["w"]
    assert Params().replace(mB=90).mB == 90.0 and isinstance(Params(mB=90).mB, float)


def test_pack_roundtrip_and_accessors():
    P = Params(mB=70.0, lam=0.3)
    p = pack(P, T_phi=1.0, T_delta=2.0, T_theta=3.0)
    assert p.shape == (P_LEN,) and unpack(p) == P
    assert param(p, "mB") == 70.0 and p[OFFSET["lam"]] == 0.3
    assert tuple(p[-3:]) == (1.0, 2.0, 3.0)


def test_pitch_solver():
    """Newton on the contact constraint: zero upright; far from the guess it still converges."""
    p = pack(Params())
    assert dyn.pitch(0.0, 0.0, 0.1, p) == pytest.approx(0.0, abs=1e-16)
    th = dyn.pitch(0.6, -0.8, 0.0, p)
    th2 = dyn.pitch(0.6, -0.8, th + 0.05, p)
    assert abs(th) > 1e-3 and abs(th - th2) < 1e-15
    x = np.zeros(dyn.N_STATE)
    x[3], x[4], x[5] = 0.6, th, -0.8
    r = np.empty(5)
    dyn.residuals(x, p, r)
    assert abs(r[0]) < 1e-15 and abs(r[1]) < 1e-15
