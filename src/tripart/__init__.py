"""tripart: longest-edge and self-similar partitions of triangles and triangle meshes."""

from .adaptive import LocalRefineResult, LocalRefineStats, refine_local, refine_local_rounds
from .distributed import BlocksSummary, refine_blocks
from .hierarchy import AdaptiveMesh
from .mesh import TriMesh
from .partitions import CONFORMING, SCHEMES, Scheme, get_scheme, partition
from .global_refinement import RefineResult, refine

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
