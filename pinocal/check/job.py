"""The check job: new data against a calibration, a verdict, the likeliest cause, the log.

Decision, at the level ``alpha`` (default 0.01) split in two halves: *drifted* if the χ² test of
the whole residual rejects at ``alpha/2`` (:mod:`pinocal.check.band`), or if the score test of
any of the K testable groups rejects at ``alpha/(2K)`` (:mod:`pinocal.check.drift`, Bonferroni);
so an arm that is still as calibrated is called drifted with probability at most ``alpha`` (to
first order, with the noise the calibration used). The group tests have the power against the
likely drifts (a 1-direction offset is diluted in the χ² test's 40-odd degrees of freedom).
"""

from __future__ import annotations

import datetime
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from pinocal.check.band import (
    GROSS_UNITS,
    PoseBand,
    check_size,
    fit_nuisance,
    nominal_errors,
    pose_bands,
)
from pinocal.check.drift import (
    DriftModel,
    GroupTest,
    drift_model,
    likeliest,
    refit,
    score_tests,
)
from pinocal.check.folder import CalibratedArm, load_calibration_folder
from pinocal.exceptions import InvalidInput
from pinocal.fit.goodness import configuration_ids
from pinocal.observations.measurements import Measurements, PointMeasurements

log = logging.getLogger(__name__)

VALID, DRIFTED = "still valid", "drifted"
EXIT_CODES = {VALID: 0, DRIFTED: 1}
REFITS = 3  # the strongest groups (and the mount) re-fitted non-linearly when drifted


@dataclass(frozen=True)
class CheckOptions:
    """What ``pinocal check`` is asked.

    Attributes:
        folder: The output folder of ``pinocal calibrate``.
        data: The new measurement file (the calibration's observation kind).
        level: The false-alarm probability ``alpha`` of the verdict (0 < alpha < 1).
        log: Append the result to ``folder/checks.jsonl``.
        report: Write the history page ``folder/checks.html`` (with ``log``).
        date: The date to log (UTC ISO 8601); None for now.
    """

    folder: Path
    data: Path
    level: float = 0.01
    log: bool = True
    report: bool = True
    date: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "folder", Path(self.folder))
        object.__setattr__(self, "data", Path(self.data))
        if not 0.0 < float(self.level) < 1.0:
            raise InvalidInput(f"level must be a probability in (0, 1), got {self.level}")


@dataclass(frozen=True)
class Thresholds:
    """The stated thresholds of the verdict.

    Attributes:
        level: alpha, the false-alarm probability.
        chi2: The χ² statistic above which the whole residual says drifted.
        dof: Its degrees of freedom.
        group_p: A group's score-test p-value below which it says drifted (alpha / 2K).
        n_groups: K, the testable groups.
    """

    level: float
    chi2: float
    dof: int
    group_p: float
    n_groups: int


@dataclass(frozen=True)
class CheckResult:
    """One check (module docstring).

    Attributes:
        verdict: ``still valid`` or ``drifted``.
        data: The file checked (or a description of in-memory data).
        date: UTC ISO 8601.
        poses: Each configuration against its band.
        statistic: T, the χ² statistic of the whole residual.
        dof: Its degrees of freedom.
        p_value: Its p-value.
        thresholds: The thresholds.
        tests: The score test of every group.
        cause: The likeliest group when drifted (None when still valid, or when only gross
            errors say drifted).
        noise: The sensor noise the band assumes, words.
        observation: The kind.
        gross: Pose ids of the configurations left out as gross errors (each one alone says
            drifted: beyond :data:`pinocal.check.band.GROSS_UNITS` noise units).
    """

    verdict: str
    data: str
    date: str
    poses: tuple[PoseBand, ...]
    statistic: float
    dof: int
    p_value: float
    thresholds: Thresholds
    tests: tuple[GroupTest, ...]
    cause: GroupTest | None
    noise: str
    observation: str
    gross: tuple[int, ...] = ()
    extra: dict = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """``pinocal check``'s exit code: 0 still valid, 1 drifted."""
        return EXIT_CODES[self.verdict]

    @property
    def drifted(self) -> bool:
        """Whether the verdict is drifted."""
        return self.verdict == DRIFTED

    def figures(self) -> dict:
        """RMS over the poses (the gross errors left out): errors, band, nominal [mm, mrad]."""

        def rms(values: list[float | None]) -> float | None:
            kept = [v for v in values if v is not None]
            return float(np.sqrt(np.mean(np.square(kept)))) if kept else None

        kept = [p for p in self.poses if not p.gross]
        return {
            "position_rms_mm": rms([p.position_mm for p in kept]),
            "band_position_rms_mm": rms([p.band_position_mm for p in kept]),
            "nominal_position_rms_mm": rms([p.nominal_position_mm for p in kept]),
            "angle_rms_mrad": rms([p.angle_mrad for p in kept]),
            "band_angle_rms_mrad": rms([p.band_angle_mrad for p in kept]),
            "nominal_angle_rms_mrad": rms([p.nominal_angle_mrad for p in kept]),
        }

    def log_entry(self) -> dict:
        """The line of ``checks.jsonl``."""
        cause = None
        if self.cause is not None:
            cause = {
                "group": self.cause.group,
                "change": self.cause.change_words(),
                "p_value": self.cause.p_value,
                "explains": self.cause.explains(self.thresholds.level),
            }
        return {
            "date": self.date,
            "data": self.data,
            "n_poses": len(self.poses),
            **self.figures(),
            "chi2": self.statistic,
            "dof": self.dof,
            "p_value": self.p_value,
            "threshold_chi2": self.thresholds.chi2,
            "threshold_group_p": self.thresholds.group_p,
            "level": self.thresholds.level,
            "verdict": self.verdict,
            "cause": cause,
            "gross": list(self.gross),
        }

    def as_dict(self) -> dict:
        """Everything, for ``--out`` (JSON)."""
        return {
            **self.log_entry(),
            "observation": self.observation,
            "noise": self.noise,
            "thresholds": dict(self.thresholds.__dict__),
            "poses": [p.as_dict() for p in self.poses],
            "tests": [t.as_dict() for t in self.tests],
            **self.extra,
        }

    def words(self) -> str:
        """What ``pinocal check`` prints."""
        return "\n".join(summary_lines(self))


