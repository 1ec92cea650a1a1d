"""warpcat: batched pantograph-catenary interaction simulator (Warp kernels, EN 50318).

Data flow: design spec -> mesh -> statics (steps 1, 2) -> batched Model/State on the
device -> integrate (step 3) -> EN 50318 post-processing -> table and rerun log.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("warpcat")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"

from warpcat.design.io import design_to_toml, load_design
from warpcat.design.presets import ASSUMED, preset
from warpcat.design.spec import Catenary, Damping, Design, Droppers, Pantograph, PantographStage, Run, SteadyArm, Wire
from warpcat.design.variants import PARAMETERS, make_variants
from warpcat.errors import DesignError, SolveError
from warpcat.fem.mesh import Mesh, build_mesh
from warpcat.post.en50318 import check_ranges, format_table, run_statistics

__all__ = [
    "ASSUMED",
    "PARAMETERS",
    "Catenary",
    "Damping",
    "Design",
    "DesignError",
    "Droppers",
    "Mesh",
    "Pantograph",
    "PantographStage",
    "Run",
    "SolveError",
    "SteadyArm",
    "Wire",
    "build_mesh",
    "check_ranges",
    "design_to_toml",
    "format_table",
    "load_design",
    "make_variants",
    "preset",
    "run_batch",
    "reference_run",
    "run_statistics",
]


def __getattr__(name):
    # the simulator and the reference import Warp; load them on first use
    if name == "run_batch":
        from warpcat.dynamics.batch import run_batch

        return run_batch
    if name == "reference_run":
        from warpcat.reference.scipy_newmark import reference_run

        return reference_run
    raise AttributeError(name)
