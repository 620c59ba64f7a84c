"""A local web viewer for run folders: ``lightsq view RUN_DIR`` (or ``lightsq-view``).

It serves one page (three.js, vendored under ``static/vendor/three``) on 127.0.0.1 that
shows the input split by primitive (``parts.glb``) and the primitives
(``primitives.glb``), the run's metrics and its files; it refines a selected primitive
with the multiscale stage, or saves edited primitives, into a new run folder. See
:mod:`lightsq.viewer.server` for the routes and the security rules,
:mod:`lightsq.viewer.runs` for what a refine does, :mod:`lightsq.viewer.edit` for an edit.
"""

from lightsq.viewer.derived import RunError
from lightsq.viewer.edit import EditError, edit
from lightsq.viewer.runs import RefineError, RunFolder, refine
from lightsq.viewer.server import make_server

__all__ = ["EditError", "RefineError", "RunError", "RunFolder", "edit", "make_server", "refine"]
