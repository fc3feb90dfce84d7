"""Choose a driver by URL: ``sim`` or ``udp://HOST:PORT``."""

from __future__ import annotations

from typing import Any

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.rig.clock import Clock
from hea_opt.rig.driver import Driver
from hea_opt.rig.safety import SafetyConfig


def make_driver(
    url: str,
    params: JointParams,
    *,
    safety: SafetyConfig | None = None,
    clock: Clock | None = None,
    plant_config: Any = None,
    seed: int = 0,
) -> Driver:
    """The driver named by ``url``.

    Parameters
    ----------
    url
        ``sim`` (the simulated joint on simulated time) or ``udp://HOST:PORT``.
    params
        For ``sim``: the plant's parameters; for UDP: only the default pressure bounds.
    safety
        Default: :meth:`SafetyConfig.from_params`.
    clock
        Default: FakeClock for ``sim``, MonotonicClock for UDP.
    plant_config, seed
        ``sim`` only.
    """
    if url == "sim":
        from hea_opt.rig.sim_driver import SimDriver

        return SimDriver(params, plant_config=plant_config, seed=seed, clock=clock, safety=safety)
    if url.startswith("udp://"):
        from hea_opt.rig.udp_driver import UdpDriver, parse_udp_url

        host, port = parse_udp_url(url)
        return UdpDriver(host, port, params, safety=safety, clock=clock)
    raise InvalidInputError("driver", f"expected sim or udp://HOST:PORT, got {url!r}")
