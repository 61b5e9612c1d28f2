"""Which joint compliances a fit estimates, and which it holds: compliance is physical.

A joint gives way to its load, ``c_j >= 0`` (:mod:`pinocal.model.error_models.compliance`). A
negative estimate is noise or a model error (a spring balancer, a wrong inertia in the URDF,
backlash), never a value to compensate with; and ``c_j`` is seen only through ``c_j τ_j(q)``,
so where τ_j varies little over the data (a wrist under a light tool) any value it takes absorbs
geometry. Three rules follow, each said in the record with its reason:

1. **Seen above the noise** (:func:`visible`, before the fit). A joint's largest plausible
   compliance is :data:`DEFLECTION_AT_EFFORT` at its URDF effort limit (a generous bound: a
   joint whose gearbox gave 0.5 rad at its rated torque would be absurdly soft; without an
   effort limit, at its largest gravity torque over the data). Its compliance is estimated only
   if the data would determine that value to :data:`SIGNIFICANCE` standard errors, with every other
   parameter estimated alongside it (the marginal SE at the data's configurations and noise):
   the span of τ_j over the data times the lever arm to the measured frame, against the noise.
2. **The bound** ``c >= 0`` (:func:`held`, after the fit; ``--compliance signed`` lifts it for an
   arm with a spring balancer, whose balanced joint may move against gravity): a negative
   estimate is held at 0 and the fit made again, an active-set solution of the bounded least
   squares; the record says the bound is active.
3. **Below 2 SE, held**: an estimate within :data:`SIGNIFICANCE` standard errors of 0 is held at
   0 (not compensated with) and the fit made again; the record says so.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pinocal.fit.identifiability import consistent_problem
from pinocal.fit.precision import Precision
from pinocal.fit.problem import Problem
from pinocal.fit.robust import RobustFit, RobustOptions, robust_calibrate
from pinocal.fit.uncertainty import Uncertainty, covariance
from pinocal.model.chain import PRISMATIC_JOINTS
from pinocal.model.error_models.compliance import SUFFIX, CompliantErrorModel
from pinocal.observations.noise import NoiseModel

#: Largest deflection of a joint at its effort limit that the gate allows for: 0.5 rad for a
#: revolute joint, 50 mm for a prismatic one. Far beyond a real joint (harmonic drives and
#: cycloid gears give a few mrad at their rated torque, torque-sensing joints tens of mrad), so
#: that it drops only what no joint could show; ``simulate --compliance-scale`` gives every
#: joint the same deflection, up to 0.4 rad at a UR5 wrist's 28 N m.
DEFLECTION_AT_EFFORT = {"revolute": 0.5, "prismatic": 0.05}
#: Standard errors an estimate (or a plausible value, before the fit) must reach to be used.
SIGNIFICANCE = 2.0


@dataclass(frozen=True)
class JointLoad:
    """What the data show of one joint's compliance.

    Attributes:
        joint: The joint's name.
        unit: ``rad/(N m)`` or ``m/N``.
        plausible: The largest plausible compliance [unit] (:data:`DEFLECTION_AT_EFFORT`).
        effort: The URDF effort limit [N m or N], None without one.
        span: Range of the joint's gravity torque over the data [N m or N].
        lever: Largest distance of the measured frame from the joint's axis [m] (0: prismatic).
        motion: How far the plausible compliance would move the measured frame over the data,
            its range [m].
    """

    joint: str
    unit: str
    plausible: float
    effort: float | None
    span: float
    lever: float
    motion: float

    def words(self, standard_error: float) -> str:
        """Why the compliance is not estimated, for the record."""
        unit = "N" if self.unit == "m/N" else "N m"
        effort = "" if self.effort is None else f" at its effort limit {self.effort:.3g} {unit}"
        return (
            f"its gravity torque spans {self.span:.3g} {unit} "
            f"over the data (lever arm up to {self.lever:.3g} m): a compliance as large as is "
            f"plausible ({self.plausible:.2g} {self.unit}, a deflection of "
            f"{_deflection(self.unit)}{effort}) would move the measured frame by "
            f"{1e3 * self.motion:.3g} mm, {self.plausible / standard_error:.2g} standard errors "
            f"at this noise (needed: {SIGNIFICANCE:g}): not seen above the noise, not estimated"
        )


def _deflection(unit: str) -> str:
    if unit == "m/N":
        return f"{1e3 * DEFLECTION_AT_EFFORT['prismatic']:g} mm"
    return f"{DEFLECTION_AT_EFFORT['revolute']:g} rad"


def loads(problem: Problem) -> dict[int, JointLoad]:
    """{compliance parameter index: its :class:`JointLoad`} of a compliant problem."""
    model = problem.error_model
    if not isinstance(model, CompliantErrorModel):
        return {}
    robot, qs = model.robot, problem.measurements.qs
    torques = model.gravity_torques(qs)
    _, J = problem.kinematics.poses_and_jacobians(model.zeros(), qs, model.compliance_columns)
    out = {}
    joints = zip(model.compliance_columns, robot.model.joints[1:], strict=True)
    for k, (i, jmodel) in enumerate(joints):
        v = jmodel.idx_v
        prismatic = jmodel.shortname() in PRISMATIC_JOINTS
        tau = torques[:, v]
        effort = float(robot.model.effortLimit[v])
        known = bool(np.isfinite(effort) and effort > 0)
        scale = max(effort if known else float(np.abs(tau).max(initial=0.0)), 1e-12)
        plausible = DEFLECTION_AT_EFFORT["prismatic" if prismatic else "revolute"] / scale
        with np.errstate(divide="ignore", invalid="ignore"):  # the column is J_q τ: J_q = it / τ
            per_unit = np.where(np.abs(tau)[:, None] > 0, J[:, :3, k] / tau[:, None], 0.0)
        lever = 0.0 if prismatic else float(np.linalg.norm(per_unit, axis=1).max(initial=0.0))
        moved = plausible * J[:, :3, k]
        motion = float(np.linalg.norm(moved - moved.mean(axis=0), axis=1).max(initial=0.0))
        out[i] = JointLoad(
            model.names[i][: -len(SUFFIX)],
            model.units[i],
            plausible,
            effort if known else None,
            float(np.ptp(tau)) if len(tau) else 0.0,
            lever,
            motion,
        )
    return out


def visible(
    problem: Problem, free: Sequence[int], noise: NoiseModel
) -> tuple[tuple[int, ...], dict[str, str]]:
    """``free`` less the compliances the data would not see above the noise (rule 1), and why.

    One at a time, the compliance whose plausible value is the fewest standard errors is
    dropped, until every kept one reaches :data:`SIGNIFICANCE` (a joint's SE falls when a
    weaker partner goes).

    Args:
        problem: The calibration problem (any data: judged at zero residual at its
            configurations, with its prior).
        free: The parameters the fit would estimate.
        noise: The sensor noise.
    """
    joints = loads(problem)
    kept = sorted(int(i) for i in free)
    if not any(i in joints for i in kept):
        return tuple(kept), {}
    consistent = consistent_problem(problem, prior=True)
    reasons = {}
    while any(i in joints for i in kept):
        sub = consistent.with_free(kept)
        se = covariance(sub, sub.x0(), noise).standard_errors[: len(kept)]
        ratio = {
            k: joints[i].plausible / max(float(se[k]), 1e-300)
            for k, i in enumerate(kept)
            if i in joints
        }
        worst = min(ratio, key=ratio.__getitem__)
        if ratio[worst] >= SIGNIFICANCE:
            break
        i = kept.pop(worst)
        reasons[problem.error_model.names[i]] = joints[i].words(float(se[worst]))
    return tuple(kept), reasons


def held(
    problem: Problem, x: np.ndarray, uncertainty: Uncertainty, signed: bool = False
) -> dict[str, str]:
    """The estimated compliances to hold at 0 (rules 2 and 3): ``{name: why}``.

    Args:
        problem: The fitted problem.
        x: Its solution.
        uncertainty: Its covariance (the standard errors).
        signed: Whether a negative compliance is allowed (``--compliance signed``).
    """
    model = problem.error_model
    if not isinstance(model, CompliantErrorModel):
        return {}
    columns = set(model.compliance_columns)
    values, errors = problem.parameters(x), uncertainty.standard_errors
    out = {}
    for k, i in enumerate(problem.free):
        if i not in columns:
            continue
        c, se, unit = float(values[i]), float(errors[k]), model.units[i]
        estimate = f"estimate {c:.3g} ± {se:.2g} {unit}"
        if c < 0 and not signed:
            out[model.names[i]] = (
                f"{estimate} is negative: a joint gives way to its load (c >= 0), so it is held "
                "at 0, the bound active (a spring balancer, a wrong inertia in the URDF or "
                "backlash gives such an estimate; --compliance signed for an arm with a "
                "spring balancer)"
            )
        elif not abs(c) >= SIGNIFICANCE * se:
            out[model.names[i]] = (
                f"{estimate} is under {SIGNIFICANCE:g} standard errors from 0: held at 0, not "
                "compensated with"
            )
    return out


def words(reasons: dict[str, str]) -> str:
    """The joints held or not estimated, in one line for the log."""
    return ", ".join(name[: -len(SUFFIX)] for name in reasons)


def dropping(precision: Precision, problem: Problem, reasons: dict[str, str]) -> Precision:
    """``precision`` with the compliances ``reasons`` names held (dropped), each for its reason."""
    if not reasons:
        return precision
    names = problem.error_model.names
    drop = [names.index(name) for name in reasons]
    return dataclasses.replace(
        precision,
        free=tuple(i for i in precision.free if i not in drop),
        dropped=precision.dropped + tuple(drop),
        reasons={**precision.reasons, **reasons},
    )


def physical_fit(
    problem: Problem,
    free: Sequence[int],
    noise: NoiseModel,
    robust: RobustOptions,
    signed: bool = False,
    rigid: bool = True,
) -> tuple[RobustFit | None, dict[str, str]]:
    """The LM fit of ``problem`` on ``free`` under the three rules (the model ladder's fits, as
    ``calibrate`` makes them): the compliances not seen dropped, then fitted again while any
    estimate is negative or under 2 SE. Returns the fit and {held name: why}; the fit is None
    (not made) when ``rigid`` is False and no compliance is left to estimate."""
    kept, reasons = visible(problem, free, noise)
    compliant = isinstance(problem.error_model, CompliantErrorModel)
    while True:
        if compliant and not rigid and not _estimates_compliance(problem, kept):
            return None, reasons
        fitted = robust_calibrate(problem.with_free(kept), noise, robust, "lm")
        if not compliant:
            return fitted, reasons
        x = fitted.result.x
        hold = held(fitted.problem, x, covariance(fitted.problem, x, noise), signed)
        if not hold:
            return fitted, reasons
        reasons.update(hold)
        names = problem.error_model.names
        kept = tuple(i for i in kept if names[i] not in hold)


def _estimates_compliance(problem: Problem, free: Sequence[int]) -> bool:
    columns = set(problem.error_model.compliance_columns)  # type: ignore[attr-defined]
    return any(i in columns for i in free)


def urdf_alone(problem: Problem, x: np.ndarray) -> dict | None:
    """How far the corrected URDF alone (the fitted geometry, no deflection) is from the training
    data, against the fit with the compliance applied: ``{"urdf_alone": {...}, "with_compliance":
    {...}}``, each RMS position [mm] (and orientation [mrad] for pose kinds) of the errors; None
    for a geometric model or a fit that estimates no compliance (every c at 0)."""
    model = problem.error_model
    if not isinstance(model, CompliantErrorModel):
        return None
    columns = [k for k, i in enumerate(problem.free) if i in set(model.compliance_columns)]
    if not columns:
        return None
    rigid = np.array(x, dtype=float)
    rigid[columns] = 0.0  # p0 of a compliance is 0: the geometry alone
    unweighted = problem.with_row_weights(None)
    return {"urdf_alone": _rms(unweighted, rigid), "with_compliance": _rms(unweighted, x)}


def _rms(problem: Problem, x: np.ndarray) -> dict[str, float]:
    e = problem.errors(x)
    angular = np.asarray(problem.kind.angular, dtype=bool)
    out = {"position_rms_mm": 1e3 * float(np.sqrt(np.mean(np.sum(e[:, ~angular] ** 2, axis=1))))}
    if angular.any():
        rad = float(np.sqrt(np.mean(np.sum(e[:, angular] ** 2, axis=1))))
        out["orientation_rms_mrad"] = 1e3 * rad
    return out


def urdf_alone_words(block: dict) -> str | None:
    """The summary's and the report's sentence on the URDF alone (:func:`urdf_alone`)."""
    fit = block.get("fit")
    if not fit:
        return None
    alone, bent = fit["urdf_alone"], fit["with_compliance"]

    def text(stats: dict) -> str:
        mrad = stats.get("orientation_rms_mrad")
        return f"{stats['position_rms_mm']:.3g} mm" + ("" if mrad is None else f", {mrad:.3g} mrad")

    return (
        f"the corrected URDF alone is {text(alone)} RMS off its training data; {text(bent)} "
        "with the compliance applied: use `pinocal compensate` (commands) or "
        "`pinocal.compliance.predict_poses` (poses) to reach that figure"
    )
