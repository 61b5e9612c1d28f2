"""Which part of the arm moved: a score (Lagrange multiplier) test per parameter group.

The drift model is the generic 6-D model of the *calibrated* robot (``M_j <- M_j · exp6(delta_j)``
on its corrected placements, the mount included) plus one compliance per joint, at the calibrated
values: a drift is a change of its parameters from there. A group is a few of its directions:

- ``offset <joint>``: the joint's zero (a rotation about its own axis; a prismatic joint's shift);
- ``mount``: the measured frame's 6-D mount (the camera, tool or marker body on the arm);
- ``placement <joint>``: the 6-D placement of the joint on the link before it;
- ``compliance``: every joint's compliance under gravity.

With ``r`` the whitened residual of the check fit (:mod:`pinocal.check.band`), ``G`` a group's
whitened Jacobian with the nuisance projected out, the score statistic

    LM = rᵀ G (Gᵀ G)⁺ Gᵀ r  ~  χ²(rank G)

if the group did not move, and ``-(Gᵀ G)⁺ Gᵀ r`` is the one-step re-fit of the group alone (its
size, with the standard errors ``diag((Gᵀ G)⁺)^½``). Directions whose standard error on these
data exceeds :data:`TOLERANCES` are not testable here and are left out (the first joint's zero,
absorbed by the tracker pose, is one). ``T - LM ~ χ²(dof - rank G)`` says whether the re-fit of
that group alone explains the new data.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import stats

from pinocal.check.band import Whitened
from pinocal.check.folder import CalibratedArm
from pinocal.exceptions import InvalidInput
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.error_models.levels import LevelErrorModel, level_model

#: A direction is testable if the check data determine it better than this [per unit].
TOLERANCES = {"m": 0.01, "rad": 0.01, "rad/(N m)": 1e-3, "m/N": 1e-4}
#: What a change is shown in: (factor, unit) per SI unit.
DISPLAY = {
    "m": (1e3, "mm"),
    "rad": (1e3, "mrad"),
    "rad/(N m)": (1e3, "mrad/(N m)"),
    "m/N": (1e3, "mm/N"),
}


@dataclass(frozen=True)
class Group:
    """A parameter group of the drift model: ``delta = Z u``, u its own parameters.

    Attributes:
        name: ``mount``, ``offset <joint>``, ``placement <joint>``, ``compliance``.
        family: ``mount``, ``offset``, ``placement`` or ``compliance``.
        names: Names of u.
        units: Their units.
        Z: Shape (drift.size, len(u)).
    """

    name: str
    family: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    Z: np.ndarray


@dataclass(frozen=True)
class DriftModel:
    """The drift model at the calibrated arm and its groups (module docstring)."""

    model: ErrorModel
    p: np.ndarray
    groups: tuple[Group, ...]


def drift_model(arm: CalibratedArm) -> DriftModel:
    """The generic model of the calibrated robot, compliance appended, and its groups."""
    model = arm.model
    compliant = isinstance(model, CompliantErrorModel)
    geometric = model.geometric if isinstance(model, CompliantErrorModel) else model
    robot = geometric.apply(arm.p[: geometric.size])
    generic = GenericErrorModel(robot)
    try:
        payload = model.payload if isinstance(model, CompliantErrorModel) else None
        gravity = model.gravity if isinstance(model, CompliantErrorModel) else None
        drift: ErrorModel = CompliantErrorModel(generic, payload, gravity)
    except InvalidInput:  # a joint with more than one DoF: no compliance group
        drift = generic
    p = drift.zeros()
    if compliant and isinstance(drift, CompliantErrorModel):
        p[generic.size :] = arm.p[geometric.size :]
    return DriftModel(drift, p, _groups(drift, generic))


def _groups(drift: ErrorModel, generic: GenericErrorModel) -> tuple[Group, ...]:
    n, groups = drift.size, []
    robot = generic.robot
    offsets = level_model(robot, "offsets")
    assert isinstance(offsets, LevelErrorModel)  # the offsets level is always a reduction
    for k, name in enumerate(offsets.names):
        if not name.endswith(".offset"):
            continue
        Z = np.zeros((n, 1))
        Z[: generic.size, 0] = offsets.T[:, k]
        groups.append(
            Group(f"offset {name[: -len('.offset')]}", "offset", (name,), (offsets.units[k],), Z)
        )
    owners = [*robot.joint_names, f"{robot.camera_frame}_mount"]
    for j, owner in enumerate(owners):
        Z = np.zeros((n, 6))
        Z[6 * j : 6 * j + 6] = np.eye(6)
        is_mount = j == len(owners) - 1
        groups.append(
            Group(
                "mount" if is_mount else f"placement {owner}",
                "mount" if is_mount else "placement",
                generic.names[6 * j : 6 * j + 6],
                generic.units[6 * j : 6 * j + 6],
                Z,
            )
        )
    if isinstance(drift, CompliantErrorModel):
        columns = list(drift.compliance_columns)
        Z = np.zeros((n, len(columns)))
        Z[columns, np.arange(len(columns))] = 1.0
        groups.append(
            Group(
                "compliance",
                "compliance",
                tuple(drift.names[i] for i in columns),
                tuple(drift.units[i] for i in columns),
                Z,
            )
        )
    return tuple(groups)


@dataclass(frozen=True)
class GroupTest:
    """The score test of one group on the check data (module docstring).

    Attributes:
        group: The group's name.
        family: Its family.
        names: Its parameters.
        units: Their units.
        change: The re-fit of the group alone, one value per parameter [SI units].
        standard_errors: Their standard errors [SI units].
        statistic: LM (unitless).
        dof: Testable directions (0: nothing testable here).
        log_p: log of LM's p-value (natural log; -inf when it underflows).
        remaining: T - LM, the statistic after the group's re-fit.
        remaining_dof: dof - rank.
        remaining_p: Its p-value: whether the group's re-fit explains the new data.
        refitted: Whether change and remaining come from the non-linear re-fit of the group
            with the nuisance (:func:`refit`), not the one linear step.
    """

    group: str
    family: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    change: tuple[float, ...]
    standard_errors: tuple[float, ...]
    statistic: float
    dof: int
    log_p: float
    remaining: float
    remaining_dof: int
    remaining_p: float
    refitted: bool = False

    @property
    def p_value(self) -> float:
        """LM's p-value."""
        return float(np.exp(self.log_p))

    def explains(self, level: float) -> bool:
        """Whether the group's re-fit alone leaves a residual the noise explains at ``level``."""
        return self.dof > 0 and self.remaining_p >= level

    def change_words(self) -> str:
        """``elbow_joint.offset +0.512 ± 0.061 mrad`` (each parameter beyond 1 SE, else all)."""
        parts = []
        for name, unit, value, se in zip(
            self.names, self.units, self.change, self.standard_errors, strict=True
        ):
            factor, shown = DISPLAY.get(unit, (1.0, unit))
            parts.append(f"{name} {factor * value:+.3g} ± {factor * se:.2g} {shown}")
        return ", ".join(parts)

    def as_dict(self) -> dict:
        """The record of the test."""
        out = dict(self.__dict__)
        out["p_value"] = self.p_value
        out["log_p"] = self.log_p if np.isfinite(self.log_p) else None
        return out


