"""Nonlinear statics and form-finding (docs/model.md §2, §5)."""

import copy
import math

import numpy as np
import pytest

from warpcat.cli.main import main
from warpcat.design.variants import make_variants, variant_data
from warpcat.fem.mesh import CW, build_mesh, dof
from warpcat.statics import formfind as ff
from warpcat.statics import linear as lin
from warpcat.statics import nonlinear as nl


def _chain(n, length, EA, EI, loads, fixed, steps=1, constant=0.0, q0=None, info=None):
    """Newton on a chain of n co-rotational elements along x (dofs u, y, theta per node).
    loads(q, L0) -> external load vector, applied in `steps` steps on top of `constant`;
    fixed: dof indices held at 0. `info` (a dict), if given, receives the largest free
    residual at the start and at the end, the tolerance, the number of Newton iterations and
    the Newton correction the final residual still asks for (ndof,)."""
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

    def tangent(ke):
        K = np.zeros((ndof, ndof))
        for i in range(n):
            K[np.ix_(d[i], d[i])] += ke[i]
        return K[np.ix_(free, free)]

    iterations = 0
    for k in range(1, steps + 1):
        lam = k / steps
        r, ke, tol = residual(q, lam)
        if k == 1 and info is not None:
            info["r_start"] = np.max(np.abs(r[free]))
        for _ in range(100):
            if np.max(np.abs(r[free])) < tol:
                break
            q[free] -= np.linalg.solve(tangent(ke), r[free])
            r, ke, _ = residual(q, lam)
            iterations += 1
        else:
            raise AssertionError("chain did not converge")
    if info is not None:
        last = np.zeros(ndof)
        last[free] = np.linalg.solve(tangent(ke), r[free])
        info.update(r_end=np.max(np.abs(r[free])), tol=tol, iterations=iterations, last_step=last)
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
    info = {}
    q, h = _chain(n, arc, EA, 1e-3, weight, [0, 1, 3 * n + 1], constant=pull, q0=q0, info=info)
    x_end = arc + q[3 * n]
    assert x_end == pytest.approx(span, rel=1e-4)
    sag = -q[3 * (n // 2) + 1]
    exact = (math.cosh(c * x_end / 2) - 1) / c
    assert sag == pytest.approx(exact, rel=1e-3)
    assert abs(sag - w * span**2 / (8 * H)) / exact > 0.05  # the parabola is far off
    # and Newton did work: the start (the inextensible catenary; the FE stretches by H/EA and
    # is discrete) is far out of equilibrium, and the heights moved by much more than the
    # correction the final residual still asks for. Measured: residual 5.7e3 N at the start
    # against a tolerance of 5e-3 N, 3 iterations, heights moved 0.38 mm, remaining correction
    # 8e-14 m.
    assert info["r_start"] > 1e3 * info["tol"] > 1e3 * info["r_end"]
    assert info["iterations"] >= 1
    assert np.max(np.abs(q - q0)[1::3]) > 1e3 * np.max(np.abs(info["last_step"][1::3]))


def test_adjoint_gradient_matches_central_differences(design):
    prob = ff.FormfindProblem(design, elements=4)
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


@pytest.fixture(scope="module")
def found_meshes(design, found30):
    """Form-found states of the preset at 8, 16 and 30 elements between droppers."""
    return {8: ff.formfind(design, "adjoint", elements=8), 16: ff.formfind(design, "adjoint", elements=16), 30: found30}


def _support_h(design, n):
    """Length of the element next to an interior mast (where the MW's boundary layer sits)."""
    m = build_mesh(design.catenary, n)
    j = m.mast_nodes[1]
    return m.x[j] - m.x[j - 1]


def _order(gap, h, a, b):
    return math.log(gap[a] / gap[b]) / math.log(h[a] / h[b])


def test_linear_model_converges_to_the_nonlinear_state(design, found_meshes):
    """The linear model with the form-found lengths differs from the nonlinear state only by the
    mesh (the bending boundary layer sqrt(EI/T) ~ 0.09 m at the MW supports, which neither model
    resolves at coarse meshes), so the gap goes to zero at about first order in the element
    length there. Measured (h = 0.83 / 0.42 / 0.22 m at 8 / 16 / 30 elements): CW height
    4.97 / 2.28 / 0.90 mm (orders 1.12, 1.42), dropper force 1.30 / 0.57 / 0.20 % (1.18, 1.58)."""
    h = {n: _support_h(design, n) for n in found_meshes}
    checks = {n: ff.linear_check(r) for n, r in found_meshes.items()}
    for key in ("cw_height_mm", "dropper_force_pct"):
        gap = {n: c[key] for n, c in checks.items()}
        assert _order(gap, h, 8, 16) > 0.8 and _order(gap, h, 16, 30) > 0.8, (key, gap)


@pytest.mark.parametrize("presag", [0.0, 0.055])
def test_analytic_bending_corrections_are_the_closed_form(design, presag):
    """Corrected minus plain analytic lengths, recomputed from the formulas of analytic_lengths:
    lam dtheta / 2 at each interior support, dtheta the kink of the plain MW string there (here
    from the string's own heights: a parabola y'' = w/T between a support and its nearest
    droppers), zero at the line ends and linear across each span; plus lam F / (2T) under each
    dropper pull F. The CW and the dropper forces are not touched. Measured: equal to 2e-16 m."""
    d = copy.deepcopy(design)
    d.catenary.presag = presag
    c = d.catenary
    vd = variant_data(d, make_variants(d, 90), 0)
    corr = ff.analytic_lengths(d, vd)
    plain = ff.analytic_lengths(d, vd, bending=False)
    assert np.array_equal(corr.cw, plain.cw) and np.array_equal(corr.force, plain.force)
    T, w = vd.T[1], vd.rho[1] * 9.81
    lam = math.sqrt(vd.EI[1] / T)
    L, pos, enc = c.span_length, np.asarray(c.droppers.positions), c.encumbrance
    ym = plain.mw.reshape(c.n_spans, len(pos))
    leaving = (ym[:, 0] - enc) / pos[0] - w * pos[0] / (2 * T)  # slope into span k at mast k
    arriving = (enc - ym[:, -1]) / (L - pos[-1]) + w * (L - pos[-1]) / (2 * T)  # at mast k + 1
    kink = arriving[:-1] - leaving[1:]  # the support pushes up: slope drops by R / T
    assert np.all(kink > 0)
    lift = np.concatenate([[0.0], lam * kink / 2, [0.0]])
    support = lift[:-1, None] + (lift[1:] - lift[:-1])[:, None] * pos / L
    pull = plain.force + 9.81 * (c.droppers.clamp_mass_messenger + c.droppers.mass / 2)
    expected = support.ravel() + lam * pull / (2 * T)
    k_d = c.droppers.stiffness
    assert np.allclose(corr.unstressed(k_d) - plain.unstressed(k_d), expected, rtol=0, atol=2e-15)


def test_fe_lengths_converge_to_the_corrected_analytic_lengths(design, found_meshes):
    """With the mesh the FE lengths close on the corrected analytic lengths and move away from the
    plain string lengths, towards the size C of the correction. Measured (8 / 16 / 30 elements,
    h at the supports 0.83 / 0.42 / 0.22 m): FE - corrected 2.84 / 1.75 / 0.80 mm (orders 0.70,
    1.21), FE - plain 1.51 / 2.60 / 3.55 mm, C = 4.35 mm; the first-order (Richardson) limit from
    16 and 30 is 0.32 mm from the corrected lengths (7 % of C) and 4.59 mm from the plain ones."""
    k_d = design.catenary.droppers.stiffness
    vd = variant_data(design, make_variants(design, 90), 0)
    corr = ff.analytic_lengths(design, vd).unstressed(k_d)
    plain = ff.analytic_lengths(design, vd, bending=False).unstressed(k_d)
    C = np.max(np.abs(corr - plain))
    h = {n: _support_h(design, n) for n in found_meshes}
    lengths = {n: r.lengths for n, r in found_meshes.items()}
    to_corr = {n: np.max(np.abs(v - corr)) for n, v in lengths.items()}
    to_plain = {n: np.max(np.abs(v - plain)) for n, v in lengths.items()}
    assert to_corr[8] > to_corr[16] and _order(to_corr, h, 16, 30) > 0.8
    assert to_plain[8] < to_plain[16] < to_plain[30]
    r = h[16] / h[30]
    limit = lengths[30] + (lengths[30] - lengths[16]) / (r - 1)
    # the closed form captures most of the bending effect in the mesh limit, the plain string none
    assert np.max(np.abs(limit - corr)) < 0.25 * C
    assert np.max(np.abs(limit - plain)) > 0.75 * C


def test_batched_perturbed_lengths_match_the_nonlinear_solve(design, found30):
    from warpcat.statics.batched import static_states

    rng = np.random.default_rng(5)
    lengths = found30.lengths[None] + np.concatenate([np.zeros((1, 90)), rng.uniform(-0.01, 0.01, (3, 90))])
    y1, e0, passes = static_states(design, lengths, elements=30)
    assert np.all(passes > 0)
    mesh = build_mesh(design.catenary, 30)
    vd = variant_data(design, make_variants(design, 90), 0)
    model = nl.make_model(mesh, design, vd)
    nodes = np.arange(mesh.nnode)
    y_lin, y_nl = [], []
    for v in range(len(lengths)):
        y_host, _ = lin.step1(mesh, design.catenary, vd, lengths[v])
        assert np.allclose(y1[v], y_host, rtol=0, atol=1e-10)
        q = nl.solve(model, lengths[v], found30.L0, guess=found30.state.q).q
        y_lin.append(y1[v][dof(nodes, CW)])
        y_nl.append(q[nl.ndof(nodes, CW, 1)])
    # the two models differ by the mesh (0.9 mm here; that gap converges to zero with the mesh,
    # test_linear_model_converges_to_the_nonlinear_state); it is common to all variants, so the
    # CW's response to the +-10 mm length changes must agree, up to terms second order in the
    # change. Measured: responses 6.2 / 7.1 / 6.6 mm, differences 1.1 / 0.45 / 0.42 % of them.
    for v in range(1, len(lengths)):
        lin_resp, nl_resp = y_lin[v] - y_lin[0], y_nl[v] - y_nl[0]
        assert np.max(np.abs(lin_resp - nl_resp)) < 0.05 * np.max(np.abs(nl_resp))


def test_formfind_writes_a_design_that_runs(tmp_path, capsys):
    out = tmp_path / "ff.toml"
    assert main(["formfind", "--elements", "4", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "largest target error" in text and "linear vertical model vs nonlinear" in text
    assert main(["run", "--design", str(out), "--json", "--elements", "4", "--dt", "1e-3"]) == 0


def test_non_convergence_names_the_load_step_and_residual(design, monkeypatch):
    from warpcat.errors import SolveError

    mesh = build_mesh(design.catenary, 4)
    vd = variant_data(design, make_variants(design, 90), 0)
    model = nl.make_model(mesh, design, vd)
    lengths = lin.design_lengths(mesh, design.catenary, vd)
    monkeypatch.setattr(nl, "MAX_NEWTON", 1)
    with pytest.raises(SolveError) as e:
        nl.solve(model, lengths, load_steps=2, max_cuts=0)
    msg = str(e.value)
    assert "load step 1/2" in msg and "largest residual" in msg and "tolerance" in msg


def test_batched_lengths_in_several_launches_equal_one_launch(design, monkeypatch):
    """The step-1 kernel's rows are launched a bounded number at a time (its band workspace);
    a row's state does not depend on which launch held it."""
    import warpcat.statics.batched as bs

    rng = np.random.default_rng(11)
    mesh = build_mesh(design.catenary, 8)
    from warpcat.statics.groups import make_group

    grp = make_group(mesh, design.catenary, variant_data(design, make_variants(design, 90), 0), design.span_range()[0])
    lengths = grp.lengths[None] + rng.normal(0.0, 0.005, (7, 90))
    one = bs.static_states(design, lengths, elements=8)
    monkeypatch.setattr(bs, "WORKSPACE_BYTES_CPU", 3 * 8 * mesh.ndof * (bs.HALF_BANDWIDTH + 2))
    three = bs.static_states(design, lengths, elements=8)  # three launches
    for a, b in zip(one, three):
        assert np.array_equal(a, b)
    assert np.all(one[2] > 0)
