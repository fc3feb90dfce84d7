"""Force laws: free elongations (xP1, xP2) -> equilibrium angle th*, stiffness K*, tensions.

The plant's spring torque is the joint-level law of MODEL.md,
``tau_spring = -K*(P) (theta - th*(P))``, with th*, K* read forward from the
equilibrium model (eq (2) for th*, eqs (3)-(4) for K*: the paper's *secant*
stiffness). A force law supplies that map; :class:`PaperForceLaw` is the paper's
linear springs, :class:`PolynomialForceLaw` a fitted actuator force curve.

Generalisation used by both: at the equilibrium the wire tensions are
T_i = F_i(s_i - xP_i) (s1 = x01 + r th, s2 = x02 - r th) with T1 = T2 (no load), and
eq (3) is K_i = T_i / s_i, so K* = r^2 (T1/s1 + T2/s2). For F_i linear this is
exactly eqs (2)-(4).
"""

from __future__ import annotations

from typing import Protocol

from hea_opt.model.params import JointParams


class ForceLaw(Protocol):
    """What the plant needs from an actuator model (scalar floats, SI)."""

    def equilibrium(self, xp1: float, xp2: float) -> tuple[float, float]:
        """(th* [rad], K* [N m/rad]) for free elongations xP1, xP2 [m], no load."""
        ...

    def tension(self, theta: float, xp1: float, xp2: float) -> float:
        """Common wire tension at the no-load equilibrium [N] (>= 0; 0 when slack)."""
        ...

    def actuator_force(self, i: int, stretch: float) -> float:
        """Force of actuator ``i`` (1 or 2) at ``stretch`` beyond its free length [m] -> [N]."""
        ...


class PaperForceLaw:
    """The paper's linear springs T_i = k_i (s_i - xP_i): eqs (2), (3), (4) in closed form.

    Same maths as :func:`hea_opt.model.equilibrium.forward`, in plain floats for speed.
    """

    def __init__(self, params: JointParams) -> None:
        self.params = params
        self._k1, self._k2 = params.k1, params.k2
        self._r = params.r
        self._x01, self._x02 = params.x01, params.x02
        self._den = (params.k1 + params.k2) * params.r
        self._r2 = params.r**2

    def equilibrium(self, xp1: float, xp2: float) -> tuple[float, float]:
        th = (self._k1 * xp1 - self._k2 * xp2) / self._den
        s1 = self._x01 + self._r * th
        s2 = self._x02 - self._r * th
        k = (self._k1 - self._k1 * xp1 / s1 + self._k2 - self._k2 * xp2 / s2) * self._r2
        return th, k

    def tension(self, theta: float, xp1: float, xp2: float) -> float:
        t1 = self._k1 * (self._x01 + self._r * theta - xp1)
        t2 = self._k2 * (self._x02 - self._r * theta - xp2)
        return max(0.5 * (t1 + t2), 0.0)

    def actuator_force(self, i: int, stretch: float) -> float:
        return (self._k1 if i == 1 else self._k2) * stretch


class PolynomialForceLaw:
    """Both actuators follow F(d) = a1 d + a2 d^2 + ... (d: stretch beyond free length [m]).

    The no-load equilibrium F(x01 + r th - xP1) = F(x02 - r th - xP2) is solved by Newton
    (warm-started from the last answer; the residual is increasing in th while F' > 0);
    K* = r^2 (T/s1 + T/s2), the secant stiffness of eq (3) generalised.
    """

    def __init__(self, params: JointParams, coeffs: tuple[float, ...]) -> None:
        if not coeffs or coeffs[0] <= 0.0:
            from hea_opt.errors import InvalidInputError

            raise InvalidInputError("force_poly", "first (linear) coefficient must be > 0")
        self.params = params
        self.coeffs = tuple(float(c) for c in coeffs)
        self._r = params.r
        self._x01, self._x02 = params.x01, params.x02
        self._r2 = params.r**2
        self._th = 0.0

    def _f(self, d: float) -> tuple[float, float]:
        """F(d) and F'(d)."""
        f = 0.0
        df = 0.0
        p = 1.0  # d**j
        for j, a in enumerate(self.coeffs, start=1):
            df += j * a * p
            p *= d
            f += a * p
        return f, df

    def actuator_force(self, i: int, stretch: float) -> float:
        return self._f(stretch)[0]

    def _solve(self, xp1: float, xp2: float) -> float:
        r = self._r
        th = self._th
        for _ in range(50):
            f1, g1 = self._f(self._x01 + r * th - xp1)
            f2, g2 = self._f(self._x02 - r * th - xp2)
            slope = r * (g1 + g2)
            if slope <= 0.0:
                slope = r * 2.0 * self.coeffs[0]
            step = (f1 - f2) / slope
            th -= step
            if abs(step) < 1e-13:
                break
        self._th = th
        return th

    def equilibrium(self, xp1: float, xp2: float) -> tuple[float, float]:
        th = self._solve(xp1, xp2)
        s1 = self._x01 + self._r * th
        s2 = self._x02 - self._r * th
        t = self._f(s1 - xp1)[0]
        return th, self._r2 * (t / s1 + t / s2)

    def tension(self, theta: float, xp1: float, xp2: float) -> float:
        t1 = self._f(self._x01 + self._r * theta - xp1)[0]
        t2 = self._f(self._x02 - self._r * theta - xp2)[0]
        return max(0.5 * (t1 + t2), 0.0)


def make_force_law(params: JointParams, force_poly: tuple[float, ...] = ()) -> ForceLaw:
    """The paper's law for an empty ``force_poly``, else the polynomial law."""
    if not force_poly:
        return PaperForceLaw(params)
    return PolynomialForceLaw(params, force_poly)
