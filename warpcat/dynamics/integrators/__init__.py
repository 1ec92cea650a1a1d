"""The time integrators of step 3 (docs/model.md §5.4), one host module each beside its kernel
folder (``kernels/<name>/``). Each class declares its name, its kernel, its default mesh and
step; every list of integrators (the design check, the command line's choices, the studies',
the optimiser's) is read from ``SCHEMES``, built from the classes below."""

from __future__ import annotations

from warpcat.dynamics.integrators.base import Integrator
from warpcat.dynamics.integrators.explicit import ExplicitIntegrator
from warpcat.dynamics.integrators.newmark import NewmarkIntegrator
from warpcat.errors import DesignError

SCHEMES: dict[str, type[Integrator]] = {cls.name: cls for cls in (NewmarkIntegrator, ExplicitIntegrator)}
"""The integrators by the name in run.integrator; the first is the default."""
NAMES: tuple[str, ...] = tuple(SCHEMES)
"""Their names, the default first."""
DEFAULT_ELEMENTS: dict[str, int] = {name: cls.default_elements for name, cls in SCHEMES.items()}
"""Default elements between droppers of each integrator (docs/convergence.md)."""


def scheme(name: str, field: str = "run.integrator") -> type[Integrator]:
    """The integrator class named `name`; a DesignError naming `field` when there is none."""
    if name not in SCHEMES:
        raise DesignError(field, name, f"must be one of {NAMES}")
    return SCHEMES[name]


def default_elements(name: str) -> int:
    """Default elements between droppers of integrator `name`."""
    return scheme(name).default_elements
