"""Shared fixtures: the bundled models and small programmatic rotors."""

from __future__ import annotations

import copy

import pytest

from rotorfe import RotorSystem, load_model, rotor_from_dict

STEEL = {"e_pa": 2.1e11, "rho_kg_m3": 7850.0, "nu": 0.3}


def shaft_dict(*, n_el=20, length=1.0, od=0.02, idia=0.0, rho=7850.0, bearings=None,
               discs=(), timoshenko=False, damping=None):
    """A uniform shaft as a model dict (nodes 1..n_el+1)."""
    d = {
        "schema_version": 1,
        "name": "test_shaft",
        "timoshenko": timoshenko,
        "materials": {"steel": {**STEEL, "rho_kg_m3": rho}},
        "elements": [{"length_m": length / n_el, "od_m": od, "id_m": idia,
                      "material": "steel", "count": n_el}],
        "discs": [dict(x) for x in discs],
        "bearings": bearings if bearings is not None else [
            {"node": 1, "kxx_n_m": 1e12, "kyy_n_m": 1e12},
            {"node": n_el + 1, "kxx_n_m": 1e12, "kyy_n_m": 1e12}],
    }
    if damping:
        d["damping"] = damping
    return d


@pytest.fixture(scope="session")
def deepthi():
    return RotorSystem(load_model("deepthikumar2013"))


@pytest.fixture
def deepthi_dict():
    import tomllib
    from rotorfe.loader import resolve_model_path
    with open(resolve_model_path("deepthikumar2013"), "rb") as fh:
        return copy.deepcopy(tomllib.load(fh))


def build(d, **kw):
    return RotorSystem(rotor_from_dict(d), **kw)
