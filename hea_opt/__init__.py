"""hea_opt: plan and control a pneumatic antagonistic joint driven by two HEAs."""

import logging

from hea_opt.errors import (
    HeaOptError,
    InvalidInputError,
    PlanningError,
    RigFault,
    RigTimeout,
    SolverError,
)
from hea_opt.status import Status

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "HeaOptError",
    "InvalidInputError",
    "PlanningError",
    "RigFault",
    "RigTimeout",
    "SolverError",
    "Status",
    "__version__",
]
