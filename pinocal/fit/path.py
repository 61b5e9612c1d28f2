"""Which parameters to estimate, chosen by the data: a path of nested subsets scored by PRESS.

A fixed cap on each parameter's standard error (:func:`pinocal.fit.precision.precise`) is the
wrong statistic on noisy data: it drops a parameter the data determine (an estimate many standard
errors from zero) because its standard error is large in absolute terms, and no one cap suits
every data set (issue 26). Here the subset comes from the data:

1. **The path.** The residual Jacobian at the start (weighted so that a radian of orientation
   error counts as the noise ratio says, IDENTIFICATION.md), the nuisance columns (fixed frames,
   markers) projected out, each parameter column scaled to physical units: a length by 1 m, an
   angle by the arm's reach ``L`` (:func:`reach`; an angle of ``u / L`` moves the measured frame
   by about ``u``), a compliance by ``L`` times the joint's largest gravity torque. QR with
   column pivoting orders the parameters, best determined first: the prefixes are the nested
   subsets.
2. **The score.** Each prefix's exact leave-one-configuration-out residuals of the linearised
   fit (PRESS, :mod:`pinocal.fit.loo`), all from one QR of ``[nuisance | ordered parameters]``:
   the hat matrix of prefix k is ``Q_k Q_kᵀ``, so each configuration's block ``H_ii`` grows by
   one rank-one term per parameter. The prefix with the lowest PRESS is taken (it is nearly
   unbiased for the prediction error; the ladder's rungs, :mod:`pinocal.workflows.crossval`,
   are then compared with the one-standard-error rule). A parameter the data determine, many
   standard errors from zero, lowers the PRESS when it enters, whatever its standard error in
   absolute terms, so it is kept.

   The path starts from a floor: the parameters whose standard error is within their tolerance
   (:func:`~pinocal.fit.precision.precise_set`, the former cap) come first and are always
   estimated; the data decide on the others, in pivot order. Why: letting PRESS drop a
   well-determined parameter (a 0.4 mm link length of the space arm) changed the predictions by
   nothing measurable but left an identifiable parameter at nominal, and cost up to 70 % in the
   truth error of the aligned view on simulated panda data (``scripts/selection_study.py``).
3. **The near-gauge guard.** A parameter of the chosen subset whose estimate is within
   :data:`GAUGE_Z` standard errors of zero *and* whose standard error is beyond its tolerance
   (:class:`pinocal.fit.precision.Tolerance`, what it could plausibly be off by), or whose
   standard error is beyond :data:`pinocal.fit.precision.BOUND_FACTOR` tolerances, is never kept:
   it is dropped from the path and the path is made again (the 254 m link offset of the weak-data
   cases). The algebraic analysis keeps one column of each redundant combination, picked by
   unit-norm pivoting, and that one can be the near-gauge one where another column of the same
   combination is well determined; so the column of the level (``pool``) that best gives back
   the direction it took with it, in physical units, stands in for it and is judged in turn
   (:func:`_stand_ins`; so101: the generic level lost a direction ``dh`` estimates, and was 1.9 mm
   from the truth where ``dh`` was 1.0 mm).

The cost is one Jacobian and one QR (at the start) and one small batched solve per prefix; no
refit. The PRESS of the linearised fit about the start agreed with the refitted models' exact
leave-one-out score to about 1 % on so101 (30 postures, generic).
Gross outliers (a configuration whose left-out error at the largest prefix is beyond
:data:`GROSS` times the median) are left out of the score, as the robust loss leaves them out of
the fit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pinocal.fit.identifiability import consistent_problem
from pinocal.fit.lapack import pivoted_qr
from pinocal.fit.precision import BOUND_FACTOR, Precision, Tolerance, limits, precise_set
from pinocal.fit.problem import Problem
from pinocal.fit.uncertainty import covariance
from pinocal.observations.noise import NoiseModel

#: An estimate within this many standard errors of zero is "not determined" (guard).
GAUGE_Z = 3.0
#: Left-out squared errors beyond this many times their median are gross outliers (not scored).
GROSS = 81.0
#: Passes of linearisation: 1, at the start (a second pass about the first linear solution,
#: extrapolated back to the start for the shorter prefixes, was measured less stable).
PASSES = 1
#: Rounds of the near-gauge guard.
GUARD_ROUNDS = 4
#: A stand-in's new direction below this fraction of the largest scaled column is no direction
#: (the algebraic analysis's rank tolerance).
RANK_TOL = 1e-6
#: How :func:`chosen_subset` chooses: ``path`` (this module) or ``cap`` (the fixed cap of
#: :func:`~pinocal.fit.precision.precise_set`, the former default; for studies that compare).
METHODS = ("path", "cap")
METHOD = "path"


def chosen_subset(
    problem: Problem,
    free: Sequence[int],
    noise: NoiseModel,
    tolerance: Tolerance = Tolerance(),
    pool: Sequence[int] = (),
) -> Precision:
    """The parameters to estimate: :func:`data_subset` (or the cap, :data:`METHOD`)."""
    if METHOD == "cap":
        return precise_set(problem, free, noise, tolerance)
    return data_subset(problem, free, noise, tolerance, pool)


def reach(problem: Problem) -> float:
    """The arm's reach at the data [m]: the RMS distance of the measured frame from the root
    over the configurations (at least 0.1 m)."""
    poses = problem.kinematics.poses(problem.p0, problem.measurements.qs)
    distance = np.linalg.norm(poses.translations, axis=1)
    return max(float(np.sqrt(np.mean(distance**2))), 0.1)


def physical_scale(problem: Problem, tolerance: Tolerance) -> np.ndarray:
    """Per error-model parameter, the size of one physical unit of frame motion [m]: 1 for a
    length, ``1 / L`` for an angle, ``1 / (L tau_max)`` for a compliance (module docstring)."""
    L = reach(problem)
    model = problem.error_model
    units = np.asarray(model.units)
    scale = np.where(units == "m", 1.0, 1.0 / L)
    limit = limits(tolerance, problem)
    angular = tolerance.of(model.units)
    compliance = ~np.isin(units, ("m", "rad"))
    scale[compliance] = (limit[compliance] / angular[compliance]) / L  # 1/tau_max / L
    return scale


def data_subset(
    problem: Problem,
    free: Sequence[int],
    noise: NoiseModel,
    tolerance: Tolerance = Tolerance(),
    pool: Sequence[int] = (),
) -> Precision:
    """The parameters of ``free`` the data choose (module docstring), as a
    :class:`~pinocal.fit.precision.Precision`.

    ``pool``: the parameters that may stand in for a near-gauge one of ``free`` (the level's
    columns in its directions; :func:`_stand_ins`); empty for none.

    A problem with a prior, a relative formulation, or error rows not grouped one block per
    configuration keeps the fixed cap of :func:`~pinocal.fit.precision.precise_set`.
    """
    if problem.prior is not None or problem.formulation != "plate" or not free:
        return precise_set(problem, free, noise, tolerance)
    candidates = sorted(int(i) for i in free)
    floor = precise_set(problem, candidates, noise, tolerance).free
    reasons: dict[str, str] = {}
    excluded: set[int] = set()
    for _ in range(GUARD_ROUNDS):
        chosen, order, press, estimate = _path_pick(problem, candidates, tolerance, floor)
        gauge = _near_gauge(problem, chosen, estimate, noise, tolerance)
        if not gauge:
            break
        reasons.update(gauge)
        names = problem.error_model.names
        excluded |= {i for i in candidates if names[i] in gauge}
        kept = [i for i in candidates if i not in excluded]
        extra = _stand_ins(problem, kept, pool, excluded, tolerance)
        candidates = sorted(kept + extra)
        floor = (
            tuple(i for i in floor if i in candidates)
            if not extra
            else precise_set(problem, candidates, noise, tolerance).free
        )
    names = problem.error_model.names
    k = len(chosen)
    left = [i for i in candidates if i not in chosen]
    weak = _standard_errors_words(problem, candidates, left, noise)
    unit = "px" if problem.kind.length_unit == "px" else "mm"
    scale = 1.0 if unit == "px" else 1e3
    for i in left:
        rank = order.index(i) + 1
        reasons[names[i]] = (
            f"left out by the data: {weak[i]}; {_ordinal(rank)} best determined of "
            f"{len(order)} (angles times the reach), and the leave-one-configuration-out error "
            f"is lowest with the first {k} (RMS {scale * np.sqrt(press[k]):.4g} {unit}, against "
            f"{scale * np.sqrt(press[rank]):.4g} {unit} with the first {rank})"
        )
    dropped = tuple(i for i in free if i not in chosen)
    return Precision(tuple(sorted(chosen)), dropped, reasons)


def _stand_ins(
    problem: Problem,
    kept: list[int],
    pool: Sequence[int],
    excluded: set[int],
    tolerance: Tolerance,
) -> list[int]:
    """Parameters of ``pool`` that give back the directions the near-gauge ``excluded`` ones
    took with them: the algebraic analysis (:func:`~pinocal.fit.identifiability.analyse`) picks
    one column of each redundant combination by unit-norm pivoting, which can be a near-gauge
    one (a shoulder's ``tx`` that moves the measured frame as the fixed frame does) where
    another column of the same combination is well determined (so101: the generic level lost a
    direction that ``dh`` estimates). QR with column pivoting of the pool's physically scaled
    columns (zero residual, nuisance and ``kept`` projected out) picks the best determined, one
    per direction lost (a pivot above :data:`RANK_TOL` of the largest column: the pool spans
    no direction the analysis did not keep); the guard then judges them as any other."""
    units = problem.error_model.units
    others = [
        int(i)
        for i in sorted(set(pool) - set(kept) - excluded)
        if units[i] in ("m", "rad")  # geometry: a compliance stands in for no direction
    ]
    if not others:
        return []
    free = sorted(kept) + others
    sub = consistent_problem(problem).with_free(free)
    _, J = sub.residuals_and_jacobian(sub.x0())
    n = len(free)
    A, N = J[:, :n] * physical_scale(sub, tolerance)[free], J[:, n:]
    K = np.hstack([N, A[:, : len(kept)]])
    if K.shape[1]:
        Q, _ = np.linalg.qr(K)
        B = A[:, len(kept) :] - Q @ (Q.T @ A[:, len(kept) :])
    else:
        B = A[:, len(kept) :]
    R, perm = pivoted_qr(B)
    pivots = np.abs(np.diag(R))
    largest = float(np.max(np.linalg.norm(A, axis=0)))
    return [others[int(j)] for j, p in zip(perm, pivots, strict=False) if p > RANK_TOL * largest]


def _ordinal(k: int) -> str:
    return f"{k}{'th' if 10 <= k % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(k % 10, 'th')}"


def _standard_errors_words(
    problem: Problem, candidates: list[int], left: list[int], noise: NoiseModel
) -> dict[int, str]:
    """For each parameter of ``left``, its standard error at this noise with every candidate
    estimated, and its strongest partners, in words (one covariance for all)."""
    if not left:
        return {}
    from pinocal.fit.precision import _quantity

    free = sorted(candidates)
    sub = consistent_problem(problem).with_free(free)
    C = covariance(sub, sub.x0(), noise).covariance
    d = np.sqrt(np.clip(np.diag(C), 1e-300, None))
    partners = _partners(C, sub.names)
    units = problem.error_model.units
    return {
        i: f"standard error {_quantity(float(d[free.index(i)]), units[i])} at this noise"
        + partners(free.index(i))
        for i in left
    }


def _partners(C: np.ndarray, names: Sequence[str]):  # noqa: ANN202
    """A function of an unknown's index: its strongest correlated partners in words."""
    from pinocal.fit.precision import _short

    d = np.sqrt(np.clip(np.diag(C), 1e-300, None))

    def words(k: int) -> str:
        correlation = C[k] / (d[k] * d)
        correlation[k] = 0.0
        top = [j for j in np.argsort(-np.abs(correlation))[:3] if abs(correlation[j]) > 0.5]
        text = ", ".join(f"{_short(names[j])} (correlation {correlation[j]:+.2f})" for j in top)
        return f" with {text}" if text else ""

    return words


def _path_pick(
    problem: Problem, free: list[int], tolerance: Tolerance, floor: Sequence[int] = ()
) -> tuple[list[int], list[int], np.ndarray, dict[int, float]]:
    """The chosen prefix, the path's order, the PRESS of each prefix (0..n), and the linear
    estimate of each parameter at the pick (its start value if not chosen)."""
    sub = problem.with_free(free)
    start = x = sub.x0()
    order, press = free, np.zeros(1)
    chosen: list[int] = []
    for _ in range(PASSES):
        r, J = sub.residuals_and_jacobian(x)
        # the linear model about x, in steps from the start: a parameter left out of a prefix
        # is then at its starting value, not where the previous pass moved it
        r = r - J @ (x - start)
        pivoted = _order(sub, J, free, tolerance)
        order = [i for i in pivoted if i in floor] + [i for i in pivoted if i not in floor]
        press, step = _press(sub, r, J, free, order)
        allowed = press.copy()
        allowed[: len(floor)] = np.nan  # the floor is always estimated
        k = int(np.nanargmin(allowed)) if np.any(np.isfinite(allowed)) else len(floor)
        chosen = order[:k]
        x = start + step(k)  # relinearise at the linear solution of the pick
    estimate = {i: float(x[j]) for j, i in enumerate(free)}
    return chosen, order, press, estimate


def _order(sub: Problem, J: np.ndarray, free: list[int], tolerance: Tolerance) -> list[int]:
    """``free`` ordered by QR with column pivoting of the physically scaled parameter columns,
    nuisance projected out."""
    n = len(free)
    A, N = J[:, :n], J[:, n:]
    if N.shape[1]:
        Q, _ = np.linalg.qr(N)
        A = A - Q @ (Q.T @ A)
    A = A * physical_scale(sub, tolerance)[free]
    _, perm = pivoted_qr(A)
    return [free[int(j)] for j in perm]


def _press(sub: Problem, r: np.ndarray, J: np.ndarray, free: list[int], order: list[int]):  # noqa: ANN202
    """PRESS of each prefix of ``order`` (0..n parameters; NaN where a configuration is fully
    absorbed), and the linear step of prefix k in ``sub``'s unknowns."""
    n = len(free)
    columns = [free.index(i) for i in order]
    N = J[:, n:]
    M = np.hstack([N, J[:, columns]])
    Q, R = np.linalg.qr(M)
    dim = sub.kind.dim
    configurations = np.asarray(sub.kind.row_configurations())
    m = len(configurations) * dim
    Q, rr = Q[:m], r[:m]
    rows = np.repeat(configurations, dim)
    blocks, counts = np.unique(rows, return_counts=True)
    if np.all(counts == counts[0]) and np.all(np.diff(rows) >= 0):
        size = int(counts[0])
        Qb = Q.reshape(len(blocks), size, -1)
        QN = Q[:, : N.shape[1]]
        e = (rr - QN @ (QN.T @ rr)).reshape(len(blocks), size)
        H = np.einsum("bik,bjk->bij", Qb[:, :, : N.shape[1]], Qb[:, :, : N.shape[1]])
    else:  # unequal blocks (markers, pixels): a dense loop
        return _press_loop(sub, r, J, free, order, columns)
    c = Q.T @ rr
    eye = np.eye(size)
    per: list[np.ndarray | None] = []
    for k in range(n + 1):
        if k:
            j = N.shape[1] + k - 1
            q = Qb[:, :, j]
            e = e - q * c[j]
            H = H + q[:, :, None] * q[:, None, :]
        try:
            loo = np.linalg.solve(eye - H, e[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            per.append(None)
            continue
        per.append(np.sum(loo**2, axis=1))
    press = _scored(per)

    def step(k: int) -> np.ndarray:
        width = N.shape[1] + k
        z = np.linalg.lstsq(R[:width, :width], -c[:width], rcond=None)[0]
        dx = np.zeros(sub.size)
        dx[n:] = z[: N.shape[1]]
        dx[[columns[i] for i in range(k)]] = z[N.shape[1] :]
        return dx

    return press, step


def _scored(per: list[np.ndarray | None]) -> np.ndarray:
    """Mean left-out squared error of each prefix, gross outliers (at the largest) left out."""
    last = next((p for p in reversed(per) if p is not None), None)
    if last is None:
        return np.full(len(per), np.nan)
    finite = np.isfinite(last)
    keep = finite & (last <= GROSS * np.median(last[finite]))
    out = np.full(len(per), np.nan)
    for k, p in enumerate(per):
        if p is not None and np.all(np.isfinite(p[keep])):
            out[k] = float(np.mean(p[keep]))
    return out


def _press_loop(sub, r, J, free, order, columns):  # noqa: ANN001, ANN202
    """:func:`_press` for error rows of unequal blocks per configuration (one QR per prefix)."""
    from pinocal.fit.loo import loo_errors_of

    n = len(free)
    N = J[:, n:]
    per = []
    for k in range(n + 1):
        M = np.hstack([N, J[:, [columns[i] for i in range(k)]]])
        e = loo_errors_of(sub, r, M)
        per.append(np.nansum(e**2, axis=1) if np.all(np.isfinite(e)) else None)
    press = _scored(per)

    def step(k: int) -> np.ndarray:
        M = np.hstack([N, J[:, [columns[i] for i in range(k)]]])
        z = np.linalg.lstsq(M, -r, rcond=None)[0]
        dx = np.zeros(sub.size)
        dx[n:] = z[: N.shape[1]]
        dx[[columns[i] for i in range(k)]] = z[N.shape[1] :]
        return dx

    return press, step


def _near_gauge(
    problem: Problem,
    chosen: list[int],
    estimate: dict[int, float],
    noise: NoiseModel,
    tolerance: Tolerance,
) -> dict[str, str]:
    """The chosen parameters that are near-gauge (module docstring), with why: standard errors
    at zero residual at the data's configurations, as :func:`~pinocal.fit.precision.precise`
    judges them, against the pick's linear estimates (as errors from the start)."""
    if not chosen:
        return {}
    from pinocal.fit.precision import _quantity

    free = sorted(chosen)
    sub = consistent_problem(problem).with_free(free)
    C = covariance(sub, sub.x0(), noise).covariance
    se = np.sqrt(np.clip(np.diag(C), 0.0, None))[: len(free)]
    partners = _partners(C, sub.names)
    values = np.array([estimate[i] - problem.p0[i] for i in free])
    limit = limits(tolerance, problem)[free]
    model = problem.error_model
    out = {}
    for j, i in enumerate(free):
        weak = abs(values[j]) < GAUGE_Z * se[j] and se[j] > limit[j]
        if weak or se[j] > BOUND_FACTOR * limit[j]:
            unit = model.units[i]
            out[model.names[i]] = (
                f"near-gauge: standard error {_quantity(se[j], unit)} at this noise{partners(j)}, "
                f"beyond the "
                f"tolerance {_quantity(limit[j], unit)}"
                + (
                    f", and the estimate {_quantity(abs(values[j]), unit)} is within "
                    f"{GAUGE_Z:g} standard errors of zero"
                    if weak
                    else f" by more than {BOUND_FACTOR:g} times"
                )
                + ": not identifiable from these configurations"
            )
    return out
