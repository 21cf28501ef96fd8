"""tripart: longest-edge and self-similar partitions of triangles and triangle meshes.

The main functions and classes are imported here; the submodules users reach for
(``tripart.io``, ``tripart.quality``, ``tripart.shapes``, ``tripart.plot``, ...) are
imported on first use, so ``import tripart`` stays light.

The package has one subpackage per layer: :mod:`tripart.core` (the mesh),
:mod:`tripart.partitions` (tables, kernel, registry), :mod:`tripart.refinement`
(uniform, local, adaptive, blocks), :mod:`tripart.io` (files),
:mod:`tripart.analysis` (quality and shapes), :mod:`tripart.geometry` (the true
curves and surfaces new boundary points go to), :mod:`tripart.study` and
:mod:`tripart.paper` (the study and the paper report) and :mod:`tripart.cli`.

Examples
--------
>>> import tripart
>>> mesh = tripart.examples.example("pentagon")
>>> fine = tripart.refine(mesh, "7t-le", levels=2)
>>> fine.mesh.triangles.shape, fine.parent.shape
((588, 3), (588,))
>>> s = tripart.quality.summary(fine.mesh)
>>> s.triangles, round(s.min_angle, 2), round(s.mean_eta, 2)
(588, 5.93, 0.45)
>>> print(tripart.refine_local(mesh, [0]).stats)
marked 1, closure 4 (3 rounds), new points 12, triangles 12 -> 32
"""

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for type checkers; at run time each name is imported on first use
    from .analysis.quality import Summary
    from .core.mesh import TriMesh
    from .core.tetmesh import TetMesh
    from .partitions import CONFORMING, SCHEMES, Scheme, get_scheme, partition
    from .refinement.adaptive.hierarchy import AdaptiveMesh
    from .refinement.adaptive.stats import StepStats
    from .refinement.blocks.distributed import BlocksSummary, refine_blocks
    from .refinement.local import (
        LocalRefineResult, LocalRefineStats, refine_local, refine_local_rounds,
    )  # fmt: skip
    from .refinement.uniform import RefineResult, refine

#: the names of :data:`__all__`, by the module that defines them: imported on first use,
#: so that ``import tripart`` (and the command line, which installs its signal handlers
#: first thing) costs next to nothing
NAMES = {
    "AdaptiveMesh": "refinement.adaptive.hierarchy", "BlocksSummary": "refinement.blocks.distributed",
    "CONFORMING": "partitions", "LocalRefineResult": "refinement.local",
    "LocalRefineStats": "refinement.local", "RefineResult": "refinement.uniform",
    "SCHEMES": "partitions", "Scheme": "partitions", "StepStats": "refinement.adaptive.stats",
    "Summary": "analysis.quality", "TetMesh": "core.tetmesh", "TriMesh": "core.mesh",
    "get_scheme": "partitions", "partition": "partitions", "refine": "refinement.uniform",
    "refine_blocks": "refinement.blocks.distributed", "refine_local": "refinement.local",
    "refine_local_rounds": "refinement.local",
}  # fmt: skip

#: submodules available as attributes of the package, imported on first access
SUBMODULES = {
    "analysis": "analysis", "cli": "cli", "core": "core", "examples": "examples",
    "geometry": "geometry", "io": "io",
    "paper": "paper", "partitions": "partitions", "plot": "analysis.plot",
    "quality": "analysis.quality", "refinement": "refinement", "shapes": "analysis.shapes",
    "study": "study",
}  # fmt: skip

__all__ = [
    "AdaptiveMesh",
    "CONFORMING",
    "BlocksSummary",
    "SCHEMES",
    "LocalRefineResult",
    "LocalRefineStats",
    "RefineResult",
    "Scheme",
    "StepStats",
    "Summary",
    "TetMesh",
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
    """The :data:`NAMES` and :data:`SUBMODULES`, imported on first access."""
    if name in NAMES:
        value = getattr(importlib.import_module(f".{NAMES[name]}", __name__), name)
        globals()[name] = value  # once imported, an ordinary attribute
        return value
    if name in SUBMODULES:
        return importlib.import_module(f".{SUBMODULES[name]}", __name__)
    raise AttributeError(f"module 'tripart' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(SUBMODULES) | set(NAMES))