def score_tests(fit: Whitened, drift: DriftModel) -> tuple[GroupTest, ...]:
    """The score test of every group on the check fit ``fit`` (module docstring)."""
    _, J = fit.problem.residuals_and_jacobian(fit.x)
    J = J[:, : drift.model.size]
    A = fit.nuisance_columns
    total, dof = fit.statistic, fit.dof
    out = []
    for group in drift.groups:
        G = fit.whiten(J @ group.Z)
        if A.size:
            G = G - A @ np.linalg.lstsq(A, G, rcond=None)[0]
        tol = np.array([TOLERANCES.get(u, 0.01) for u in group.units])
        U, s, Vt = np.linalg.svd(G * tol, full_matrices=False)
        keep = s > 1.0
        k = int(keep.sum())
        Uk, sk, Vk = U[:, keep], s[keep], Vt[keep]
        projection = Uk.T @ fit.r
        lm = float(projection @ projection)
        change = -tol * (Vk.T @ (projection / sk)) if k else np.zeros(len(tol))
        cov = (Vk.T / sk**2) @ Vk * np.outer(tol, tol) if k else np.zeros((len(tol),) * 2)
        log_p = float(stats.chi2.logsf(lm, k)) if k else 0.0
        remaining, remaining_dof = max(total - lm, 0.0), dof - k
        out.append(
            GroupTest(
                group.name,
                group.family,
                group.names,
                group.units,
                tuple(float(v) for v in change),
                tuple(float(v) for v in np.sqrt(np.clip(np.diag(cov), 0, None))),
                lm,
                k,
                log_p,
                remaining,
                remaining_dof,
                float(stats.chi2.sf(remaining, remaining_dof)) if remaining_dof > 0 else 1.0,
            )
        )
    return tuple(out)


