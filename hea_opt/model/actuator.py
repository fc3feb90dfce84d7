"""Actuator models: the free elongation of each HEA as a function of its pressure.

The equilibrium solver (:mod:`hea_opt.model.casadi_model`) only asks an
actuator model for ``xP_i(P_i)`` as a CasADi expression, so a fitted
nonlinear model can replace the paper's linear one without touching the
solver. Models must be smooth and strictly increasing in pressure on the
pressure range (the envelope relies on it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.validation import finite_scalar


class ActuatorModel(Protocol):
    """Free elongation of actuator ``i`` (1 or 2) at pressure ``p`` [Pa] -> [m]."""

    def elongation(self, i: int, p: ca.SX) -> ca.SX: ...


@dataclass(frozen=True)
class LinearActuator:
    """The paper's model: ``xP_i = a A_i P_i`` (eqs (5)-(6) read backwards)."""

    c1: float
    c2: float

    @classmethod
    def from_params(cls, params: JointParams) -> LinearActuator:
        return cls(params.c1, params.c2)

    def elongation(self, i: int, p: ca.SX) -> ca.SX:
        return (self.c1 if i == 1 else self.c2) * p


@dataclass(frozen=True)
class PolynomialActuator:
    """A fitted model ``xP_i = sum_j coef_i[j] P^(j+1)`` (no constant term: xP(0) = 0).

    Coefficients in SI units ([m/Pa], [m/Pa^2], ...). Must be increasing on
    the pressure range; :meth:`check_monotone` verifies that on a grid.
    """

    coef1: tuple[float, ...]
    coef2: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("coef1", "coef2"):
            try:
                values = tuple(getattr(self, name))
            except TypeError:
                raise InvalidInputError(name, "expected a sequence of numbers") from None
            if len(values) == 0:
                raise InvalidInputError(name, "needs at least one coefficient")
            object.__setattr__(
                self, name, tuple(finite_scalar(f"{name}[{j}]", v) for j, v in enumerate(values))
            )

    def elongation(self, i: int, p: ca.SX) -> ca.SX:
        coef = self.coef1 if i == 1 else self.coef2
        out = 0.0 * p
        for j, c in enumerate(coef):
            out = out + c * p ** (j + 1)
        return out

    def check_monotone(self, p_max: float, n: int = 301) -> None:
        """Refuse a model whose elongation is not increasing on [0, p_max] [Pa]."""
        for i, coef in ((1, self.coef1), (2, self.coef2)):
            for k in range(n):
                p = p_max * k / (n - 1)
                d = sum((j + 1) * c * p**j for j, c in enumerate(coef))
                if d <= 0.0:
                    raise InvalidInputError(
                        f"coef{i}", f"elongation not increasing at {p / 1e3:.1f} kPa"
                    )
