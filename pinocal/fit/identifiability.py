"""Which parameters the calibration data can identify, found numerically.

The residual Jacobian at the nominal parameters is column-normalised (so metres and radians
compare), the plate nuisance columns (if any) are projected out, and a QR decomposition with column
pivoting picks the best-conditioned columns first. Columns whose pivot falls below ``tol`` times the
largest are dropped: each is either without effect on the residuals or a combination of kept ones.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

from pinocal.fit.branches import branch_reasons
from pinocal.fit.lapack import pivoted_qr
from pinocal.fit.memo import key
from pinocal.fit.prior import Prior
from pinocal.fit.problem import Problem
from pinocal.model.sampling import random_configurations


@dataclass(frozen=True)
class Identifiability:
    """The identifiable set of a problem's parameters.

    Attributes:
        names: All parameter names of the error model.
        identified: Identified names, in error-model order.
        dropped: Names not identifiable, in error-model order.
        reasons: For each dropped name, why.
        free: Indices of the identified parameters in the error model.
        rank: Numerical rank of the parameter columns.
        singular_values: Of the column-normalised parameter Jacobian, descending.
        tol: Relative pivot threshold used.
    """

    names: tuple[str, ...]
    identified: tuple[str, ...]
    dropped: tuple[str, ...]
    reasons: dict[str, str]
    free: tuple[int, ...]
    rank: int
    singular_values: np.ndarray
    tol: float

    def summary(self) -> str:
        """One line per dropped parameter, after a count."""
        lines = [
            f"{len(self.identified)} of {len(self.names)} parameters identifiable "
            f"(rank {self.rank})"
        ]
        lines += [f"  dropped {name}: {self.reasons[name]}" for name in self.dropped]
        return "\n".join(lines)


def parameter_jacobian(problem: Problem) -> np.ndarray:
    """Residual Jacobian w.r.t. all error-model parameters at p0, nuisance projected out."""
    return _parameter_jacobians(problem)[0]


def _parameter_jacobians(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The projected parameter Jacobian, and each column's norm before the projection."""
    return _projected(_jacobian(problem), problem.error_model.size)


def _jacobian(problem: Problem) -> np.ndarray:
    """The residual Jacobian at x0 w.r.t. every error-model parameter, then the nuisance."""
    full = problem.with_free(range(problem.error_model.size))
    return full.residuals_and_jacobian(full.x0())[1]


