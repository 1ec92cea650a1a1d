"""Nonlinear statics and form-finding (SPEC §2, §5)."""

import copy
import math

import numpy as np
import pytest

from warpcat import assembly as asm
from warpcat import formfind as ff
from warpcat import nonlinear as nl
from warpcat import statics as lin
from warpcat.cli import main
from warpcat.mesh import CW, build_mesh, dof
from warpcat.params import make_variants
from warpcat.presets import preset


def _chain(n, length, EA, EI, loads, fixed, steps=1, constant=0.0, q0=None):
    """Newton on a chain of n co-rotational elements along x (dofs u, y, theta per node).
    loads(q, L0) -> external load vector, applied in `steps` steps on top of `constant`;
    fixed: dof indices held at 0."""
    h = np.full(n, length / n)
    L0 = h.copy()
    ndof = 3 * (n + 1)
    e = np.arange(n)
    d = np.stack([3 * e, 3 * e + 1, 3 * e + 2, 3 * e + 3, 3 * e + 4, 3 * e + 5], axis=1)
    free = np.setdiff1d(np.arange(ndof), fixed)
    q = np.zeros(ndof) if q0 is None else q0.copy()

    def residual(q, lam):
        fe, ke = nl.corot_beam(q[d], h, L0, EA, EI)
        f = np.zeros(ndof)
        np.add.at(f, d, fe)
        fext = lam * loads(q, L0) + constant
        return f - fext, ke, 1e-6 * (1.0 + np.max(np.abs(fext)))  # tolerance above the EA round-off

    for k in range(1, steps + 1):
        lam = k / steps
        r, ke, tol = residual(q, lam)
        for _ in range(100):
            if np.max(np.abs(r[free])) < tol:
                break
            K = np.zeros((ndof, ndof))
            for i in range(n):
                K[np.ix_(d[i], d[i])] += ke[i]
            q[free] -= np.linalg.solve(K[np.ix_(free, free)], r[free])
            r, ke, _ = residual(q, lam)
        else:
            raise AssertionError("chain did not converge")
    return q, h


def test_corotational_tangent_matches_finite_differences():
    rng = np.random.default_rng(0)
    qe = rng.normal(scale=0.05, size=(5, 6))
    h, L0 = np.full(5, 0.8), np.full(5, 0.79)
    f, K = nl.corot_beam(qe, h, L0, 1.4e7, 195.0)
    for j in range(6):
        dq = np.zeros_like(qe)
        dq[:, j] = 1e-7
        fp, _ = nl.corot_beam(qe + dq, h, L0, 1.4e7, 195.0, False)
        fm, _ = nl.corot_beam(qe - dq, h, L0, 1.4e7, 195.0, False)
        assert np.allclose((fp - fm) / 2e-7, K[:, :, j], rtol=1e-6, atol=1e-3)


def test_cantilever_small_load_and_large_rotation():
    L, EI, EA, n = 2.0, 100.0, 1e8, 20
    tip = 3 * n + 1

    def tip_load(P):
        return lambda q, L0: np.eye(3 * (n + 1))[tip] * (-P)

    P = 1.0  # Euler-Bernoulli: P L^3 / (3 EI)
    q, _ = _chain(n, L, EA, EI, tip_load(P), [0, 1, 2])
    assert -q[tip] == pytest.approx(P * L**3 / (3 * EI), rel=1e-3)
    # elastica at P L^2 / EI = 1 (Bisshopp & Drucker): tip deflections 0.30172 L down, 0.05643 L in
    q, _ = _chain(n, L, EA, EI, tip_load(EI / L**2), [0, 1, 2], steps=4)
    assert -q[tip] / L == pytest.approx(0.30172, rel=5e-3)
    assert -q[3 * n] / L == pytest.approx(0.05643, rel=2e-2)


