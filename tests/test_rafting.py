"""Vertical contact of the rigid backend (``ice_solver.contact``): floes riding over each other
(rafting) are pushed apart along z where their slabs overlap less vertically than in plan.
Contacts driven directly by a small leapfrog, and one ice-only scene in still water."""
from __future__ import annotations

import math

import numpy as np
import pytest

from coupler.config import ice_dt_limit
from coupler.errors import SimulationError
from ice_solver import contact

from inprocess import Run, scene
from test_contact import TWO, random_field, run_until

RHO_I, E_SOFT, T = 920.0, 1e7, 0.2


def discs(radius, xy, z, e=0.5, mu=0.3, max_overlap=0.5):
    """Contacts of discs of ``radius`` (n,) m, T thick, at plan centres ``xy`` and heights
    ``z``; with their masses, moments of inertia (n, 3) and positions X (n, 3)."""
    r = np.asarray(radius, dtype=float)
    n = len(r)
    mass = RHO_I * math.pi * r * r * T
    inertia = np.array([contact.slab_inertia("disc", m, T, radius=ri) for m, ri in zip(mass, r)])
    c = contact.Contacts(np.zeros((n, 4, 2)), np.ones(n, bool), r, r, np.full(n, T), mass,
                         modulus=E_SOFT, restitution=e, friction=mu, max_overlap=max_overlap)
    X = np.column_stack([np.asarray(xy, dtype=float), np.asarray(z, dtype=float)])
    return c, mass, inertia, X


def leapfrog(c, mass, inertia, X, V, t_end):
    """Kick-drift-kick of positions X and momenta under the contact forces alone (no gravity,
    no water) for ``t_end`` s at 1/200 of the shortest contact period; the discs' tilt is left
    out of the geometry (a disc's plan and vertical extent ignore it) and of I. Returns X, P
    and the angular momenta L (world frame)."""
    dt = min(contact.contact_period(E_SOFT, T, m, i, math.sqrt(i[2] * 2 / m))
             for m, i in zip(mass, inertia)) / 200
    R = np.repeat(np.eye(3)[None], len(mass), axis=0)
    P, L = V * mass[:, None], np.zeros_like(V)
    F, Tq = c.forces(X, R, P / mass[:, None], L / inertia)
    for _ in range(math.ceil(t_end / dt)):
        P, L = P + 0.5 * dt * F, L + 0.5 * dt * Tq
        X = X + dt * P / mass[:, None]
        F, Tq = c.forces(X, R, P / mass[:, None], L / inertia)
        P, L = P + 0.5 * dt * F, L + 0.5 * dt * Tq
    return X, P, L


def total_momenta(X, P, L):
    return P.sum(axis=0), (np.cross(X, P) + L).sum(axis=0)


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_disc_dropped_onto_another_rebounds_vertically_with_e(e):
    """A 0.6 m disc coming down at 1 m/s onto a 1.5 m disc rising at 1 m/s, concentric (plan
    overlap 1.2 m, six thicknesses): the contact is vertical, they separate along z at e times
    the approach speed (1.5 %, as head on) and keep their horizontal velocity, momentum is
    conserved to round-off."""
    c, m, inertia, X = discs([1.5, 0.6], [[0.0, 0.0], [0.0, 0.0]], [0.0, T + 1e-3], e=e)
    V0 = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    a, b, n, dep, p, k = c.geometry(X + [0.0, 0.0, -0.01] * np.array([[0], [1]]),
                                    np.repeat(np.eye(3)[None], 2, axis=0))
    assert n[0] == pytest.approx([0.0, 0.0, 1.0]) and dep[0] == pytest.approx(0.009)
    assert k[0] == pytest.approx(E_SOFT * T, rel=1e-12)
    P0 = (V0 * m[:, None]).sum(axis=0)
    X1, P1, L1 = leapfrog(c, m, inertia, X, V0, 0.1)
    v = P1 / m[:, None]
    assert X1[1, 2] - X1[0, 2] > T                          # apart again
    assert (v[1, 2] - v[0, 2]) / 2.0 == pytest.approx(e, rel=0.015)
    assert np.abs(v[:, :2]).max() < 1e-12
    assert np.abs(P1.sum(axis=0) - P0).max() < 1e-12 * m.sum()


def test_disc_sliding_over_another_conserves_momentum_and_angular_momentum():
    """A disc landing off-centre on another while sliding across it at 1 m/s: the vertical
    contact acts off both centres (torques) and friction in the plan slows the slide; linear
    and angular momentum (about the origin) are conserved to round-off."""
    c, m, inertia, X = discs([1.0, 0.8], [[0.0, 0.0], [0.6, 0.3]], [0.0, T + 1e-3], mu=0.5)
    V0 = np.array([[0.0, 0.0, 0.5], [1.0, 0.0, -0.5]])
    P0, L0 = total_momenta(X, V0 * m[:, None], np.zeros((2, 3)))
    X1, P1, L1 = leapfrog(c, m, inertia, X, V0, 0.1)
    P1t, L1t = total_momenta(X1, P1, L1)
    scale = np.abs(V0 * m[:, None]).sum()
    assert np.abs(P1t - P0).max() < 1e-12 * scale
    assert np.abs(L1t - L0).max() < 1e-12 * scale
    dv = P1[1] / m[1] - V0[1]
    assert dv[0] < -0.01                 # friction slowed the slide
    assert np.abs(L1[:, :2]).max() > 0   # the off-centre push tilts them


