"""Controllers by name, as ``hea-opt run --controller NAME`` chooses them."""

from __future__ import annotations

import importlib
from typing import Any

from hea_opt.control.base import Controller, FeedforwardController
from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams

#: name -> (module, class). Each class takes (params, *, rate_hz, horizon, **options).
_MPC = {
    "ltv": ("hea_opt.control.ltv", "LtvMpc"),
    "nmpc": ("hea_opt.control.nmpc", "Nmpc"),
}
#: "mpc" is the recommended MPC for the rig.
_ALIASES = {"mpc": "ltv"}

CONTROLLERS = ("feedforward", "mpc", "ltv", "nmpc")


def make_controller(
    name: str, params: JointParams, *, rate_hz: float, horizon: int, **options: Any
) -> Controller:
    """Build the controller called ``name`` for the model ``params``.

    Parameters
    ----------
    name
        One of :data:`CONTROLLERS`.
    params
        The controller's model of the joint (may differ from the plant's).
    rate_hz
        Control rate [Hz].
    horizon
        Prediction horizon N [steps] (ignored by feedforward).
    """
    if name == "feedforward":
        return FeedforwardController(params)
    key = _ALIASES.get(name, name)
    if key not in _MPC:
        raise InvalidInputError(
            "controller", f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)})"
        )
    module_name, cls_name = _MPC[key]
    cls = getattr(importlib.import_module(module_name), cls_name)
    controller: Controller = cls(params, rate_hz=rate_hz, horizon=horizon, **options)
    return controller
