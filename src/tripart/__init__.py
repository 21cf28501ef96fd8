"""tripart: longest-edge and self-similar partitions of triangles and triangle meshes.

The main functions and classes are imported here; the submodules users reach for
(``tripart.io``, ``tripart.quality``, ``tripart.shapes``, ``tripart.plot``, ...) are
imported on first use, so ``import tripart`` stays light.
"""

import importlib

from .adaptive import LocalRefineResult, LocalRefineStats, refine_local, refine_local_rounds
from .distributed import BlocksSummary, refine_blocks
from .hierarchy import AdaptiveMesh
from .mesh import TriMesh
from .partitions import CONFORMING, SCHEMES, Scheme, get_scheme, partition
from .global_refinement import RefineResult, refine

#: submodules available as attributes of the package, imported on first access
SUBMODULES = (
    "adaptive", "examples", "geometry", "io", "mesh", "partitions", "plot", "quality",
    "report", "shapes", "study", "study_report",
)  # fmt: skip

__all__ = [
    "AdaptiveMesh",
    "CONFORMING",
    "BlocksSummary",
    "SCHEMES",
    "LocalRefineResult",
    "LocalRefineStats",
    "RefineResult",
    "Scheme",
    "TriMesh",
    "get_scheme",
    "partition",
    "refine",
    "refine_blocks",
    "refine_local",
    "refine_local_rounds",
]
__version__ = "0.1.0"


def __getattr__(name: str):
    """``tripart.io`` and the other :data:`SUBMODULES`, imported on first access."""
    if name in SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'tripart' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(SUBMODULES))