def check_measurements(
    arm: CalibratedArm,
    measurements: Measurements | PointMeasurements,
    level: float = 0.01,
    data: str = "in memory",
    date: str | None = None,
    drift: DriftModel | None = None,
) -> CheckResult:
    """Check ``measurements`` (the calibration's kind) against ``arm`` (module docstring).

    Args:
        arm: The calibration.
        measurements: The new data.
        level: alpha, the false-alarm probability.
        data: What to call the data in the result.
        date: UTC ISO 8601 date (None: now).
        drift: The drift model of ``arm`` (:func:`pinocal.check.drift.drift_model`), to reuse
            across many checks; None builds it.

    Raises:
        InvalidInput: Too few data, or data of another robot.
    """
    check_size(arm, measurements)
    drift = drift_model(arm) if drift is None else drift
    fit = fit_nuisance(arm, drift.model, drift.p, measurements)
    ids = configuration_ids(fit.problem)
    poses = pose_bands(fit, nominal_errors(arm, measurements), ids)
    tests = score_tests(fit, drift)
    testable = [t for t in tests if t.dof > 0]
    K = max(len(testable), 1)
    thresholds = Thresholds(
        level, float(stats.chi2.isf(level / 2, fit.dof)), fit.dof, level / (2 * K), len(testable)
    )
    T = fit.statistic
    p_value = float(stats.chi2.sf(T, fit.dof))
    group_alarm = any(t.log_p < np.log(thresholds.group_p) for t in testable)
    moved = p_value < level / 2 or group_alarm  # beyond the gross rows, something moved
    drifted = moved or bool(fit.gross)
    if moved:  # the strongest groups re-fitted non-linearly: their size, whether they explain
        groups = {g.name: g for g in drift.groups}
        strongest = sorted(testable, key=lambda t: t.log_p)[:REFITS]
        strongest += [t for t in testable if t.family == "mount" and t not in strongest]
        again = {
            t.group: refit(t, groups[t.group], arm, drift, measurements, fit) for t in strongest
        }
        tests = tuple(again.get(t.group, t) for t in tests)
    from pinocal.fit.noise import NoiseEstimate

    noise = NoiseEstimate(arm.noise, "given").words().replace(" (given)", "")
    return CheckResult(
        DRIFTED if drifted else VALID,
        data,
        date or now(),
        poses,
        T,
        fit.dof,
        p_value,
        thresholds,
        tests,
        likeliest(tests, T) if moved else None,
        noise,
        arm.observation,
        tuple(int(ids[k]) for k in fit.gross),
    )


def now() -> str:
    """The UTC date and time, ISO 8601, to the second."""
    return datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()


