"""A generic, cached DAG of stages.

Stages (:class:`Stage`) declare typed ports (:class:`Key`); :class:`Node` places a stage
in a :class:`Pipeline` and binds its ports to artifact names; :func:`run` executes the
pipeline in topological order, serving nodes from a content-addressed :class:`Cache`
when their recipe (implementation, version, parameters, input keys) is unchanged.

This layer knows nothing about geometry; the domain stages live elsewhere.
"""

from .cache import Cache
from .codec import freeze, hash_value
from .graph import Node, Pipeline, PipelineError
from .keys import Key
from .runner import NodeRecord, RunResult, StageError, run
from .stage import Stage

__all__ = [
    "Key",
    "Stage",
    "Node",
    "Pipeline",
    "PipelineError",
    "StageError",
    "Cache",
    "run",
    "RunResult",
    "NodeRecord",
    "hash_value",
    "freeze",
]
