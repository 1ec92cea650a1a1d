"""The float64 references of the integrators, one a scheme, by its name in run.integrator: the
same model as the kernels, one variant at a time, plain on purpose (tests and the bench compare
the kernels with them)."""

from warpcat.reference.numpy_explicit import reference_explicit_run
from warpcat.reference.scipy_newmark import reference_run

REFERENCES = {"newmark": reference_run, "explicit": reference_explicit_run}
"""The reference of each integrator (warpcat.dynamics.integrators.SCHEMES)."""
