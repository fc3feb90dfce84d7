"""The exception hierarchy of hea_opt.

Every error the package raises on purpose derives from :class:`HeaOptError`.
Bad input raises :class:`InvalidInputError`, a ``ValueError`` that carries the
name of the offending field (and index, where there is one), and is raised
before any solver runs or any command reaches a rig.
"""

from __future__ import annotations

from typing import Any


class HeaOptError(Exception):
    """Base class of every error raised by hea_opt on purpose."""


class InvalidInputError(HeaOptError, ValueError):
    """Bad input: non-finite, wrongly shaped, out of range or unknown.

    Parameters
    ----------
    field
        Name of the offending field, e.g. ``"angle_deg"`` or ``"params.k1"``.
    message
        What is wrong with it.
    index
        Position of the bad element inside an array field, if any.
    """

    def __init__(self, field: str, message: str, index: Any = None) -> None:
        self.field = field
        self.index = index
        self.detail = message
        where = field if index is None else f"{field}[{index}]"
        super().__init__(f"{where}: {message}")


class SolverError(HeaOptError):
    """A numerical backend failed in a way that is not a modelled status."""


class PlanningError(HeaOptError):
    """A plan could not be produced; ``result`` holds what is known."""

    def __init__(self, message: str, result: Any = None) -> None:
        self.result = result
        super().__init__(message)


class RigFault(HeaOptError):
    """The rig (or its emulator) is in a fault; ``states`` holds the last states seen."""

    def __init__(self, message: str, states: Any = None, code: int | None = None) -> None:
        self.states = states
        self.code = code
        super().__init__(message)


class RigTimeout(RigFault):
    """No valid state arrived from the rig within the host timeout."""
