"""A local web viewer for run folders: ``lightsq view RUN_DIR`` (or ``lightsq-view``).

It serves one page (three.js, vendored under ``static/vendor/three``) on 127.0.0.1 that
shows the input split by primitive (``parts.glb``) and the primitives
(``primitives.glb``), the run's metrics and its files, and refines a selected primitive
with the multiscale stage into a new run folder. See :mod:`lightsq.viewer.server` for the
routes and the security rules, :mod:`lightsq.viewer.runs` for what a refine does.
"""

from lightsq.viewer.runs import RefineError, RunFolder, refine
from lightsq.viewer.server import make_server

__all__ = ["RefineError", "RunFolder", "make_server", "refine"]
