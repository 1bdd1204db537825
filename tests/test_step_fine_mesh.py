"""The C step on a 10x finer mesh of the default rotor (444 DOFs, the same 14 modes).

The full-model synchronous response the speed tables hold is a band solve of the dynamic
stiffness, whose condition number grows from 1e8 (48 DOFs) to 2e12-5e13 (444 DOFs, near
the critical).  Unrefined, the solves carried noise of 1e-6 .. 1.6e-5 of the response that
changed from speed to speed, so the tables' midpoint checks failed everywhere and every
cell took the finest spacing (1677 entries over a run-up instead of 535).  The step now
refines the X0 and X0_W solves once with the residual in extended precision.

References here are independent of the step: numpy's dense LU of the same model data,
refined three times with the residual (and the dynamic stiffness) in numpy's long double.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorbal.bench.step import refined_model_dict
from rotorfe import (Excitation, PointUnbalance, RotorSystem, forcing_vectors,
                     harmonic_response, load_model, rotor_from_dict)
from rotorfe.export import export_model
from step import Step, build_library

TWO_PI = 2 * math.pi
ME, ANGLE = 2e-5, 0.3


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    return build_library(tmp_path_factory.mktemp("lib"))


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    """{name: (system, model file, unbalance node)}: the default mesh and the 10x one, an
    unbalance at the same point of the shaft (node 7, resp. 61)."""
    folder = tmp_path_factory.mktemp("models")
    base = RotorSystem(load_model("deepthikumar2013"))
    # 10x shorter elements: the core's rigid-body check misreads the stiffer shaft terms
    fine = RotorSystem(rotor_from_dict(refined_model_dict("deepthikumar2013", 10)),
                       require_support=False)
    return {"base": (base, export_model(base, folder / "base.rsm"), 7),
            "fine": (fine, export_model(fine, folder / "fine.rsm"), 61)}


def unbalance_load(system, node, w):
    """Nodal load of a point unbalance ME at ANGLE at speed w (the export's convention:
    f0 - i f90 with f0 = me (cos a, sin a), f90 = me (-sin a, cos a) at the node's u, v)."""
    f = np.zeros(system.ndof, complex)
    e = ME * np.exp(1j * ANGLE)
    f[system.dof(node, "u")] = w * w * e
    f[system.dof(node, "v")] = -1j * w * w * e
    return f


def refined_solution(system, f, w):
    """D(w)^-1 f, D = K - w^2 M + i w (C + w G), by a dense LU refined three times with D
    and the residual in long double."""
    ld = np.longdouble
    wl = ld(w)
    dr = system.K(0.0).astype(ld) - wl * wl * system.M.astype(ld)
    di = wl * (system.C(0.0).astype(ld) + wl * system.G.astype(ld))
    d = dr.astype(float) + 1j * di.astype(float)
    q = np.linalg.solve(d, f)
    for _ in range(3):
        qr, qi = q.real.astype(ld), q.imag.astype(ld)
        rr = f.real - (dr @ qr - di @ qi)
        ri = f.imag - (dr @ qi + di @ qr)
        q = q + np.linalg.solve(d, rr.astype(float) + 1j * ri.astype(float))
    return q


def make_step(path, node, library):
    s = Step(path, library=library)
    s.set_param(s.par_unbalance(0, 0), node)
    s.set_param(s.par_unbalance(0, 1), ME)
    s.set_param(s.par_unbalance(0, 2), ANGLE)
    return s


def test_the_reference_is_the_harmonic_solution_on_the_default_mesh(meshes):
    """The test's own load and solve agree with rotorfe.harmonic where the problem is well
    conditioned."""
    system, _, node = meshes["base"]
    w = 500.0
    q = refined_solution(system, unbalance_load(system, node, w), w)
    exc = Excitation(points=(PointUnbalance(node, ME, ANGLE),))
    h = harmonic_response(system, [w], forcing_vectors(system, exc))[0]
    assert np.max(np.abs(q - h)) < 1e-8 * np.max(np.abs(h))


@pytest.mark.parametrize("mesh", ["base", "fine"])
@pytest.mark.parametrize("w", [500.0, 1040.0])   # grid speeds; 1040 rad/s next to the critical
def test_steady_state_solves_the_model_data_on_a_fine_mesh(meshes, library, mesh, w):
    """At a grid speed the steady state is the table entry itself.  Measured: 3.5e-14 and
    5.5e-13 (default mesh), 1.1e-10 and 4.7e-10 (fine mesh); before the refinement 6.4e-7
    and 1.6e-5 on the fine mesh."""
    system, path, node = meshes[mesh]
    s = make_step(path, node, library)
    u = [0.0] * s.layout.n_in
    u[0] = w
    s.init(0.0, u)
    dofs = [system.dof(p.node, a) for p in system.rotor.probes for a in "uv"]
    q = refined_solution(system, unbalance_load(system, node, w), w)[dofs]
    got = np.array(s.outputs[:len(dofs)])
    assert np.max(np.abs(got - q.real)) < 1e-8 * np.max(np.abs(q))


def test_a_fine_mesh_needs_no_more_table_entries_than_the_default_mesh(meshes, library):
    """The same rotor, the same run-up (5 -> 180 Hz in 10 s, 1 ms): the tables follow the
    physics, not the mesh.  Measured 535 entries on both meshes; before the refinement, over
    rsbench's 35 s run-up across the same speeds, 535 and 1677."""
    counts = {}
    for name in ("base", "fine"):
        _, path, node = meshes[name]
        s = make_step(path, node, library)
        h, w0, acc = 1e-3, TWO_PI * 5.0, TWO_PI * 17.5
        u, du = [0.0] * s.layout.n_in, [0.0] * s.layout.n_in
        u[0], du[0] = w0, acc
        s.init(0.0, u, du)
        for k in range(10000):
            u[0] = w0 + acc * k * h
            s.step(k * h, h, u, du)
        counts[name] = s.table_entries
    assert counts["base"] > 100
    assert counts["fine"] <= 1.1 * counts["base"], counts
