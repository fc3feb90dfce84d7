"""The condensed, move-blocked MPC QP shared by the LTV-MPC and the NMPC.

The multiple-shooting QP linearised at a state/input trajectory (Xlin, Ulin) has its
states eliminated (condensed) by one CasADi Function: it predicts the state over the
dead time with the commands already sent, linearises every stage (with the shooting
defects ``F(Xlin_k, Ulin_k) - Xlin_{k+1}``) and returns the affine map from the blocked
inputs v to the predicted states. The QP matrices are then assembled with a few numpy
(BLAS) products into a fixed sparsity pattern, so the solver is set up once and only
its values are updated.

Decision vector ``z = [v, s_th, s_k]``: v = the NU x nb blocked inputs [bar], column
by block; s_th [rad] and s_k [N m/rad] the slacks of the soft angle limits and the
stiffness floor (L-infinity exact penalty: one slack per kind over the horizon).

Cost (1/N times the sum over k = 1..N)::

    w_angle (th_k - th_ref)^2 + w_stiffness (K_k - K_ref)^2
    + w_rate |u_k - u_{k-1}|^2 + w_ff |u_k - u_ff,k|^2    (u in bar)
    + soft_penalty (s_th + s_k) + soft_quadratic (s_th^2 + s_k^2)

Hard: p_min <= u <= p_max, |u_k - u_{k-1}| <= slew dt. Soft (every ``con_stride``-th
step): th_min - s_th <= th_k <= th_max + s_th, K_k >= k_floor - s_k. s >= 0.
"""

from __future__ import annotations

import hashlib
import logging
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from hea_opt.control.prediction import ND, NU, NX, U_SCALE, PredictionModel, bind_buffers
from hea_opt.errors import InvalidInputError

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

#: OSQP's infinity (OSQP_INFTY): bounds at or beyond it are absent. A finite 1e20 would be
#: taken as a real bound and wreck OSQP's scaling.
BIG = 1e30
#: Length of the QP Function's weight vector (see :meth:`CondensedQp.weight_vector`).
N_WEIGHTS = 12


@dataclass(frozen=True)
class QpWeights:
    """Weights and limits of the MPC QP (SI units; inputs in bar inside the cost).

    Attributes
    ----------
    w_angle
        Angle tracking weight [1/rad^2].
    w_stiffness
        Stiffness tracking weight [(rad/(N m))^2].
    w_rate
        Input move weight [1/bar^2].
    w_ff
        Pull toward the feedforward pressures [1/bar^2].
    soft_penalty
        Exact (linear) penalty on each slack [per rad, per N m/rad].
    soft_quadratic
        Small quadratic slack penalty that keeps the QP strictly convex.
    angle_min, angle_max
        Soft angle limits [rad].
    k_floor
        Soft stiffness floor [N m/rad].
    p_min, p_max
        Hard pressure bounds [Pa].
    slew
        Hard command slew limit [Pa/s].
    """

    w_angle: float = 1.0 / np.radians(0.5) ** 2
    w_stiffness: float = 1.0 / 0.01**2
    w_rate: float = 5.0
    w_ff: float = 0.5
    soft_penalty: float = 1e5
    soft_quadratic: float = 1.0
    angle_min: float = np.radians(-100.0)
    angle_max: float = np.radians(100.0)
    k_floor: float = 0.0
    p_min: float = 0.0
    p_max: float = 300e3
    slew: float = 2.0e6


def _cache_dir() -> Path:
    root = os.environ.get("HEA_OPT_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "hea_opt"
    )
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def compile_function(fun: ca.Function, enabled: bool = True) -> ca.Function:
    """The same Function compiled to native code with gcc, cached on disk by content.

    Falls back to the CasADi virtual machine (slower, same numbers) when no compiler
    is available or compilation fails.
    """
    if not enabled:
        return fun
    try:
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
            cg.add(fun)
            cg.generate(tmp + os.sep)
            src = Path(tmp, f"{fun.name()}.c").read_text()
        digest = hashlib.sha256(src.encode()).hexdigest()[:20]
        so = _cache_dir() / f"{fun.name()}_{digest}.so"
        if not so.exists():
            log.info("compiling %s to native code (once; cached in %s)", fun.name(), _cache_dir())
            cdir = _cache_dir()
            c_path = cdir / f"{fun.name()}_{digest}_{os.getpid()}.c"
            c_path.write_text(src)
            tmp_so = cdir / f".{so.name}.{os.getpid()}"
            subprocess.run(
                ["gcc", "-O2", "-fPIC", "-shared", str(c_path), "-o", str(tmp_so)],
                check=True,
                capture_output=True,
                timeout=600,
            )
            os.replace(tmp_so, so)
            c_path.unlink(missing_ok=True)
        return ca.external(fun.name(), str(so))
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
        log.warning("native compilation of %s failed (%s); using the CasADi VM", fun.name(), exc)
        return fun