def test_heavy_cable_matches_the_catenary():
    """A cable sagging a quarter of its span: with weight per arc length the FE equilibrium is
    the catenary, not the parabola (8 % apart here)."""
    H, w, span, n = 5000.0, 100.0, 100.0, 200
    c = w / H
    arc = 2 / c * math.sinh(c * span / 2)
    EA = 1e9  # stretch H/EA = 5e-6: inextensible for this check

    def weight(q, L0):
        f = np.zeros(3 * (n + 1))
        f[3 * np.arange(n) + 1] -= w * L0 / 2
        f[3 * np.arange(1, n + 1) + 1] -= w * L0 / 2
        return f

    pull = np.zeros(3 * (n + 1))
    pull[3 * n] = H  # horizontal pull at the far end, whose x is free
    # start on the catenary itself (nodes equally spaced in arc length); Newton then finds the
    # FE equilibrium next to it
    s = np.linspace(0.0, arc, n + 1)
    x = span / 2 + np.arcsinh(c * s - math.sinh(c * span / 2)) / c
    q0 = np.zeros(3 * (n + 1))
    q0[0::3] = x - s
    q0[1::3] = (np.cosh(c * (x - span / 2)) - math.cosh(c * span / 2)) / c
    q0[2::3] = np.arctan(np.sinh(c * (x - span / 2)))
    q, h = _chain(n, arc, EA, 1e-3, weight, [0, 1, 3 * n + 1], constant=pull, q0=q0)
    x_end = arc + q[3 * n]
    assert x_end == pytest.approx(span, rel=1e-4)
    sag = -q[3 * (n // 2) + 1]
    exact = (math.cosh(c * x_end / 2) - 1) / c
    assert sag == pytest.approx(exact, rel=1e-3)
    assert abs(sag - w * span**2 / (8 * H)) / exact > 0.05  # the parabola is far off
    assert np.max(np.abs(q - q0)[1::3]) < 0.05  # and Newton did move (the start is not exact)


@pytest.fixture(scope="module")
def design():
    return preset("en50318-2002")


def test_adjoint_gradient_matches_central_differences(design):
    prob = ff.Problem(design, elements=4)
    rng = np.random.default_rng(1)
    p = prob.x0() + rng.normal(scale=1.0, size=prob.nvar)
    _, g = prob.adjoint(p)
    eps = 1e-2  # mm; smaller steps drown in the Newton tolerance
    for j in [0, 7, 45, 89, 90, 140, 200, 289]:
        pp, pm = p.copy(), p.copy()
        pp[j] += eps
        pm[j] -= eps
        central = (prob.objective(pp) - prob.objective(pm)) / (2 * eps)
        assert g[j] == pytest.approx(central, rel=1e-5)


@pytest.mark.parametrize("presag", [0.0, 0.055])
def test_bfgs_reaches_the_targets(design, presag):
    d = copy.deepcopy(design)
    d.catenary.presag = presag
    r = ff.formfind(d, "adjoint", elements=8)
    assert r.max_error_mm < 0.1
    assert r.iterations > 0 and r.njev == r.nfev
    y = r.state.q[nl.ndof(build_mesh(d.catenary, 8).dropper_nodes, CW, 1)]
    assert np.min(y) == pytest.approx(-presag, abs=1e-6)


@pytest.mark.parametrize("tension", [15000.0, 20000.0, 27000.0])
def test_tensions_converge(design, tension):
    d = copy.deepcopy(design)
    d.catenary.contact_wire.tension = tension
    r = ff.formfind(d, "adjoint", elements=4)
    assert r.max_error_mm < 0.1


@pytest.mark.parametrize("presag", [0.0, 0.055])
def test_analytic_lengths_match_the_fe_for_strings(design, presag):
    """With (nearly) no bending stiffness the FE reproduces the analytic string lengths;
    with the real EI the messenger's bending at its supports lifts it by a few mm."""
    d = copy.deepcopy(design)
    d.catenary.presag = presag
    d.catenary.contact_wire.bending_stiffness = 1e-3
    d.catenary.messenger_wire.bending_stiffness = 1e-3
    r = ff.formfind(d, "adjoint", elements=8)
    # the FE weighs the arc, the analytic string the span: the MW sags more by about the arc
    # excess (8/3)(f/L)^2 of its sag f
    f = d.catenary.encumbrance - np.min(r.analytic.mw)
    bound_mm = 1000 * 2 * (8 / 3) * (f / d.catenary.span_length) ** 2 * f
    assert r.errors_mm["MW dropper y (analytic)"] < bound_mm < 0.5
    assert np.max(np.abs(r.lengths - r.analytic.unstressed(d.catenary.droppers.stiffness))) < bound_mm / 1000


@pytest.fixture(scope="module")
def found30(design):
    return ff.formfind(design, "adjoint", elements=30)


def test_linear_model_reproduces_the_nonlinear_state(design, found30):
    check = ff.linear_check(design, found30, elements=30)
    assert check["cw_height_mm"] < 1.0
    assert check["dropper_force_pct"] < 1.0


def test_analytic_lengths_agree_with_the_fe_lengths(design, found30):
    """The analytic method with its closed-form messenger-bending corrections agrees with the
    FE within 2 mm; the plain string method misses by more (the MW lifts at its supports)."""
    k_d = design.catenary.droppers.stiffness
    assert np.max(np.abs(found30.lengths - found30.analytic.unstressed(k_d))) < 2e-3
    plain = ff.analytic_lengths(design, ff.Problem(design, 4).vd, bending=False)
    assert np.max(np.abs(found30.lengths - plain.unstressed(k_d))) > 3e-3


def test_batched_perturbed_lengths_match_the_nonlinear_solve(design, found30):
    from warpcat.batch_statics import static_states
    rng = np.random.default_rng(5)
    lengths = found30.lengths[None] + np.concatenate([np.zeros((1, 90)), rng.uniform(-0.01, 0.01, (3, 90))])
    y1, e0, passes = static_states(design, lengths, elements=30)
    assert np.all(passes > 0)
    mesh = build_mesh(design.catenary, 30)
    vd = asm.variant_data(design, make_variants(design, 90), 0)
    model = nl.make_model(mesh, design, vd)
    nodes = np.arange(mesh.nnode)
    for v in range(len(lengths)):
        y_host, _ = lin.step1(mesh, design, vd, lengths[v])
        assert np.allclose(y1[v], y_host, rtol=0, atol=1e-10)
        q = nl.solve(model, lengths[v], found30.L0, guess=found30.state.q).q
        assert np.max(np.abs(y1[v][dof(nodes, CW)] - q[nl.ndof(nodes, CW, 1)])) < 1e-3


def test_formfind_writes_a_design_that_runs(tmp_path, capsys):
    out = tmp_path / "ff.toml"
    assert main(["formfind", "--elements", "4", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "largest target error" in text and "linear vertical model vs nonlinear" in text
    assert main(["run", "--design", str(out), "--json", "--elements", "4", "--dt", "1e-3"]) == 0


def test_non_convergence_names_the_load_step_and_residual(design, monkeypatch):
    from warpcat.errors import SolveError
    mesh = build_mesh(design.catenary, 4)
    vd = asm.variant_data(design, make_variants(design, 90), 0)
    model = nl.make_model(mesh, design, vd)
    lengths = lin.design_lengths(mesh, design, vd)
    monkeypatch.setattr(nl, "MAX_NEWTON", 1)
    with pytest.raises(SolveError) as e:
        nl.solve(model, lengths, load_steps=2, max_cuts=0)
    msg = str(e.value)
    assert "load step 1/2" in msg and "largest residual" in msg and "tolerance" in msg
