"""What a calibration of measurement files ends as: :class:`FileCalibration` (what
``calibration.json`` holds, the corrected URDF text, the files beside it) and its
:meth:`~FileCalibration.write`; :func:`verdict` (whether the result is one to use, and if not
why); the corrected files and the record's input paths. The job that makes it is
:func:`pinocal.jobs.calibrate.calibrate_job`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pinocal.exceptions import InvalidInput
from pinocal.io import speaks_python
from pinocal.jobs.options import portable_path

if TYPE_CHECKING:
    from pinocal.workflows.pipeline import Calibration

# what a calibration can end as, and the exit code of ``pinocal calibrate`` for each
STATUSES = {
    "calibrated": 0,
    "not converged": 1,
    "implausible": 1,
    "frame changed": 1,
    "inconsistent": 1,
}


@dataclass(frozen=True)
class FileCalibration:
    """One calibration of measurement files.

    ``record`` is ``calibration.json``'s content; ``urdf`` the corrected URDF text (None when the
    result is not one to use: see ``status`` and ``message``); ``files`` the other texts written
    beside it (the UR kinematics YAML, estimated intrinsics). ``calibration`` is the fit itself
    (problem, result, identifiability) for scripted use.
    """

    record: dict
    calibration: Calibration
    status: str
    message: str
    urdf: str | None
    files: dict[str, str] = field(default_factory=dict)
    stages_s: dict[str, float] = field(default_factory=dict)
    inputs: dict[str, Any] = field(default_factory=dict)  # absolute paths, for write()

    @property
    def ok(self) -> bool:
        """Whether the corrected model is one to use (converged, plausible, consistent)."""
        return self.status == "calibrated"

    @property
    def exit_code(self) -> int:
        """``pinocal calibrate``'s exit code for this result (0 calibrated, 1 otherwise)."""
        return STATUSES[self.status]

    @property
    def error_model(self) -> str:
        """The error model the fit used (after ``auto``'s choice)."""
        return str(self.record["error_model"])

    @property
    def parameters(self) -> dict[str, float]:
        """The estimated parameter errors [m, rad], by name."""
        return dict(self.record["parameters"])

    @property
    def standard_errors(self) -> dict[str, float]:
        """Their standard errors [m, rad], by name."""
        return dict(self.record["standard_errors"])

    @property
    def held_out(self) -> dict | None:
        """The held-out errors of the ``validate`` files (nominal and calibrated), if any."""
        return self.record.get("validation")

    def held_out_rms_mm(self) -> float:
        """The calibrated model's held-out position RMS [mm] on the ``validate`` files."""
        if self.held_out is None:
            raise InvalidInput("no held-out data: pass validate=[...] to calibrate_files")
        return float(self.held_out["calibrated"]["position_rms_mm"])

    @speaks_python
    def write(
        self,
        out: str | Path,
        force: bool = False,
        report: bool = True,
        keep: tuple[str | Path | None, ...] = (),
    ) -> Path:
        """Write ``calibration.json``, the corrected URDF (when ``ok``), the files beside it,
        ``report.html`` (unless ``report=False``) and ``timing.json`` into the folder ``out``,
        all at once; an existing non-empty folder is replaced as a whole only with ``force``,
        the input files in it (data, held-out files, URDF, and ``keep``) kept."""
        from pinocal.io import staged_output_dir, write_json_atomic, write_text_atomic

        out = Path(out)
        record = with_paths(self.record, self.inputs, out)
        stages = dict(self.stages_s)
        clock = time.perf_counter()
        given = self.inputs
        inputs = (given.get("data"), *given.get("validate", ()), given.get("urdf"), *keep)
        with staged_output_dir(out, force, inputs) as staging:
            if self.urdf is not None:
                write_text_atomic(staging / record["corrected_urdf"], self.urdf)
            for name, text in self.files.items():
                write_text_atomic(staging / name, text)
            write_json_atomic(staging / "calibration.json", record)
            stages["write"] = time.perf_counter() - clock
            if report:
                from pinocal.report.html import write_calibration_report

                clock = time.perf_counter()
                write_calibration_report(staging)
                stages["report"] = time.perf_counter() - clock
            timing = {
                "time_s": self.calibration.result.time_s,
                "nit": self.calibration.result.nit,
                "stages_s": stages,
            }
            write_json_atomic(staging / "timing.json", timing)
        return out


def verdict(cal: Calibration) -> tuple[str, str]:
    """Whether a calibration is one to use, and if not why: (status, message)."""
    changed = any(c.kind == "mid-run change" for c in cal.clusters) and not cal.repaired
    if cal.implausible:
        return "implausible", (
            "the fit still gives physically implausible parameters after dropping them twice: "
            + "; ".join(f"{name}: {why}" for name, why in cal.implausible.items())
            + ". The data cannot determine this model: use a smaller --error-model or spread "
            "the configurations. No corrected URDF written."
        )
    if changed:
        return "frame changed", (
            "the measured frame changed during the run; a fit of both parts as one is not a "
            "calibration. No corrected URDF written."
        )
    if cal.goodness is not None and not cal.goodness.passed:
        first = ""
        if cal.clusters and not cal.repaired:  # the likeliest cause, found by name
            n = sum(len(c.rows) for c in cal.clusters)
            first = (
                f"{n} rows were measured in other frames (the clusters above), the likeliest "
                "cause of the misfit: --repair-flips gives each cluster its own measured-frame "
                "transform.\n"
            )
        return "inconsistent", f"{first}{cal.goodness.message()}\nNo corrected URDF written."
    if not cal.result.success:
        return "not converged", (
            f"the fit did not converge ({cal.result.message}); no corrected URDF written"
        )
    return "calibrated", ""


def corrected_files(cal: Calibration, robot, record: dict) -> tuple[str, dict[str, str]]:  # noqa: ANN001
    """The corrected URDF text and the files beside it; ``record`` gains their names."""
    from pinocal.model.ur_kinematics import ur_kinematics_yaml
    from pinocal.model.urdf_writer import add_marker_links, corrected_urdf

    text, camera = corrected_urdf(robot, cal.calibrated)
    if record.get("points"):
        text = add_marker_links(text, camera, record["points"])
    if "target_frame" in record:  # two chains: the fitted board in its link
        from pinocal.io import pose_from_record
        from pinocal.model.urdf_writer import add_target_link

        board = pose_from_record(record["plate_pose"], "plate_pose")
        text, record["corrected_target_frame"] = add_target_link(
            text, record["target_frame"], board
        )
    record.update(
        corrected_urdf=f"{robot.name}_calibrated.urdf",
        corrected_camera_frame=camera,
        corrected_frame=camera,
    )
    files = {}
    ur_yaml = ur_kinematics_yaml(cal.calibrated, robot)
    if ur_yaml is not None:  # what ROS ur_description reads (kinematics_params)
        files[f"{robot.name}_kinematics.yaml"] = ur_yaml
        record["ur_kinematics"] = f"{robot.name}_kinematics.yaml"
    return text, files


def with_paths(record: dict, inputs: dict[str, Any], folder: str | Path) -> dict:
    """``record`` with its input paths as a record in ``folder`` refers to them (relative)."""
    if not inputs:
        return record
    validate = [portable_path(p, folder) for p in inputs["validate"]]
    paths = {
        "data": portable_path(inputs["data"], folder),
        "validate": ", ".join(validate) if validate else None,
        "validate_files": validate,
    }
    robot = dict(record["robot"])
    if "urdf" in inputs:
        robot["urdf"] = portable_path(inputs["urdf"], folder)
    return {**record, **paths, "robot": robot}