def _stage_function(model: PredictionModel) -> ca.Function:
    """One stage's linearisation (x, u_prev, u, x_next, d) -> (xf, A, Ba, Bb, g, K*):
    ``F2_jac_sparse`` at (x, u_prev, u) and the stiffness K* and its gradient (p1, p2)
    at x_next, with their structural zeros."""
    x = ca.SX.sym("x", NX)
    ua = ca.SX.sym("u_prev", NU)
    ub = ca.SX.sym("u", NU)
    xl = ca.SX.sym("x_next", NX)
    d = ca.SX.sym("d", ND)
    xf, A, Ba, Bb, _ = model.F2_jac_sparse(x, ua, ub, d)
    g = model.k_star_grad(xl)[2:4]
    return ca.Function("hea_mpc_stage", [x, ua, ub, xl, d], [xf, A, Ba, Bb, g, model.k_star(xl)])


def _sensitivity_exprs(
    model: PredictionModel,
    n: int,
    blocks: tuple[int, ...],
    stages: list[ca.SX] | None = None,
) -> tuple[list[ca.SX], list[ca.SX]]:
    """Symbolic inputs (x_meas, d, ubuf, Xlin, Ulin) and outputs (x0, S, s0, G, y0), with
    their structural zeros (future blocks do not move past outputs).

    With ``stages`` (the outputs of :func:`_stage_function` of the N stages, concatenated
    horizontally, as symbols: see :meth:`CondensedQp._assembly`), the stage
    linearisations are read from them instead of being expanded here."""
    nb = len(blocks)
    nv = NU * nb
    D = model.delay_steps
    xm = ca.SX.sym("x_meas", NX)
    d = ca.SX.sym("d", ND)
    # the last D + 1 commands sent, oldest first: ubuf[:, D] is the last one
    ubuf = ca.SX.sym("ubuf", NU, D + 1)
    Xlin = ca.SX.sym("Xlin", NX, n + 1)
    Ulin = ca.SX.sym("Ulin", NU, n)
    x0 = xm
    for j in range(D):
        x0 = model.F2(x0, ubuf[:, j], ubuf[:, j + 1], d)
    block_of = np.repeat(np.arange(nb), blocks)
    S = ca.SX(NX, nv)
    s0 = x0 - Xlin[:, 0]
    S_rows = []
    s_rows = []
    G_th, G_k, y_th, y_k = [], [], [], []
    for k in range(n):
        # the regulators see the previous command for the dead time's fraction of a period
        ua = ubuf[:, D] if k == 0 else Ulin[:, k - 1]
        if stages is None:
            xf, A, Ba, Bb, _ = model.F2_jac_sparse(Xlin[:, k], ua, Ulin[:, k], d)
        else:
            xf = stages[0][:, k]
            A = stages[1][:, NX * k : NX * k + NX]
            Ba = stages[2][:, NU * k : NU * k + NU]
            Bb = stages[3][:, NU * k : NU * k + NU]
        j = int(block_of[k])
        Bv = ca.SX(NX, nv)
        Bv[:, NU * j : NU * j + NU] = Bb * U_SCALE
        s_new = ca.mtimes(A, s0) - ca.mtimes(Bb, Ulin[:, k]) + (xf - Xlin[:, k + 1])
        if k > 0 and model.delay_fraction > 0:
            jp = int(block_of[k - 1])
            Bv[:, NU * jp : NU * jp + NU] += Ba * U_SCALE
            s_new -= ca.mtimes(Ba, Ulin[:, k - 1])
        S = ca.mtimes(A, S) + Bv
        s0 = s_new
        S_rows.append(S)
        s_rows.append(s0)
        xl = Xlin[:, k + 1]
        if stages is None:
            g, ks = model.k_star_grad(xl)[2:4], model.k_star(xl)
        else:
            g, ks = stages[4][:, k], stages[5][:, k]
        G_th.append(S[0, :])
        y_th.append(xl[0] + s0[0])
        G_k.append(ca.mtimes(g.T, S[2:4, :]))
        y_k.append(ks + ca.dot(g, s0[2:4]))
    ins = [xm, d, ubuf, Xlin, Ulin]
    outs = [
        x0,
        ca.vertcat(*S_rows),
        ca.vertcat(*s_rows),
        ca.vertcat(*G_th, *G_k),
        ca.vertcat(*y_th, *y_k),
    ]
    return ins, outs


