"""A short, safe check set most sensitive to the likely drifts: ``plan --for check``.

The likely drifts of a calibrated arm are a bumped mount of the measured frame and a moved joint
zero (:mod:`pinocal.check.drift`'s ``mount`` and ``offset <joint>`` groups). A check set S of
configurations (drawn from ``plan``'s pool of safe, visible candidates,
:func:`pinocal.plan.candidates.candidate_pool`) detects a drift ``delta`` of group g with the
power of its score test: non-central χ² with ``rank`` degrees of freedom and non-centrality

    lambda_g(S) = deltaᵀ F_g(S) delta,    F_g = M_gg - M_gx M_xx⁻¹ M_xg,

``M(S) = Σ_k G_kᵀ G_k`` the whitened information of the group's and the nuisance's columns
(:func:`pinocal.plan.information.raw_blocks`). For the 6-D mount its worst axis counts (the
smallest diagonal entry of ``D F D``, D the drift sizes). The plan maximises the smallest
``lambda_g / lambda*_g`` over the groups, ``lambda*_g`` the non-centrality that gives 95 % power
at the check's threshold (``alpha / 2K``): greedily, then by exchanges. Groups the fixed frame
absorbs on every candidate (the first joint's zero) are left out and named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from pinocal.exceptions import InvalidInput
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.error_models.levels import LevelErrorModel, level_model
from pinocal.model.robot import Robot
from pinocal.observations import Nuisance
from pinocal.simulation.camera import NoiseModel

MOUNT_MM, MOUNT_DEG, OFFSET_MRAD = 1.0, 0.2, 0.5  # the drifts planned for (issue 29)
POWER = 0.95
EXCHANGE_PASSES = 2


@dataclass(frozen=True)
class CheckPlan:
    """A check set and what it is predicted to detect.

    Attributes:
        qs: The configurations, shape (n, nq), in visiting order.
        groups: The groups planned for.
        power: Predicted power of each group's score test at its drift size.
        power_random: The same for n random candidates of the pool.
        left_out: Groups no candidate can test (absorbed by the fixed frame).
        level: The check's false-alarm level alpha; group_p its per-group threshold.
        group_p: alpha / 2K.
    """

    qs: np.ndarray
    groups: tuple[str, ...]
    power: tuple[float, ...]
    power_random: tuple[float, ...]
    left_out: tuple[str, ...]
    level: float
    group_p: float

    def as_dict(self) -> dict:
        """The record of the plan (plan.json)."""
        return {
            "for": "check",
            "n_poses": len(self.qs),
            "drifts": {"mount_mm": MOUNT_MM, "mount_deg": MOUNT_DEG, "offset_mrad": OFFSET_MRAD},
            "level": self.level,
            "group_p": self.group_p,
            "power": dict(zip(self.groups, self.power, strict=True)),
            "power_random": dict(zip(self.groups, self.power_random, strict=True)),
            "left_out": list(self.left_out),
        }

    def words(self) -> str:
        """The summary ``plan --for check`` prints."""
        worst = int(np.argmin(self.power))
        worst_random = int(np.argmin(self.power_random))
        lines = [
            f"check plan: {len(self.qs)} configurations, most sensitive to a mount bump of "
            f"{MOUNT_MM:g} mm / {MOUNT_DEG:g} deg and a joint zero moved {OFFSET_MRAD:g} mrad "
            f"(score tests at p < {self.group_p:.2g}, alpha {self.level:g})",
            f"predicted power: worst {self.groups[worst]} {self.power[worst]:.3f}, "
            f"mean {np.mean(self.power):.3f}; {len(self.qs)} random safe candidates: worst "
            f"{self.groups[worst_random]} {self.power_random[worst_random]:.3f}",
        ]
        if self.left_out:
            lines.append(
                "not testable by any check of this kind (absorbed by the fixed frame): "
                + ", ".join(self.left_out)
            )
        return "\n".join(lines)


def needed_noncentrality(dof: int, p: float, power: float = POWER) -> float:
    """The non-centrality at which a χ²(dof) test at level p has ``power``."""
    critical = stats.chi2.isf(p, dof)

    def gap(lam: float) -> float:
        return float(stats.ncx2.sf(critical, dof, lam)) - power

    return float(optimize.brentq(gap, 1e-9, 1e4))


def plan_check(
    robot: Robot,
    observation: str,
    pool: np.ndarray,
    nuisance: Nuisance,
    noise: NoiseModel,
    n: int,
    rng: np.random.Generator,
    level: float = 0.01,
) -> CheckPlan:
    """Choose n of the candidate configurations ``pool`` (module docstring).

    Args:
        robot: The (calibrated) arm.
        observation: The check's observation kind.
        pool: Safe, visible candidate configurations, shape (C, nq).
        nuisance: The fixed frame (and markers).
        noise: The sensor noise (after averaging the check's repetitions).
        n: Configurations to choose.
        rng: Random generator (the random comparison set).
        level: The check's alpha.

    Raises:
        InvalidInput: n out of range.
    """
    from pinocal.plan.information import raw_blocks

    if not 2 <= n <= len(pool):
        raise InvalidInput(f"--n-poses must be between 2 and the pool's {len(pool)}, got {n}")
    generic = GenericErrorModel(robot)
    names, Z, sizes = _planned_groups(robot, generic)
    G, _, _ = raw_blocks(generic, observation, pool, nuisance, noise)
    B = np.concatenate([G[:, :, : generic.size] @ Z, G[:, :, generic.size :]], axis=2)
    K = 2 * len(robot.joint_names) + 2  # the check's groups: offsets, placements, mount, compliance
    group_p = level / (2 * K)
    spans = _spans(names, len(robot.joint_names))
    targets = [needed_noncentrality(6 if name == "mount" else 1, group_p) for name in names]
    everything = _noncentralities(_information(B, np.arange(len(pool)))[None], spans, sizes)[0]
    keep = everything > 1e-3 * np.array(targets)  # the whole pool cannot test the others
    left_out = tuple(name for name, k in zip(names, keep, strict=True) if not k)
    chosen = _greedy(B, n, spans, sizes, np.array(targets), keep)
    chosen = _exchange(B, chosen, spans, sizes, np.array(targets), keep)
    from pinocal.plan.tour import tour

    order = chosen[tour(robot, pool[chosen])]
    randoms = rng.choice(len(pool), n, replace=False)
    kept = [name for name, k in zip(names, keep, strict=True) if k]
    return CheckPlan(
        pool[order],
        tuple(kept),
        _powers(B, order, spans, sizes, targets, keep, group_p, names),
        _powers(B, randoms, spans, sizes, targets, keep, group_p, names),
        left_out,
        level,
        group_p,
    )


def _planned_groups(
    robot: Robot, generic: GenericErrorModel
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Names, the column map Z (generic.size, 6 + n_joints) and the drift size of each column."""
    offsets = level_model(robot, "offsets")
    assert isinstance(offsets, LevelErrorModel)
    mount = np.zeros((generic.size, 6))
    mount[-6:] = np.eye(6)
    columns, names = [mount], ["mount"]
    for k, name in enumerate(offsets.names):
        if name.endswith(".offset"):
            columns.append(offsets.T[:, [k]])
            names.append(f"offset {name[: -len('.offset')]}")
    sizes = np.r_[
        [MOUNT_MM * 1e-3] * 3, [np.deg2rad(MOUNT_DEG)] * 3, [OFFSET_MRAD * 1e-3] * (len(names) - 1)
    ]
    return names, np.hstack(columns), sizes


def _spans(names: list[str], n_joints: int) -> list[slice]:
    return [slice(0, 6)] + [slice(6 + j, 7 + j) for j in range(len(names) - 1)]


def _information(B: np.ndarray, index: np.ndarray) -> np.ndarray:
    Bs = B[index]
    return np.einsum("krd,kre->de", Bs, Bs)


def _noncentralities(M: np.ndarray, spans: list[slice], sizes: np.ndarray) -> np.ndarray:
    """The worst non-centrality of each group for a stack of informations M (P, d, d)."""
    g = sizes.size
    Mgg, Mgx, Mxx = M[:, :g, :g], M[:, :g, g:], M[:, g:, g:]
    ridge = 1e-9 * np.trace(Mxx, axis1=1, axis2=2)[:, None, None] * np.eye(Mxx.shape[1])
    F = Mgg - Mgx @ np.linalg.solve(Mxx + ridge, np.swapaxes(Mgx, 1, 2))
    F = F * np.outer(sizes, sizes)
    out = np.empty((len(M), len(spans)))
    for j, span in enumerate(spans):
        block = F[:, span, span]
        out[:, j] = np.min(np.diagonal(block, axis1=1, axis2=2), axis=1)  # worst axis
    return np.clip(out, 0.0, None)


def _score(M: np.ndarray, spans, sizes, targets, keep) -> np.ndarray:  # noqa: ANN001
    """The worst group's lambda / lambda*, plus a small concave sum over all groups (it
    separates sets whose worst group ties, e.g. at the first configurations, where the fixed
    frame absorbs everything)."""
    ratio = _noncentralities(M, spans, sizes)[:, keep] / targets[keep]
    return np.min(ratio, axis=1) + 1e-3 * np.sum(np.log(ratio + 1e-2), axis=1)


def _greedy(B, n, spans, sizes, targets, keep) -> np.ndarray:  # noqa: ANN001
    d = B.shape[2]
    M = 1e-12 * np.eye(d)
    chosen: list[int] = []
    single = np.einsum("krd,kre->kde", B, B)
    for _ in range(n):
        scores = _score(M[None] + single, spans, sizes, targets, keep)
        scores[chosen] = -np.inf
        best = int(np.argmax(scores))
        chosen.append(best)
        M = M + single[best]
    return np.array(chosen)


def _exchange(B, chosen, spans, sizes, targets, keep) -> np.ndarray:  # noqa: ANN001
    single = np.einsum("krd,kre->kde", B, B)
    chosen = chosen.copy()
    M = single[chosen].sum(axis=0)
    current = _score(M[None], spans, sizes, targets, keep)[0]
    for _ in range(EXCHANGE_PASSES):
        improved = False
        for i in range(len(chosen)):
            without = M - single[chosen[i]]
            scores = _score(without[None] + single, spans, sizes, targets, keep)
            scores[chosen] = -np.inf
            best = int(np.argmax(scores))
            if scores[best] > current * (1 + 1e-9):
                M, current = without + single[best], scores[best]
                chosen[i], improved = best, True
        if not improved:
            break
    return chosen


def _powers(B, index, spans, sizes, targets, keep, group_p, names) -> tuple[float, ...]:  # noqa: ANN001
    lam = _noncentralities(_information(B, np.asarray(index))[None], spans, sizes)[0]
    out = []
    for j, name in enumerate(names):
        if not keep[j]:
            continue
        dof = 6 if name == "mount" else 1
        out.append(float(stats.ncx2.sf(stats.chi2.isf(group_p, dof), dof, lam[j])))
    return tuple(out)


def plan_check_set(
    robot: Robot,
    setup: object,
    n: int,
    rng: np.random.Generator,
    n_candidates: int = 2000,
    noise: NoiseModel = NoiseModel(),
    level: float = 0.01,
) -> CheckPlan:
    """Sample ``plan``'s pool of safe configurations that see the fixed frame of ``setup``
    (:class:`pinocal.plan.candidates.Setup`), then choose the check set (:func:`plan_check`)."""
    from pinocal.plan.candidates import Setup, candidate_pool
    from pinocal.plan.information import fixed_frame
    from pinocal.plan.self_collision import collision_checker

    assert isinstance(setup, Setup)
    checker = collision_checker(robot, setup, rng)
    pool = candidate_pool(
        robot, setup, n_candidates, rng, checker, seeds=max(50, n_candidates // 10)
    )
    points = setup.markers if setup.observation == "point-in-tracker" else None
    nuisance = fixed_frame(setup.oMt, points)
    return plan_check(robot, setup.observation, pool.qs, nuisance, noise, n, rng, level)