def test_random_field_has_vertical_contacts_and_conserves_momentum():
    """Over the random field of boxes and discs (slabs at heights +-0.2 m, 0.5 m thick) part of
    the contacts are vertical; all forces still sum to zero, moments too (round-off)."""
    args, kw, X, R, V, W = random_field(200, seed=5)
    kw["walls"] = {}
    c = contact.Contacts(*args, **kw)
    a, b, n, dep, p, k = c.geometry(X, R)
    vert = n[:, 2] != 0
    assert 10 < vert.sum() < len(a) - 10
    assert np.all(np.abs(n[vert, 2]) == 1.0) and np.all(n[~vert, 2] == 0.0)
    F, Tq = c.forces(X, R, V, W)
    scale = np.abs(F).sum()
    assert np.abs(F.sum(axis=0)).max() < 1e-13 * scale
    assert np.abs((np.cross(X, F) + Tq).sum(axis=0)).max() < 1e-13 * scale * 12.0


@pytest.mark.parametrize("dz", [0.0, 0.15, 0.18])
def test_edge_on_contacts_keep_the_horizontal_force(dz):
    """Discs of 1 m touching edge on (plan overlap 0.02 m) with the upper one raised by dz
    (vertical overlap 0.2 .. 0.02 m, above the plan overlap): the normal is horizontal and the
    force is E h_c delta along it, h_c the vertical overlap."""
    c, m, inertia, X = discs([1.0, 1.0], [[0.0, 0.0], [1.98, 0.0]], [0.0, dz])
    R = np.repeat(np.eye(3)[None], 2, axis=0)
    F, Tq = c.forces(X, R, np.zeros((2, 3)), np.zeros((2, 3)))
    h = T - dz
    assert F[1] == pytest.approx([E_SOFT * h * 0.02, 0.0, 0.0], rel=1e-12, abs=1e-9)
    assert np.array_equal(F[0], -F[1])
    boxes = contact.Contacts(np.array([contact_square(1.0)] * 2), np.zeros(2, bool),
                             np.zeros(2), np.full(2, math.sqrt(0.5)), np.full(2, T), m,
                             modulus=E_SOFT, restitution=0.5, friction=0.3, max_overlap=0.5)
    Xb = np.array([[0.0, 0.0, 0.0], [0.99, 0.2, dz]])
    Fb, _ = boxes.forces(Xb, R, np.zeros((2, 3)), np.zeros((2, 3)))
    assert Fb[1] == pytest.approx([E_SOFT * h * 0.01, 0.0, 0.0], rel=1e-9, abs=1e-9)


def contact_square(a):
    """Counter-clockwise plan vertices (4, 2) of a square of side a about its centre."""
    return 0.5 * a * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def test_the_axis_switches_where_the_overlaps_are_equal_with_the_same_force():
    """Plan overlap 0.02 m, vertical overlap just above and just below it: the normal turns
    from horizontal to vertical, the force's magnitude E h_c delta stays continuous (the
    vertical stiffness E min(delta, t) times the depth h_c)."""
    out = []
    for h in (0.02 * (1 + 1e-9), 0.02 * (1 - 1e-9)):
        c, m, inertia, X = discs([1.0, 1.0], [[0.0, 0.0], [1.98, 0.0]], [0.0, T - h])
        F, _ = c.forces(X, np.repeat(np.eye(3)[None], 2, axis=0), np.zeros((2, 3)),
                        np.zeros((2, 3)))
        out.append(F[1])
    assert out[0][2] == 0.0 and out[0][0] > 0
    assert out[1][0] == 0.0 and out[1][2] > 0
    assert np.linalg.norm(out[1]) == pytest.approx(np.linalg.norm(out[0]), rel=1e-8)


def test_floe_pushed_down_through_another_stops_naming_both():
    """A vertical overlap past max_overlap of the thickness stops the run, naming the pair."""
    c, m, inertia, X = discs([1.0, 1.0], [[0.0, 0.0], [0.5, 0.0]], [0.0, 0.08])
    with pytest.raises(SimulationError, match=r"rigid ice at t = 2\.5 s: floes 0 \(0\) and 1 "
                       r"\(1\) overlap by 0\.12 m vertically, more than ice\.rigid\."
                       r"max_overlap = 0\.5 of the thickness 0\.2 m"):
        c.forces(X, np.repeat(np.eye(3)[None], 2, axis=0), np.zeros((2, 3)),
                 np.zeros((2, 3)), t=2.5)


STACK = TWO.split("[[ice.floes]]")[0] + """[[ice.floes]]
shape = "disc"
center = [0.0, 0.0]
radius = 2.0
[[ice.floes]]
shape = "disc"
center = [{x!r}, 0.0]
radius = 0.5
offset_z = 1.02
"""


def test_floe_resting_on_another_carries_its_weight():
    """A 0.5 m disc released 2 cm above a 2 m disc (1 m thick, still water) lands on it and
    comes to rest there, entirely above the water: the vertical contact carries its weight,
    pressed in by m g / (E t) (0.1 %), nothing stops the run."""
    kw = dict(window=0.05, grid="", e=0.2, x=0.3,
              extra="contact_modulus = 1e7\ndamping_linear = 4.0")
    lim = ice_dt_limit(scene(STACK.format(dt=1e-9, **kw)))
    r = Run(scene(STACK.format(dt=lim, **kw)))
    run_until(r, 4.0)
    ice = r.ice
    s = ice.state
    a, b, n, dep, p, k = ice.contacts.geometry(s["X"], s["R"])
    assert len(a) == 1 and n[0] == pytest.approx([0.0, 0.0, 1.0])
    g = r.sc.water.gravity
    assert dep[0] == pytest.approx(ice.mass[1] * g / (1e7 * 1.0), rel=1e-3)
    assert np.abs(s["P"][1]).max() / ice.mass[1] < 1e-4
    assert s["X"][1, 2] - s["X"][0, 2] == pytest.approx(1.0 - dep[0], abs=1e-9)