def sensitivity_function(model: PredictionModel, n: int, blocks: tuple[int, ...]) -> ca.Function:
    """(x_meas, d, ubuf, Xlin, Ulin) -> (x0, S, s0, G, y0).

    ubuf (NU x D+1): the last D + 1 commands sent, oldest first (D whole periods of dead
    time). x0: the state after the D periods; S (NX*N x NU*nb), s0 (NX*N): the linearised
    prediction ``X[:, 1:] - Xlin[:, 1:] = S v + s0`` (stacked by step); G (2N x NU*nb),
    y0 (2N): the outputs (angles of steps 1..N, then stiffnesses K*(p)) as ``G v + y0``.
    """
    ins, outs = _sensitivity_exprs(model, n, blocks)
    return ca.Function(
        f"hea_mpc_sens_{n}_" + "_".join(str(b) for b in blocks),
        ins,
        # every output dense: the zero-copy buffers expect all entries
        [ca.densify(o) for o in outs],
        ["x_meas", "d", "ubuf", "Xlin", "Ulin"],
        ["x0", "S", "s0", "G", "y0"],
    )


@dataclass
class QpData:
    """Values of one QP instance (in the fixed pattern) and what is needed to read it."""

    Px: Array
    q: Array
    Ax: Array
    l: Array
    u: Array
    x0: Array  # state after the dead time
    S: Array
    s0: Array