def check(options: CheckOptions) -> CheckResult:
    """``pinocal check``: read the folder and the data, check, log (module docstring).

    Raises:
        InvalidInput: A bad folder or data file (the message names it and what is valid).
    """
    from pinocal.observations import datafile

    arm = load_calibration_folder(options.folder)
    robot = arm.model.robot
    measurements = datafile.read_measurements(options.data, robot, arm.observation)
    result = check_measurements(arm, measurements, options.level, str(options.data), options.date)
    if options.log:
        from pinocal.check.log import append_entry, read_log

        append_entry(options.folder, result.log_entry())
        if options.report:
            from pinocal.report.check_page import write_check_page

            write_check_page(options.folder, read_log(options.folder))
    return result


def check_files(
    folder: str | Path,
    data: str | Path,
    *,
    level: float = 0.01,
    log: bool = True,
    report: bool = True,
    date: str | None = None,
) -> CheckResult:
    """Check the measurement file ``data`` against the calibration in ``folder``, as
    ``pinocal check FOLDER --data DATA`` does (appending to ``FOLDER/checks.jsonl`` unless
    ``log=False``).

    >>> result = check_files("ur5-cal", "today.csv")  # doctest: +SKIP
    >>> result.verdict, result.exit_code, result.cause  # doctest: +SKIP
    """
    return check(CheckOptions(Path(folder), Path(data), level, log, report, date))


def summary_lines(result: CheckResult) -> list[str]:
    """The lines ``pinocal check`` prints: per pose, the test, the verdict, the cause."""
    th = result.thresholds
    angles = result.poses and result.poses[0].angle_mrad is not None
    lines = [
        f"check of {result.data}: {len(result.poses)} configurations ({result.observation}), "
        f"the calibrated robot fixed, the fixed frame re-fitted; band = the calibration's "
        f"covariance + the sensor noise ({result.noise}), RMS",
        "pose  position [mm]  band [mm]  nominal [mm]"
        + ("  angle [mrad]  band [mrad]  nominal [mrad]" if angles else "")
        + "  chi2",
    ]
    for p in result.poses:
        row = (
            f"{p.pose_id:4d}  {p.position_mm:13.3f}  {p.band_position_mm:9.3f}  "
            f"{p.nominal_position_mm:12.3f}"
        )
        if angles:
            row += (
                f"  {p.angle_mrad:12.3f}  {p.band_angle_mrad:11.3f}  {p.nominal_angle_mrad:14.3f}"
            )
        lines.append(row + f"  {p.chi2:5.1f}" + ("  gross error: left out" if p.gross else ""))
    f = result.figures()
    kept = len(result.poses) - len(result.gross)
    over = f" of the {kept} poses not gross" if result.gross else ""
    lines.append(
        f"RMS{over}: position {f['position_rms_mm']:.3f} mm against a band of "
        f"{f['band_position_rms_mm']:.3f} mm (nominal robot {f['nominal_position_rms_mm']:.3f} mm)"
    )
    lines.append(
        f"chi2 = {result.statistic:.1f} with {result.dof} dof (p = {result.p_value:.3g}); "
        f"thresholds (alpha = {th.level:g}): chi2 > {th.chi2:.1f} (p < {th.level / 2:g}), or a "
        f"group's score test p < {th.group_p:.2g} ({th.level:g}/2 over {th.n_groups} groups)"
    )
    strongest = sorted((t for t in result.tests if t.dof), key=lambda t: t.log_p)[:3]
    lines.append(
        "strongest score tests: "
        + "; ".join(
            f"{t.group} chi2 {t.statistic:.1f} ({t.dof} dof, p = {t.p_value:.2g})"
            for t in strongest
        )
    )
    if not result.drifted:
        lines.append("verdict: still valid (exit 0)")
        return lines
    lines.append("verdict: DRIFTED (exit 1)")
    if result.gross:
        lines.append(
            f"poses {', '.join(map(str, result.gross))}: gross errors (beyond "
            f"{GROSS_UNITS:g} noise units: a relabelled body, a flipped pose?), left out of the "
            "fit and the group tests below"
        )
    cause = result.cause
    if cause is None:
        lines.append(
            f"the other {len(result.poses) - len(result.gross)} poses agree with the calibration "
            f"(chi2 above): no parameter group moved; the gross poses were measured in another "
            "frame or are wrong"
        )
    else:
        explains = cause.explains(th.level)
        lines.append(f"likeliest cause: {cause.group}: {cause.change_words()}")
        lines.append(
            f"a {'non-linear ' if cause.refitted else ''}re-fit of {cause.group} alone "
            + ("explains" if explains else "does NOT explain")
            + f" the new data (chi2 {cause.remaining:.1f} with {cause.remaining_dof} dof, "
            f"p = {cause.remaining_p:.3g})"
        )
        others = [
            t.group for t in result.tests if t is not cause and t.dof and t.explains(th.level)
        ]
        if others:
            lines.append("also consistent with a re-fit of: " + ", ".join(others[:6]))
    return lines