def likeliest(tests: tuple[GroupTest, ...], statistic: float) -> GroupTest | None:
    """The group the data point to most, None if nothing is testable: among the groups
    re-fitted non-linearly, the smallest p-value of their likelihood ratio ``T - T_g`` (χ² with
    the group's dof; one direction that explains as much as six is the likelier); without
    re-fits, the smallest p-value of the score test (the same to first order)."""
    testable = [t for t in tests if t.dof > 0]
    refitted = [t for t in testable if t.refitted]
    if refitted:
        return min(
            refitted,
            key=lambda t: (
                float(stats.chi2.logsf(max(statistic - t.remaining, 0.0), t.dof)),
                t.log_p,
            ),
        )
    if not testable:
        return None
    return min(testable, key=lambda t: (t.log_p, -t.statistic / t.dof))


def parameter_indices(group: Group) -> tuple[int, ...] | None:
    """The drift-model indices of a group whose parameters are single drift parameters (the
    mount, a placement, the compliance, an offset about a frame axis); None otherwise."""
    out = []
    for column in group.Z.T:
        nonzero = np.flatnonzero(np.abs(column) > 1e-12)
        if len(nonzero) != 1 or abs(column[nonzero[0]] - 1.0) > 1e-12:
            return None
        out.append(int(nonzero[0]))
    return tuple(out)


def refit(
    test: GroupTest,
    group: Group,
    arm: CalibratedArm,
    drift: DriftModel,
    measurements: object,
    base: Whitened,
) -> GroupTest:
    """``test`` with the non-linear re-fit of its group and the nuisance (the one linear step
    of the score test is exact only for a small change): its change, standard errors and the
    statistic left (``test`` unchanged if the group is not a set of drift parameters)."""
    from pinocal.check.band import fit_nuisance

    indices = parameter_indices(group)
    if indices is None or test.dof == 0:
        return test
    start = drift.p.copy()
    nuisance: np.ndarray | None = base.x[drift.model.size :]
    if group.family == "mount":  # a frame changed by tens of degrees: start from hand-eye
        from pinocal.workflows.pipeline import start_parameters

        hand_eye = start_parameters(drift.model, measurements, arm.observation, "hand-eye")  # type: ignore[arg-type]
        start[list(indices)] += hand_eye[list(indices)]
        nuisance = None  # the frame moves with the mount: the consensus start again
    fit = fit_nuisance(arm, drift.model, start, measurements, indices, base.gross, nuisance)  # type: ignore[arg-type]
    n = len(indices)
    errors = np.sqrt(np.clip(np.diag(np.linalg.pinv(fit.A.T @ fit.A))[:n], 0, None))
    remaining, dof = fit.statistic, fit.dof
    return dataclasses.replace(
        test,
        change=tuple(float(v) for v in fit.x[list(indices)] - drift.p[list(indices)]),
        standard_errors=tuple(float(v) for v in errors),
        remaining=remaining,
        remaining_dof=dof,
        remaining_p=float(stats.chi2.sf(remaining, dof)) if dof > 0 else 1.0,
        refitted=True,
    )
