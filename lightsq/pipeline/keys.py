"""Typed artifact names.

A :class:`Key` names one kind of artifact (``"sdf"``, ``"mesh"``...) together with the
Python type its values must have. Stages declare the keys they read and write; the key's
name is the stage's *port* name, which is also the keyword the stage is called with.
"""

from __future__ import annotations

import keyword
from dataclasses import dataclass


@dataclass(frozen=True)
class Key:
    """A typed artifact name: ``Key("sdf", np.ndarray, "signed distances on the grid")``.

    ``type`` is a class or a tuple of classes, as accepted by :func:`isinstance`.
    ``name`` must be a Python identifier (it is passed as a keyword argument).
    """

    name: str
    type: type | tuple[type, ...]
    doc: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier() or keyword.iskeyword(self.name):
            raise ValueError(f"Key name must be a Python identifier, got {self.name!r}")
        types = self.type if isinstance(self.type, tuple) else (self.type,)
        if not types or not all(isinstance(t, type) for t in types):
            raise TypeError(f"Key {self.name!r}: type must be a class or a tuple of classes, got {self.type!r}")
        if not isinstance(self.doc, str):
            raise TypeError(f"Key {self.name!r}: doc must be a str")

    def accepts(self, value: object) -> bool:
        """Whether ``value`` has this key's type."""
        return isinstance(value, self.type)

    def type_name(self) -> str:
        """The expected type(s), readable: ``"ndarray"`` or ``"int | float"``."""
        types = self.type if isinstance(self.type, tuple) else (self.type,)
        return " | ".join(t.__name__ for t in types)
