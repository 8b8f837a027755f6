"""Code generation of planners: CasADi C, jinja2-rendered wrapper/header/CMake, manifest, compile and cache.

Modules, in the order data flows through them:

* :mod:`.generate`: the tree's stages (kinematics, leaves and gates, root) and FK -> ``<name>_tree.c/.h`` (work
  sizes, reentrancy and density checks);
* :mod:`.manifest`: the manifest dict (robot, layout, parameters, status codes, versions) and its file;
* :mod:`.render`: templates in ``templates/`` rendered with the manifest as context;
* :mod:`.compile`: the system C compiler -> ``lib<name>.so``, with a log;
* :mod:`.build`: :func:`build_planner`, the whole pipeline with the build-id cache.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

# imported when first used (fabgen._lazy): the runtime reads manifests without importing the generator
__getattr__, __dir__ = lazy_exports(__name__, globals(), {
    "BuildResult": "build", "build_planner": "build",
    "BuildError": "compile", "CompileError": "compile", "CompilerNotFound": "compile",
    "CodegenError": "generate",
    "STATUS_CODES": "manifest", "ManifestError": "manifest", "load_manifest": "manifest",
})

__all__ = ["BuildResult", "build_planner", "BuildError", "CompileError", "CompilerNotFound", "CodegenError",
           "STATUS_CODES", "ManifestError", "load_manifest"]

if TYPE_CHECKING:
    from .build import BuildResult, build_planner
    from .compile import BuildError, CompileError, CompilerNotFound
    from .generate import CodegenError
    from .manifest import STATUS_CODES, ManifestError, load_manifest
