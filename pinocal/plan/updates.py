"""The inverse information and every candidate's quadratic forms, kept by rank-r updates.

Selection scores all C candidates after each change of the chosen set. With ``P = M^-1`` and
candidate blocks ``G_k`` (r x d), adding k to the design gives (Woodbury, ``K_k = I + H_k``)

    log det(M + G_k^T G_k) - log det M = log det K_k,                 H_k = G_k P G_k^T,
    trace W (M + G_k^T G_k)^-1 = trace W P - trace K_k^-1 Z_k,        Z_k = G_k P W P G_k^T.

Computing H and Z from scratch costs O(C r d^2) per step. :class:`Forms` keeps them instead:
adding (s = +1) or removing (s = -1) block j changes P by ``-s U_j^T K^-1 U_j`` with
``U_j = G_j P`` and ``K = I + s H_j``, and with ``V_k = G_k U_j^T``, ``T_k = G_k P W P G_j^T``,

    H_k <- H_k - s V_k K^-1 V_k^T,
    Z_k <- Z_k - s (V_k K^-1 T_k^T + T_k K^-1 V_k^T) + V_k K^-1 (U_j W U_j^T) K^-1 V_k^T,

which costs O(C r^2 d): two stacked (r x d)(d x r) products. (Stacked products, not one
(C r x d) matrix product: a multithreaded BLAS on that skinny shape is ten times slower on a
loaded machine.) A removal that leaves M nearly singular
(K close to singular: the block was needed to span some direction, as in a design with fewer
rows than unknowns) loses all precision, so then the forms are recomputed from scratch.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

SINGULAR = 1e-6  # smallest eigenvalue of K below which an update is recomputed from scratch


def _t(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


@dataclass(frozen=True)
class Forms:
    """P = M^-1 and, for every candidate block, H_k and (with a weight W) Z_k (module docstring).

    Attributes:
        G: Candidate blocks, shape (C, r, d) (scaled units).
        M: The current information, (d, d).
        P: Inverse of the current information M, (d, d).
        H: ``G_k P G_k^T`` for each candidate, (C, r, r).
        W: Weight of the pose criterion, (d, d), or None (no Z kept).
        Z: ``G_k P W P G_k^T`` for each candidate, (C, r, r), or None.
    """

    G: np.ndarray
    M: np.ndarray
    P: np.ndarray
    H: np.ndarray
    W: np.ndarray | None = None
    Z: np.ndarray | None = None

    @classmethod
    def of(cls, G: np.ndarray, M: np.ndarray, W: np.ndarray | None = None) -> Forms:
        """The forms of blocks G (C, r, d) under information M (d, d), from scratch."""
        P = np.linalg.inv(M)
        P = (P + P.T) / 2
        U = G @ P
        H = _pair(U, G)
        Z = None if W is None else _pair(U @ W, U)
        return cls(G, M, P, H, W, Z)

    def log_det_gains(self) -> np.ndarray:
        """log det(M + G_k^T G_k) - log det M for every candidate, (C,)."""
        sign, logdet = np.linalg.slogdet(np.eye(self.H.shape[1]) + self.H)
        return np.where(sign > 0, logdet, -np.inf)

    def weighted_traces(self) -> np.ndarray:
        """trace W (M + G_k^T G_k)^-1 for every candidate, (C,); needs W."""
        if self.W is None or self.Z is None:
            raise ValueError("Forms built without a weight W")
        K = np.eye(self.H.shape[1]) + self.H
        reduction = np.einsum("kii->k", np.linalg.solve(K, self.Z))
        return float(np.sum(self.W * self.P)) - reduction

    def updated(self, j: int, sign: float = 1.0) -> Forms:
        """The forms after adding (sign +1) or removing (sign -1) the block G_j."""
        G, P = self.G, self.P
        r = G.shape[1]
        M_new = self.M + sign * G[j].T @ G[j]
        K = np.eye(r) + sign * self.H[j]
        if np.linalg.eigvalsh((K + K.T) / 2)[0] < SINGULAR:
            return Forms.of(G, M_new, self.W)
        U_j = G[j] @ P  # (r, d)
        K_inv = np.linalg.inv(K)
        V = G @ U_j.T
        VK = V @ K_inv
        P_new = P - sign * U_j.T @ K_inv @ U_j
        H_new = self.H - sign * VK @ _t(V)
        Z_new = None
        if self.W is not None and self.Z is not None:
            Y = U_j @ self.W  # G_j P W (r, d)
            T = G @ (Y @ P).T  # G_k P W P G_j^T
            cross = VK @ _t(T)
            S = K_inv @ (Y @ U_j.T) @ K_inv
            Z_new = self.Z - sign * (cross + _t(cross)) + V @ S @ _t(V)
        return replace(self, M=M_new, P=(P_new + P_new.T) / 2, H=H_new, Z=Z_new)


def _pair(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A_k B_k^T for stacks A, B of shape (C, r, d): (C, r, r)."""
    return A @ _t(B)
