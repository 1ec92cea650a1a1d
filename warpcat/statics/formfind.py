"""Form-finding: the unstressed geometry that lands on the design targets after gravity
and tension (docs/model.md §5; the paper's eq. (1), minimised with SciPy BFGS).

Variables, in millimetres:
- the unstressed length of every dropper (they set the contact-wire heights);
- one unstressed-length change per wire and interval between adjacent target points
  (masts and droppers). A sagging wire's chord is shorter than its length, so wires cut
  to the straight stretched length would pull their nodes towards x = 0 (134 mm at the end
  of the messenger wire of the reference line) and the droppers would lean by up to 0.1 m,
  lifting the CW by up to 12 mm. One change per interval puts every target node back on
  its design x (one per span cannot: the shortening is not uniform inside a span).

Targets (eq. (1)): x and y of the CW dropper nodes (y on the pre-sag profile), x of the MW
dropper nodes and x of the mast nodes. With ``targets="paper"`` the MW dropper nodes'
heights from the analytic dropper lengths and the CW height at the registrations from the
analytic string model join them, as in the paper. Those heights are not free: once the
CW heights are fixed, the dropper forces and so the MW shape follow, so the analytic values
can only be met to the accuracy of the analytic model (0.8 mm at 30 elements, see
analytic_lengths). They are therefore reported, not fitted, by default.

Gradients: ``adjoint`` solves K_T lambda = dL/dq once per evaluation at the converged
state (exact); ``fd`` is forward differences, one nonlinear solve per variable (the paper's
approach).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so
import scipy.sparse.linalg as spla

from warpcat.design.sections import one_section_only
from warpcat.design.spec import GRAVITY, Design
from warpcat.design.variants import VariantData, make_variants, variant_data
from warpcat.errors import DesignError, SolveError
from warpcat.fem import laws
from warpcat.fem.mesh import CW, MW, Mesh, build_mesh, dof
from warpcat.statics import linear as lin
from warpcat.statics import nonlinear as nl
from warpcat.statics import section_parts
from warpcat.statics.own_droppers import with_own_droppers

FD_STEP_MM = 1e-4
"""Forward-difference step of the fd gradient [mm]."""


@dataclass
class Analytic:
    """Analytic dropper lengths (string model, constant horizontal tension; docs/model.md §5)."""

    x: np.ndarray
    """Dropper positions along the line [m]."""
    cw: np.ndarray
    """Target CW heights at the droppers [m]."""
    force: np.ndarray
    """Dropper forces [N]."""
    mw: np.ndarray
    """MW heights at the droppers [m]."""
    cw_mast: np.ndarray
    """CW height at each interior mast (registration) [m]."""

    @property
    def geometric(self) -> np.ndarray:
        """Dropper lengths y_mw - y_cw [m]."""
        return self.mw - self.cw

    def unstressed(self, k_d) -> np.ndarray:
        """Unstressed dropper lengths: geometric minus the elongation F / k_d [m] (k_d [N/m]:
        one, or each dropper's)."""
        return self.geometric - self.force / k_d


def analytic_lengths(design: Design, vd: VariantData, bending: bool = True, lift: np.ndarray | None = None) -> Analytic:
    """CW as a string on the dropper points (heights on the pre-sag targets), pinned at the
    line ends and free at the registrations (steady arm: half its weight); the MW as a
    string pinned at the masts under its weight and the dropper forces. `lift`: each mast's
    lift [m] on a section of a line (its CW targets, its ends and its MW supports that much
    higher, linear between masts; warpcat.design.sections); None: 0.

    With `bending`, two closed-form corrections for the messenger's bending stiffness (a
    tensioned beam, EI w_xxxx - T w_xx = q, has boundary layers of length lam = sqrt(EI/T)):
    - at each interior support the beam rounds the string's kink dtheta = R/T (R: the support
      reaction), which lifts the far field by lam dtheta / 2; the lift varies linearly
      across each span (zero at the line ends, where the wire ends and there is no kink);
    - under each dropper pull F the beam node sits lam F / (2T) above the string's corner.
    Without them (bending=False) this is the plain string method of docs/model.md §5."""
    c = design.catenary
    lay = c.layout()
    ns = lay.n_spans
    xs = lay.dropper_x
    lift = np.zeros(ns + 1) if lift is None else np.asarray(lift, float)
    yc = lay.presag_targets() + np.interp(xs, lay.masts, lift)
    first = np.concatenate([[0], np.cumsum([len(p) for p in lay.positions])])
    Tc, Tm = vd.T
    wc, wm = vd.rho[0] * GRAVITY, vd.rho[1] * GRAVITY
    d = c.droppers
    half = d.masses(len(xs)) / 2  # each dropper's mass, half on each clamp
    P = laws.steady_arm_weight(vd.m_sa)  # steady arm weight on the CW
    # CW points: line end, droppers, line end; segments between them
    px = np.concatenate([[0.0], xs, [c.length]])
    py = np.concatenate([[lift[0]], yc, [lift[-1]]])
    F = np.zeros(len(xs))
    cw_mast = np.zeros(ns - 1)
    for j in range(len(px) - 1):
        a, b = px[j], px[j + 1]
        ell = b - a
        chord = (py[j + 1] - py[j]) / ell
        # upward support each end must give: half the weight, less the pull of the tension
        # along the chord towards the other (higher) end
        left = wc * ell / 2 - Tc * chord
        right = wc * ell / 2 + Tc * chord
        masts = [k for k in range(1, ns) if a < lay.masts[k] < b]
        for k in masts:
            xm = lay.masts[k]
            left += P * (b - xm) / ell
            right += P * (xm - a) / ell
            aa, bb = xm - a, b - xm
            cw_mast[k - 1] = py[j] + chord * aa - (wc * aa * bb / (2 * Tc) + P * aa * bb / (ell * Tc))
        if j >= 1:
            F[j - 1] += left
        if j + 1 <= len(xs):
            F[j] += right
    F += GRAVITY * (d.clamp_mass_contact + half)
    # MW: simply supported string per span under its weight and the dropper pulls
    ym = np.zeros(len(xs))
    reaction = np.zeros(ns + 1)  # support reactions of the string spans
    for k in range(ns):
        L, pos, j0 = lay.lengths[k], lay.positions[k], first[k]
        f_k = F[j0 : first[k + 1]] + GRAVITY * (d.clamp_mass_messenger + half[j0 : first[k + 1]])
        chord = (lift[k + 1] - lift[k]) / L  # the supports' own slope: the tension pulls along it
        reaction[k] += wm * L / 2 + np.sum(f_k * (L - pos) / L) - Tm * chord
        reaction[k + 1] += wm * L / 2 + np.sum(f_k * pos / L) + Tm * chord
        for i, xi in enumerate(pos):
            # bending moment of a simply supported span at xi
            m_w = wm * xi * (L - xi) / 2
            m_p = sum(fj * (xj * (L - xi) / L if xj <= xi else xi * (L - xj) / L) for fj, xj in zip(f_k, pos))
            ym[j0 + i] = c.encumbrance + lift[k] + chord * xi - (m_w + m_p) / Tm
    if bending:
        lam = np.sqrt(vd.EI[1] / Tm)
        lift = lam * reaction / (2 * Tm)
        lift[[0, -1]] = 0.0
        for k in range(ns):
            pos = lay.positions[k]
            ym[first[k] : first[k + 1]] += lift[k] + (lift[k + 1] - lift[k]) * pos / lay.lengths[k]
        ym += lam * (F + GRAVITY * (d.clamp_mass_messenger + half)) / (2 * Tm)
    return Analytic(x=xs, cw=yc, force=F, mw=ym, cw_mast=cw_mast)


@dataclass
class FormFindResult:
    lengths: np.ndarray
    """Unstressed dropper lengths [m], one per dropper of the line."""
    L0: tuple[np.ndarray, np.ndarray]
    """Unstressed element lengths of (CW, MW) [m]."""
    state: nl.NonlinearState
    model: nl.NonlinearModel
    """The model the state belongs to (mesh, variant data)."""
    analytic: Analytic
    gradient: str
    iterations: int
    nfev: int
    njev: int
    wall_s: float
    max_error_mm: float
    """Largest error over the fitted targets [mm]."""
    errors_mm: dict = field(default_factory=dict)
    """Largest error per target group [mm] (fitted and reported)."""
    message: str = ""


class FormfindProblem:
    """Objective, adjoint and finite-difference gradients for one design."""

    def __init__(
        self, design: Design, elements: int = 8, targets: str = "design", bending: bool = True, mesh: Mesh | None = None
    ):
        """`mesh`: a section's chain with its masts' lifts (warpcat.statics.section_parts), whose
        droppers `design` already has their own; None: the design's mesh of `elements`."""
        design = with_own_droppers(design) if mesh is None else design
        self.design = design
        self.mesh: Mesh = build_mesh(design.catenary, elements) if mesh is None else mesh
        var = make_variants(design, len(self.mesh.dropper_nodes))
        self.vd = variant_data(design, var, 0)
        self.model = nl.make_model(self.mesh, design, self.vd)
        self.model.bilateral = True
        self.analytic = analytic_lengths(design, self.vd, bending, self.mesh.mast_lift)
        self.base_L0 = nl.straight_lengths(self.model)
        m = self.mesh
        points = np.sort(np.concatenate([m.x[m.mast_nodes], m.x[m.dropper_nodes]]))
        mid = 0.5 * (m.x[:-1] + m.x[1:])
        self.elem_int = np.searchsorted(points, mid) - 1
        self.int_len = np.diff(points)
        self.nint = len(self.int_len)
        self.nd = len(m.dropper_nodes)
        self.nvar = self.nd + 2 * self.nint
        # fitted targets: (dof, value [m])
        dn, mast = m.dropper_nodes, m.mast_nodes
        groups = {
            "CW dropper y": (nl.ndof(dn, CW, 1), self.analytic.cw),
            "CW dropper x": (nl.ndof(dn, CW, 0), np.zeros(self.nd)),
            "MW dropper x": (nl.ndof(dn, MW, 0), np.zeros(self.nd)),
            "mast x": (
                np.concatenate([nl.ndof(mast[1:], CW, 0), nl.ndof(mast[1:], MW, 0)]),
                np.zeros(2 * (len(mast) - 1)),
            ),
        }
        extra = {
            "MW dropper y (analytic)": (nl.ndof(dn, MW, 1), self.analytic.mw),
            "CW registration y (analytic)": (nl.ndof(mast[1:-1], CW, 1), self.analytic.cw_mast),
        }
        if targets == "paper":
            groups.update(extra)
            extra = {}
        self.groups, self.reported = groups, extra
        self.t_dof = np.concatenate([g[0] for g in groups.values()])
        self.t_val = np.concatenate([g[1] for g in groups.values()])
        self.q = None  # warm start
        self.nsolve = 0

    def unpack(self, p_mm: np.ndarray):
        lengths = p_mm[: self.nd] / 1000.0
        z = p_mm[self.nd :].reshape(2, -1) / 1000.0  # length change per wire and interval [m]
        L0 = tuple(self.base_L0[w] * (1.0 + (z[w] / self.int_len)[self.elem_int]) for w in (CW, MW))
        return lengths, L0

    def x0(self) -> np.ndarray:
        return np.concatenate([1000.0 * self.analytic.unstressed(self.vd.k_d), np.zeros(2 * self.nint)])

    def solve(self, p_mm: np.ndarray) -> nl.NonlinearState:
        lengths, L0 = self.unpack(p_mm)
        self.nsolve += 1
        try:
            st = (
                nl.solve(self.model, lengths, L0, guess=self.q)
                if self.q is not None
                else nl.solve(self.model, lengths, L0)
            )
        except SolveError:
            st = nl.solve(self.model, lengths, L0)  # the warm start failed: cold, with load steps
        self.q = st.q
        return st

    def objective(self, p_mm: np.ndarray) -> float:
        st = self.solve(p_mm)
        r = 1000.0 * (st.q[self.t_dof] - self.t_val)
        return 0.5 * float(r @ r)

    def adjoint(self, p_mm: np.ndarray) -> tuple[float, np.ndarray]:
        st = self.solve(p_mm)
        lengths, L0 = self.unpack(p_mm)
        q = st.q
        r = 1000.0 * (q[self.t_dof] - self.t_val)
        dLdq = np.zeros(self.model.n)
        np.add.at(dLdq, self.t_dof, 1000.0 * r)  # mm^2 per m
        fixed, _ = self.model.fixed()
        free = np.setdiff1d(np.arange(self.model.n), fixed)
        lam = np.zeros(self.model.n)
        lam[free] = spla.spsolve(st.K[free][:, free].tocsc(), dLdq[free])
        g = np.zeros(self.nvar)
        # droppers: dR/dl0 = -k_d [-e, e] on active bars
        dd = self.model.dropper_dofs()
        qe = q[dd]
        dvec = qe[:, 2:] - qe[:, :2]
        ll = np.hypot(dvec[:, 0], dvec[:, 1])
        e = dvec / ll[:, None]
        active = np.ones(len(ll), bool) if self.model.bilateral else laws.dropper_is_taut(ll - lengths)
        lam_e = lam[dd]
        g[: self.nd] = np.where(active, self.vd.k_d * np.sum(e * (lam_e[:, 2:] - lam_e[:, :2]), axis=1), 0.0)
        # element lengths: dL0_e/dz = base_L0 / interval length
        ni = self.nint
        for w in (CW, MW):
            bd = self.model.beam_dofs(w)
            dfe = nl.corot_beam_dL0(q[bd], self.mesh.h, L0[w], self.model.EA[w], self.vd.EI[w])
            dfe[:, [1, 4]] -= self.model.weight_dL0(w)  # R = f_int - f_ext, f_ext grows with L0
            contrib = -np.sum(lam[bd] * dfe, axis=1) * self.base_L0[w] / self.int_len[self.elem_int]
            g[self.nd + w * ni : self.nd + (w + 1) * ni] = np.bincount(self.elem_int, contrib, minlength=ni)
        g /= 1000.0  # per mm of variable
        return 0.5 * float(r @ r), g

    def fd(self, p_mm: np.ndarray) -> tuple[float, np.ndarray]:
        f0 = self.objective(p_mm)
        q0 = self.q
        g = np.zeros(self.nvar)
        for j in range(self.nvar):
            pj = p_mm.copy()
            pj[j] += FD_STEP_MM
            self.q = q0
            g[j] = (self.objective(pj) - f0) / FD_STEP_MM
        self.q = q0
        return f0, g

    def errors(self, q: np.ndarray) -> dict:
        out = {}
        for name, (d, v) in {**self.groups, **self.reported}.items():
            out[name] = 1000.0 * float(np.max(np.abs(q[d] - v))) if len(d) else 0.0
        return out


def formfind(
    design: Design,
    gradient: str = "adjoint",
    elements: int = 8,
    targets: str = "design",
    gtol: float = 1e-7,
    maxiter: int = 2000,
    bending: bool = True,
) -> FormFindResult:
    """Minimise eq. (1) with BFGS; returns the lengths, the state and the convergence summary.
    `bending` selects the analytic method's beam corrections (see analytic_lengths). A line of
    one section (formfind_sections takes one of several)."""
    one_section_only(design.catenary.sections, "formfind (formfind_sections takes each section)")
    _rigid_messenger(design)
    return _minimise(FormfindProblem(design, elements, targets, bending), gradient, gtol, maxiter)


def formfind_sections(
    design: Design,
    gradient: str = "adjoint",
    elements: int = 8,
    targets: str = "design",
    gtol: float = 1e-7,
    maxiter: int = 2000,
    bending: bool = True,
) -> list[FormFindResult]:
    """formfind on each tension section of the line, first first (one for a line of one): each
    section stands alone in the statics, with its own wires and its masts' lifts
    (warpcat.statics.section_parts); the line's unstressed dropper lengths are their lengths
    one after the other."""
    if design.catenary.sections is None:
        return [formfind(design, gradient, elements, targets, gtol, maxiter, bending)]
    _rigid_messenger(design)
    own = with_own_droppers(design)
    mesh = build_mesh(own.catenary, elements)
    return [
        _minimise(FormfindProblem(p.design, elements, targets, bending, mesh=p.mesh), gradient, gtol, maxiter)
        for p in section_parts.parts(own, mesh)
    ]


def _rigid_messenger(design: Design) -> None:
    if design.catenary.messenger_support is not None:
        raise DesignError(
            "catenary.messenger_support",
            design.catenary.messenger_support,
            "form-finding holds the messenger at the masts; leave the supports rigid (remove the key) to form-find",
        )


def _minimise(prob: FormfindProblem, gradient: str, gtol: float, maxiter: int) -> FormFindResult:
    t0 = time.perf_counter()
    fun = prob.adjoint if gradient == "adjoint" else prob.fd
    res = so.minimize(fun, prob.x0(), jac=True, method="BFGS", options={"gtol": gtol, "maxiter": maxiter})
    wall = time.perf_counter() - t0
    lengths, L0 = prob.unpack(res.x)
    prob.solve(res.x)
    prob.model.bilateral = False  # the final state with tension-only droppers
    st = prob.solve(res.x)
    slack = nl.dropper_forces(prob.model, st.q, lengths) <= 0.0
    if slack.any():
        raise DesignError(
            "catenary.droppers",
            f"dropper {int(np.argmax(slack))} slack",
            "the targets need a dropper in compression; change the pre-sag or tensions",
        )
    errs = prob.errors(st.q)
    fitted = max(v for k, v in errs.items() if k in prob.groups)
    return FormFindResult(
        lengths=lengths,
        L0=L0,
        state=st,
        model=prob.model,
        analytic=prob.analytic,
        gradient=gradient,
        iterations=int(res.nit),
        nfev=int(res.nfev),
        njev=int(res.njev),
        wall_s=wall,
        max_error_mm=fitted,
        errors_mm=errs,
        message=str(res.message),
    )


def linear_check(result: FormFindResult) -> dict:
    """The linearised vertical model with the form-found lengths against the nonlinear state, on
    the mesh and variant the form-finding used (a section's with its lifts): largest CW height
    difference over all nodes [mm] and largest dropper-force difference [%]."""
    model = result.model
    mesh, design, vd = model.mesh, model.design, model.vd
    y1, e0 = lin.step1(mesh, design.catenary, vd, result.lengths)
    q = result.state.q
    ycw_nl = q[nl.ndof(np.arange(mesh.nnode), CW, 1)]
    dh = 1000.0 * float(np.max(np.abs(ycw_nl - y1[dof(np.arange(mesh.nnode), CW)])))
    f_lin = laws.dropper_tension(vd.k_d, e0)
    f_nl = nl.dropper_forces(model, q, result.lengths)
    df = 100.0 * float(np.max(np.abs(f_lin - f_nl)) / np.min(f_nl)) if np.all(f_nl > 0) else float("inf")
    return {"cw_height_mm": dh, "dropper_force_pct": df}
