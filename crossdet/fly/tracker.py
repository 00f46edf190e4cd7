"""MPC tracker: per axis, a triple integrator follows a reference over the horizon (QP solved by OSQP)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["AxisMPC"]


class AxisMPC:
    """Minimise sum q_p (p - r)^2 + q_v (v - r_v)^2 + r_j j^2 subject to |v| <= v_max, |a| <= a_max, |j| <= j_max."""

    def __init__(self, *, horizon: int, dt: float, v_max: float, a_max: float, j_max: float,
                 q_p: float = 1.0, q_v: float = 0.3, r_j: float = 1e-3) -> None:
        import osqp

        N = horizon
        A = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1.0]])
        B = np.array([[dt**3 / 6], [dt * dt / 2], [dt]])
        # stacked states X = Phi x0 + Gam U
        Phi = np.zeros((3 * N, 3))
        Gam = np.zeros((3 * N, N))
        Ak = np.eye(3)
        for k in range(N):
            Ak = A @ Ak
            Phi[3 * k:3 * k + 3] = Ak
            for i in range(k + 1):
                Gam[3 * k:3 * k + 3, i] = (np.linalg.matrix_power(A, k - i) @ B)[:, 0]
        self.Phi, self.N = Phi, N
        self.Sp, self.Sv, self.Sa = Gam[0::3], Gam[1::3], Gam[2::3]
        self.q_p, self.q_v = q_p, q_v
        P = 2 * (q_p * self.Sp.T @ self.Sp + q_v * self.Sv.T @ self.Sv + r_j * np.eye(N))
        self.Acon = np.vstack([self.Sv, self.Sa, np.eye(N)])
        self.lims = (v_max, a_max, j_max)
        self.solver = osqp.OSQP()
        self.solver.setup(sp.csc_matrix(np.triu(P)), np.zeros(N), sp.csc_matrix(self.Acon), -np.ones(3 * N), np.ones(3 * N),
                          verbose=False, warm_starting=True, polishing=False, max_iter=400, eps_abs=1e-4, eps_rel=1e-4)

    def solve(self, x0: np.ndarray, ref_p: np.ndarray, ref_v: np.ndarray, *, v_max: float | None = None) -> float:
        """First jerk of the optimal sequence for state ``x0`` = (p, v, a)."""
        free = self.Phi @ x0
        fp, fv, fa = free[0::3], free[1::3], free[2::3]
        q = 2 * (self.q_p * self.Sp.T @ (fp - ref_p) + self.q_v * self.Sv.T @ (fv - ref_v))
        vm, am, jm = self.lims
        vm = vm if v_max is None else v_max
        N = self.N
        lo = np.concatenate([-vm - fv, -am - fa, -jm * np.ones(N)])
        hi = np.concatenate([vm - fv, am - fa, jm * np.ones(N)])
        # the current state may violate a tighter bound: relax to keep the QP feasible
        lo = np.minimum(lo, hi - 1e-6)
        self.solver.update(q=q, l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        if res.x is None or not np.all(np.isfinite(res.x)):
            return 0.0
        return float(res.x[0])
