"""Solve statuses, one enum for every backend."""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum

from hea_opt.errors import SolverError


class Status(StrEnum):
    """Outcome of a solve. Only ``OPTIMAL`` may ever become a command or a plan."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    NUMERICAL_ERROR = "numerical_error"
    NON_FINITE = "non_finite"
    FALLBACK = "fallback"

    @property
    def ok(self) -> bool:
        return self is Status.OPTIMAL


def status_from_backend(name: str, mapping: Mapping[str, Status]) -> Status:
    """Map a backend's status name to :class:`Status`; unknown names are a solver error."""
    try:
        return mapping[name]
    except KeyError as exc:
        raise SolverError(f"unknown solver status {name!r}") from exc
