"""The joint model: parameters, closed-form equilibrium, CasADi solver, envelope."""

from hea_opt.model.params import (
    DEFAULT_PRESET,
    PRESETS,
    JointParams,
    get_preset,
    load_params,
    resolve_params,
)

__all__ = [
    "DEFAULT_PRESET",
    "PRESETS",
    "JointParams",
    "get_preset",
    "load_params",
    "resolve_params",
]