def _projected(J: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    A, N = J[:, :n], J[:, n:]
    raw = np.linalg.norm(A, axis=0)
    if N.shape[1]:
        Q, _ = np.linalg.qr(N)
        A = A - Q @ (Q.T @ A)
    return A, raw


def analyse(problem: Problem, tol: float = 1e-6) -> Identifiability:
    """Identifiable parameters of ``problem`` at its starting point p0.

    A column is without effect if it is below ``tol`` of the largest, or below ``tol`` of its own
    norm before the nuisance projection (the nuisance absorbs it: e.g. every column of a
    frames-only model of marker data, where the largest is itself rounding noise).
    """
    J = _jacobian(problem)
    key = _digest(problem, J, tol)
    found = _ANALYSED.get(key)
    if found is None:
        found = _analysed(problem, J, tol)
        _ANALYSED[key] = found
        while len(_ANALYSED) > _KEEP:  # the oldest first
            del _ANALYSED[next(iter(_ANALYSED))]
    # copies of what a caller could change: the cached result stays as computed
    return dataclasses.replace(
        found, reasons=dict(found.reasons), singular_values=found.singular_values.copy()
    )


#: Analyses already made in this process, by :func:`_digest`: the model ladder's candidates of
#: one level (with and without priors, and the fit of the pick) analyse the same consistent
#: problem, whose Jacobian is all :func:`analyse` reads (the result is the same, bit for bit).
_ANALYSED: dict[bytes, Identifiability] = {}
_KEEP = 16


def _digest(problem: Problem, J: np.ndarray, tol: float) -> bytes:
    """What :func:`analyse`'s result depends on: the Jacobian's bytes, the model's names and
    class, its robot (two chains: the branch reasons), and the tolerance."""
    model = problem.error_model
    h = hashlib.sha256(np.ascontiguousarray(J).data)  # the buffer, no copy (~15 ms at 9,000)
    h.update(repr((type(model).__qualname__, model.names, model.size, J.shape, tol)).encode())
    h.update(repr((id(model.robot), model.robot.target_frame)).encode())
    return h.digest()


def _analysed(problem: Problem, J: np.ndarray, tol: float) -> Identifiability:
    """:func:`analyse` of the problem whose Jacobian at x0 is ``J``."""
    A, raw = _projected(J, problem.error_model.size)
    names = problem.error_model.names
    norms = np.linalg.norm(A, axis=0)
    zero = (norms <= tol * norms.max()) | (norms <= tol * raw)
    scale = np.where(zero, 1.0, norms)
    An = A / scale
    An[:, zero] = 0.0
    R, perm = pivoted_qr(An)
    pivots = np.abs(np.diag(R))
    rank = int(np.sum(pivots > tol * pivots[0]))
    free = tuple(sorted(int(i) for i in perm[:rank]))
    dropped = sorted(int(i) for i in perm[rank:])
    # An = Q · compact with Q orthonormal: the same least squares and singular values as An,
    # from an n x n matrix instead of one row per residual (O(N) once, not per parameter).
    compact = R[:, np.argsort(perm)]
    reasons = {names[i]: _reason(compact, i, free, names, bool(zero[i])) for i in dropped}
    if problem.error_model.robot.target_frame is not None:  # two chains: say which branch
        absorbed = zero & (raw > tol * raw.max())
        reasons.update(branch_reasons(problem.error_model, dropped, absorbed))
    return Identifiability(
        names=names,
        identified=tuple(names[i] for i in free),
        dropped=tuple(names[i] for i in dropped),
        reasons=reasons,
        free=free,
        rank=rank,
        singular_values=np.linalg.svd(compact, compute_uv=False),
        tol=tol,
    )


def _reason(
    A: np.ndarray, i: int, free: tuple[int, ...], names: tuple[str, ...], zero: bool
) -> str:
    if zero:
        return "has no effect on the residuals: the measurements are invariant to it"
    coef, *_ = np.linalg.lstsq(A[:, list(free)], A[:, i], rcond=None)
    top = [k for k in np.argsort(-np.abs(coef))[:3] if abs(coef[k]) > 1e-6]
    combo = " ".join(f"{coef[k]:+.3g}·{names[free[k]]}" for k in top)
    return f"its effect is a combination of identified parameters (≈ {combo}, normalised columns)"


def reference_identifiability(
    problem: Problem, rng: np.random.Generator, n: int = 60, tol: float = 1e-6
) -> Identifiability:
    """What the error model identifies with ``n`` random configurations over the joint range.

    At zero residual the Jacobian depends only on the configurations, so synthetic measurements
    of the nominal model (fixed frame where the data put it) suffice.
    """
    robot = problem.error_model.robot
    qs = random_configurations(robot, rng, n)
    return analyse(consistent_problem(problem, qs), tol)


def consistent_problem(
    problem: Problem, qs: np.ndarray | None = None, prior: bool = False
) -> Problem:
    """The problem with measurements the model at p0 reproduces exactly (zero residual).

    Args:
        problem: The calibration problem (its fixed frame is placed where its data put it).
        qs: Configurations of the synthetic measurements; None for the data's own.
        prior: Keep the problem's prior (its standard errors are then the posterior's); without
            it, as the algebraic analysis needs (prior rows would give every column rank).

    With the data's own configurations it depends on what a problem shares with those made from
    it by :meth:`Problem.with_free` or re-weighting, and its k_w: it is made once for them
    (:attr:`Problem.memo`), and the prior added to it.
    """
    if qs is not None:
        return _consistent(problem, qs, problem.prior if prior else None)
    found = problem.memo.consistent.get(
        key("consistent", np.array([problem.k_w])), lambda: _consistent(problem, None, None)
    )
    return found.with_prior(problem.prior) if prior and problem.prior is not None else found


def _consistent(problem: Problem, qs: np.ndarray | None, prior: Prior | None) -> Problem:
    reference = problem.nuisance(problem.x0())
    at = problem.measurements.qs if qs is None else qs
    poses = problem.kinematics.poses(problem.p0, at)
    synthetic = problem.kind.measure(qs, poses, reference)
    return Problem(
        problem.error_model,
        synthetic,
        problem.formulation,
        None,
        problem.k_w,
        problem.p0,
        problem.observation,
        prior=prior,
        engine=problem.engine,
    )


def minimum_configurations(rank: int, formulation: str) -> int:
    """Fewest configurations whose equations can reach ``rank`` (6 per pair or measurement)."""
    if formulation == "plate":
        return int(np.ceil((rank + 6) / 6))
    if formulation == "all-pairs":
        n = 2
        while 6 * n * (n - 1) // 2 < rank:
            n += 1
        return n
    return int(np.ceil(rank / 6)) + 1
