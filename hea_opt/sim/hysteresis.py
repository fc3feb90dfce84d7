"""Play (backlash) and Prandtl-Ishlinskii operators, scalar and allocation-free per step."""

from __future__ import annotations

from hea_opt.sim.config import HysteresisConfig


def play(x: float, y_prev: float, r: float) -> float:
    """One play operator of half-width ``r``: the output follows x only beyond +-r of it."""
    lo = x - r
    if y_prev < lo:
        return lo
    hi = x + r
    if y_prev > hi:
        return hi
    return y_prev


class PrandtlIshlinskii:
    """H(x) = (1 - w) x + (w / n) sum_k play_{r_k}(x), thresholds from a :class:`HysteresisConfig`.

    ``reset(x)`` relaxes every play at ``x`` (H(x) = x). With ``enabled`` false
    H is the identity.
    """

    def __init__(self, cfg: HysteresisConfig) -> None:
        self.enabled = cfg.enabled
        self._r = list(cfg.thresholds)
        self._w0 = 1.0 - cfg.weight
        self._wk = cfg.weight / cfg.n_operators
        self._y = [0.0] * len(self._r)

    def reset(self, x: float) -> None:
        self._y = [x] * len(self._r)

    def __call__(self, x: float) -> float:
        """Advance with input ``x`` and return H(x)."""
        if not self.enabled:
            return x
        ys = self._y
        total = 0.0
        for k, r in enumerate(self._r):
            y = ys[k]
            lo = x - r
            if y < lo:
                y = lo
            else:
                hi = x + r
                if y > hi:
                    y = hi
            ys[k] = y
            total += y
        return self._w0 * x + self._wk * total

    @property
    def states(self) -> tuple[float, ...]:
        return tuple(self._y)