class CondensedQp:
    """Builds the condensed QP of one MPC step into a fixed sparsity pattern.

    Parameters
    ----------
    model
        The prediction model.
    n
        Horizon [steps].
    blocks
        Move-blocking pattern (block lengths, summing to n).
    con_stride
        Soft output constraints at every ``con_stride``-th step (and the last).
    jit
        Compile the sensitivity Function to native code.
    """

    def __init__(
        self,
        model: PredictionModel,
        n: int,
        blocks: tuple[int, ...],
        con_stride: int = 5,
        jit: bool = True,
    ) -> None:
        if sum(blocks) != n or any(int(b) < 1 for b in blocks):
            raise InvalidInputError("blocks", f"must be >= 1 and sum to N = {n}, got {blocks}")
        if con_stride < 1:
            raise InvalidInputError("con_stride", f"must be >= 1, got {con_stride}")
        self.model = model
        self.n = n
        self.blocks = tuple(int(b) for b in blocks)
        nb = len(self.blocks)
        self.nb = nb
        self.nv = nv = NU * nb
        self.nz = nz = nv + 2
        steps = list(range(con_stride - 1, n, con_stride))
        if n - 1 not in steps:
            steps.append(n - 1)
        self.con_steps = np.array(steps, dtype=int)
        nc = len(steps)
        # expansion from blocks to steps: u (NU*N, step-major) = E v
        block_of = np.repeat(np.arange(nb), self.blocks)
        E = np.zeros((NU * n, nv))
        for k in range(n):
            for i in range(NU):
                E[NU * k + i, NU * block_of[k] + i] = 1.0
        self.E = E
        # differences between consecutive steps' inputs: Dv - [uprev; 0...]
        Dm = np.zeros((NU * n, nv))
        for k in range(n):
            for i in range(NU):
                Dm[NU * k + i] = E[NU * k + i] - (E[NU * (k - 1) + i] if k > 0 else 0.0)
        self.Dm = Dm
        # constraint matrix, dense then a fixed pattern
        m = 2 * nv + 2 + 3 * nc
        self.m = m
        A = np.zeros((m, nz))
        A[:nv, :nv] = np.eye(nv)
        for j in range(nb):
            for i in range(NU):
                r = nv + NU * j + i
                A[r, NU * j + i] = 1.0
                if j > 0:
                    A[r, NU * (j - 1) + i] = -1.0
        A[2 * nv, nv] = 1.0
        A[2 * nv + 1, nv + 1] = 1.0
        r0 = 2 * nv + 2
        self.rows_th_lo = r0 + 3 * np.arange(nc)
        self.rows_th_hi = self.rows_th_lo + 1
        self.rows_k = self.rows_th_lo + 2
        A[self.rows_th_lo, :nv] = 1.0
        A[self.rows_th_hi, :nv] = 1.0
        A[self.rows_k, :nv] = 1.0
        A[self.rows_th_lo, nv] = 1.0
        A[self.rows_th_hi, nv] = -1.0
        A[self.rows_k, nv + 1] = 1.0
        self._A_dense = A
        mask = A != 0
        self.A_pattern = sp.csc_matrix(mask.astype(float))
        self.A_pattern.sort_indices()
        cols = np.repeat(np.arange(nz), np.diff(self.A_pattern.indptr))
        self._A_flat = self.A_pattern.indices * nz + cols  # index into A.ravel() (C order)
        self._A_const = A.copy()
        P_mask = np.triu(np.ones((nz, nz)))
        self.P_pattern = sp.csc_matrix(P_mask)
        self.P_pattern.sort_indices()
        pcols = np.repeat(np.arange(nz), np.diff(self.P_pattern.indptr))
        self._P_flat = self.P_pattern.indices * nz + pcols
        self._wcache: tuple[QpWeights, Array] | None = None
        self._DtD = self.Dm.T @ self.Dm
        self._EtE = self.E.T @ self.E
        self._Dt0 = self.Dm.T[:, :NU].copy()
        self._Et = self.E.T.copy()
        # the whole step's QP as one (compiled) Function, evaluated zero-copy
        self.qp_sym = self._assembly()
        self.qp_fun = compile_function(self.qp_sym, jit)
        D = model.delay_steps + 1
        self._in = [
            np.zeros(NX),
            np.zeros(ND),
            np.zeros((NU, D), order="F"),
            np.zeros((NX, n + 1), order="F"),
            np.zeros((NU, n), order="F"),
            np.zeros((2, n), order="F"),
            np.zeros((NU, n), order="F"),
            np.zeros(NU),
            np.zeros(N_WEIGHTS),
        ]
        self._out = [
            np.zeros(NX),
            np.zeros((NX * n, nv), order="F"),
            np.zeros(NX * n),
            np.zeros((2 * n, nv), order="F"),
            np.zeros(2 * n),
            np.zeros(nz),
            np.zeros(self.A_pattern.nnz),
            np.zeros(m),
            np.zeros(m),
        ]
        self._eval = bind_buffers(self.qp_fun, self._in, self._out)
        # the Hessian G' W G + const in numpy: a small dense BLAS product, cache-friendly
        # (unrolled into the compiled Function it was over a third of its code)
        self._Px = np.zeros(self.P_pattern.nnz)
        self._WG = np.zeros((2 * n, nv), order="F")
        self._Hvv = np.zeros((nv, nv))
        self._H = np.zeros((nz, nz))
        self._GT = self._out[3].T  # C-contiguous view of the (Fortran-order) G buffer
        self._hcache: tuple[QpWeights, Array, Array] | None = None

    def evaluate(
        self, x_meas: Array, d: Array, ubuf: Array, Xlin: Array, Ulin: Array
    ) -> tuple[Array, Array, Array, Array, Array]:
        """The sensitivities alone: (x0, S, s0, G, y0) (views of reused buffers)."""
        ins = self._in
        ins[0][:] = x_meas
        ins[1][:] = d
        ins[2][:] = ubuf
        ins[3][:] = Xlin
        ins[4][:] = Ulin
        self._eval()
        x0, S, s0, G, y0 = self._out[:5]
        return x0, S, s0, G, y0

    def _assembly(self) -> ca.Function:
        """The QP of one step as one Function: the sensitivities, then the gradient and the
        constraint values in the fixed sparsity pattern (the Hessian is left to
        :meth:`build`: unrolled, its dense product was over a third of the code)."""
        n, nv, m = self.n, self.nv, self.m
        # the N stage linearisations: one compiled loop over a mapped stage Function
        # instead of N unrolled copies (the code then fits the caches far better)
        stage_map = _stage_function(self.model).map(n)
        stages = [ca.SX.sym(f"stage{i}", stage_map.sparsity_out(i)) for i in range(6)]
        (xm, d, ubuf, Xlin, Ulin), (x0, S, s0, G, y0) = _sensitivity_exprs(
            self.model, n, self.blocks, stages
        )
        yref = ca.SX.sym("yref", 2, n)
        uff = ca.SX.sym("uff", NU, n)
        uprev = ca.SX.sym("uprev", NU)
        w = ca.SX.sym("w", N_WEIGHTS)
        w_angle, w_k, w_rate, w_ff, rho = (w[i] for i in range(5))  # w[5]: build()
        th_min, th_max, k_floor, p_min, p_max, slew = (w[i] for i in range(6, 12))
        scale = 2.0 / n
        wdiag = ca.vertcat(ca.repmat(w_angle, n, 1), ca.repmat(w_k, n, 1)) * scale
        WG = ca.mtimes(ca.diag(wdiag), G)
        e = y0 - ca.vertcat(yref[0, :].T, yref[1, :].T)
        uff_flat = ca.vec(uff) / U_SCALE
        qv = (
            ca.mtimes(WG.T, e)
            - scale * w_rate * ca.mtimes(ca.DM(self._Dt0), uprev / U_SCALE)
            - scale * w_ff * ca.mtimes(ca.DM(self._Et), uff_flat)
        )
        q = ca.vertcat(qv, rho / n, rho / n)  # the docstring's cost: 1/N (... + rho s)
        A = ca.SX(ca.DM(self._A_const))
        c = self.con_steps
        for i, k in enumerate(c):
            A[int(self.rows_th_lo[i]), :nv] = G[int(k), :]
            A[int(self.rows_th_hi[i]), :nv] = G[int(k), :]
            A[int(self.rows_k[i]), :nv] = G[n + int(k), :]
        lo = [ca.SX.zeros(1)] * m
        hi = [ca.SX.zeros(1)] * m
        sl = slew * self.model.dt / U_SCALE
        for r in range(nv):
            lo[r] = p_min / U_SCALE
            hi[r] = p_max / U_SCALE
            base = uprev[r] / U_SCALE if r < NU else 0
            lo[nv + r] = base - sl
            hi[nv + r] = base + sl
        for r in (2 * nv, 2 * nv + 1):
            lo[r] = ca.SX(0.0)
            hi[r] = ca.SX(BIG)
        for i, k in enumerate(c):
            ra, rb, rk = int(self.rows_th_lo[i]), int(self.rows_th_hi[i]), int(self.rows_k[i])
            lo[ra], hi[ra] = th_min - y0[int(k)], ca.SX(BIG)
            lo[rb], hi[rb] = ca.SX(-BIG), th_max - y0[int(k)]
            lo[rk], hi[rk] = k_floor - y0[n + int(k)], ca.SX(BIG)

        def values(M: ca.SX, pattern: sp.csc_matrix) -> ca.SX:
            out = []
            for col in range(pattern.shape[1]):
                for row in pattern.indices[pattern.indptr[col] : pattern.indptr[col + 1]]:
                    out.append(M[int(row), col])
            return ca.vertcat(*out)

        outs = [
            x0,
            S,
            s0,
            G,
            y0,
            q,
            values(A, self.A_pattern),
            ca.vertcat(*lo),
            ca.vertcat(*hi),
        ]
        ins = [xm, d, ubuf, Xlin, Ulin, yref, uff, uprev, w]
        names_in = ["x_meas", "d", "ubuf", "Xlin", "Ulin", "yref", "uff", "uprev", "w"]
        names_out = ["x0", "S", "s0", "G", "y0", "q", "Ax", "l", "u"]
        name = f"hea_mpc_qp_{n}_" + "_".join(str(b) for b in self.blocks)
        condense = ca.Function(name + "_condense", ins + stages, [ca.densify(o) for o in outs])
        mx_in = [ca.MX.sym(nm, v.sparsity()) for nm, v in zip(names_in, ins, strict=True)]
        xm_, d_, ubuf_, Xlin_, Ulin_ = mx_in[:5]
        D = self.model.delay_steps
        u_prev = ca.horzcat(ubuf_[:, D], Ulin_[:, : n - 1]) if n > 1 else ubuf_[:, D]
        st = stage_map(Xlin_[:, :n], u_prev, Ulin_, Xlin_[:, 1:], ca.repmat(d_, 1, n))
        mx_out = list(condense.call([*mx_in, *st]))
        return ca.Function(name, mx_in, mx_out, names_in, names_out)

    def weight_vector(self, w: QpWeights) -> Array:
        """The weights and limits as the QP Function's ``w`` input (cached per object)."""
        if self._wcache is None or self._wcache[0] is not w:
            vec = np.array(
                [
                    w.w_angle,
                    w.w_stiffness,
                    w.w_rate,
                    w.w_ff,
                    w.soft_penalty,
                    w.soft_quadratic,
                    w.angle_min,
                    w.angle_max,
                    w.k_floor,
                    w.p_min,
                    w.p_max,
                    w.slew,
                ],
                dtype=float,
            )
            self._wcache = (w, vec)
        return self._wcache[1]

    def _hessian_terms(self, w: QpWeights) -> tuple[Array, Array]:
        """The output weights (2N,) and the constant part of the Hessian (NV x NV), both
        already scaled by 2/N; the slack entries of ``_H`` set (cached per object)."""
        if self._hcache is None or self._hcache[0] is not w:
            n, nv = self.n, self.nv
            scale = 2.0 / n
            wdiag = np.concatenate([np.full(n, w.w_angle), np.full(n, w.w_stiffness)]) * scale
            const = scale * (w.w_rate * self._DtD + w.w_ff * self._EtE)
            self._H[nv, nv] = scale * w.soft_quadratic
            self._H[nv + 1, nv + 1] = scale * w.soft_quadratic
            self._hcache = (w, wdiag[:, None].copy(), const)
        return self._hcache[1], self._hcache[2]

    def build(
        self,
        x_meas: Array,
        d: Array,
        ubuf: Array,
        Xlin: Array,
        Ulin: Array,
        yref: Array,
        uff: Array,
        uprev: Array,
        w: QpWeights,
    ) -> QpData:
        """All QP values for one step. Arrays: Xlin (NX, N+1), Ulin (NU, N), yref (2, N)
        (angle [rad], stiffness [N m/rad] at steps 1..N), uff (NU, N) [Pa], uprev (NU) [Pa].

        The returned arrays are this object's buffers: valid until the next build."""
        ins = self._in
        ins[0][:] = x_meas
        ins[1][:] = d
        ins[2][:] = ubuf
        ins[3][:] = Xlin
        ins[4][:] = Ulin
        ins[5][:] = yref
        ins[6][:] = uff
        ins[7][:] = uprev
        ins[8][:] = self.weight_vector(w)
        self._eval()
        x0, S, s0, G, _, q, Ax, lo, hi = self._out
        wdiag, const = self._hessian_terms(w)
        np.multiply(G, wdiag, out=self._WG)
        np.matmul(self._GT, self._WG, out=self._Hvv)
        self._Hvv += const
        self._H[: self.nv, : self.nv] = self._Hvv
        Px = np.take(self._H, self._P_flat, out=self._Px)
        return QpData(Px=Px, q=q, Ax=Ax, l=lo, u=hi, x0=x0.copy(), S=S, s0=s0)

    def inputs(self, z: Array) -> Array:
        """Per-step inputs (NU, N) [Pa] of a solution z."""
        # = (E @ v) reshaped: each block's inputs repeated over its steps
        return np.repeat(z[: self.nv].reshape(self.nb, NU), self.blocks, axis=0).T * U_SCALE

    def matrices(self, data: QpData) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """P (upper triangle) and A as sparse matrices with the fixed pattern."""
        P = sp.csc_matrix(
            (data.Px, self.P_pattern.indices, self.P_pattern.indptr), shape=(self.nz, self.nz)
        )
        A = sp.csc_matrix(
            (data.Ax, self.A_pattern.indices, self.A_pattern.indptr), shape=(self.m, self.nz)
        )
        return P, A
