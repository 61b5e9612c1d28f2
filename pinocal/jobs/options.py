"""What the options of ``pinocal calibrate`` and ``simulate`` mean: the robot, the noise, the
tolerance, the prior and the truth they name, and the records that refer to them; the checks of
their values (``check_*``, run once when the options are made, with the messages the CLI prints).

``args`` is a job's options (:class:`pinocal.jobs.calibrate_options.CalibrateOptions`,
:class:`pinocal.jobs.simulate_options.SimulateOptions`), by the names of its flags. Light to import
(numpy and the rest load when a function runs).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING

from pinocal.exceptions import InvalidInput
from pinocal.jobs.option_table import DEFAULT_NOISE_DEG, DEFAULT_NOISE_MM

if TYPE_CHECKING:
    from pinocal.jobs.base_options import RobotOptions
    from pinocal.jobs.calibrate_options import CalibrateOptions
    from pinocal.jobs.compensate_options import CompensateOptions
    from pinocal.jobs.simulate_options import SimulateOptions

    Options = CalibrateOptions | SimulateOptions
    Robotic = Options | CompensateOptions  # the options that name a robot

log = logging.getLogger("pinocal")


def check_robot(args: RobotOptions) -> None:
    """Exactly one of ``robot`` (a name) and ``urdf`` (a path)."""
    if (args.robot is None) == (args.urdf is None):
        raise InvalidInput("give one of robot= (a name) or urdf= (a path)")


def check_noise(args: Options) -> None:
    """The sensor noise given, if any, is >= 0."""
    if any(v is not None and v < 0 for v in (args.noise_mm, args.noise_deg)):
        raise InvalidInput("--noise-mm and --noise-deg must be >= 0")


def check_tolerance(args: CalibrateOptions) -> None:
    if not (args.tolerance_mm > 0 and args.tolerance_deg > 0):
        raise InvalidInput("--tolerance-mm and --tolerance-deg must be > 0")


def check_prior(args: CalibrateOptions) -> None:
    """Tolerances > 0, and a prior file or tolerances, not both."""
    given = [v for v in (args.prior_mm, args.prior_deg) if v is not None]
    if any(not v > 0 for v in given):
        raise InvalidInput("--prior-mm and --prior-deg must be > 0")
    if args.prior is not None and given:
        raise InvalidInput("give --prior FILE or --prior-mm/--prior-deg, not both")


def check_payload(args: Options) -> None:
    if args.payload_kg is None and args.payload_com is not None:
        raise InvalidInput("--payload-com needs --payload-kg (the payload's mass)")


def robot_of(args: Robotic):  # noqa: ANN202
    """The robot of ``--robot``/``--urdf``, ``--frame`` and ``--offset``."""
    from pinocal.model.robot import load_robot

    return load_robot(
        robot_source(args),
        args.camera_frame,
        args.camera_offset,
        getattr(args, "target_frame", None),
        getattr(args, "target_offset", None),
    )


def robot_record(args: Options, robot, folder: str | Path = ".") -> dict:  # noqa: ANN001
    """The robot as a record in ``folder`` refers to it: a packaged robot by name, a URDF file
    by its path relative to ``folder``."""
    offset = None if args.camera_offset is None else [float(v) for v in args.camera_offset]
    frame = robot.camera_frame  # with an offset, the frame that carries the added camera frame
    if offset is not None:
        frame = robot.model.frames[robot.model.frames[robot.camera_frame_id].parentFrame].name
    return {
        "name": robot.name,
        "urdf": robot.name if by_name(args) else portable_path(urdf_path(args), folder),
        "camera_frame": frame,
        "camera_offset": offset,
        "error_model": args.error_model,
        **target_record(args),
    }


def target_record(args: Options) -> dict:
    """The target that rides on the robot, as a record refers to it (nothing without one)."""
    if getattr(args, "target_frame", None) is None:
        return {}
    offset = args.target_offset
    return {
        "target_frame": args.target_frame,
        "target_offset": None if offset is None else [float(v) for v in offset],
    }


def by_name(args: Options) -> bool:
    """Whether the robot is a packaged one, named (not a URDF file)."""
    name = str(robot_source(args))
    return args.urdf is None and not (Path(name).suffix or "/" in name)


def urdf_path(args: Options) -> Path:
    """The URDF file the arguments name (``--urdf``, or ``--robot`` given a path)."""
    return Path(robot_source(args))


def robot_source(args: RobotOptions) -> str | Path:
    """``--robot`` or ``--urdf``, whichever was given (:func:`check_robot`: one of them)."""
    source = args.robot or args.urdf
    if source is None:
        raise InvalidInput("give one of robot= (a name) or urdf= (a path)")
    return source


def noise_of(args: Options):  # noqa: ANN202
    """The noise model of the arguments (the defaults for what is not given)."""
    import numpy as np

    from pinocal.simulation.camera import NoiseModel

    mm = DEFAULT_NOISE_MM if args.noise_mm is None else args.noise_mm
    deg = DEFAULT_NOISE_DEG if args.noise_deg is None else args.noise_deg
    if getattr(args, "observation", None) == "pixels":  # the pixels kind reads sigma_position as px
        from pinocal.jobs import pixels

        return NoiseModel(pixels.sigma_px(args), float(np.deg2rad(deg)))
    return NoiseModel(mm * 1e-3, float(np.deg2rad(deg)))


def tolerance_of(args: CalibrateOptions):  # noqa: ANN202
    import numpy as np

    from pinocal.fit.precision import Tolerance

    return Tolerance(args.tolerance_mm * 1e-3, float(np.deg2rad(args.tolerance_deg)))


def read_truth(path: Path | None, names: tuple[str, ...]) -> dict | None:
    if path is None:
        return None
    try:
        truth = json.loads(path.read_text())["true_parameters"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InvalidInput(f"{path}: not a truth file of 'pinocal simulate' ({exc})") from exc
    from pinocal.model.error_models.compliance import SUFFIX

    bent = [name for name in truth if name.endswith(SUFFIX) and name not in names]
    if bent:  # a compliant truth, a geometric fit: its geometry is compared, and said so
        log.warning(
            "%s: the truth's joint compliance (%d joints) is not compared: the fitted model has "
            "none (--compliance on to fit it)",
            path,
            len(bent),
        )
        truth = {k: v for k, v in truth.items() if k not in bent}
    unknown = sorted(set(truth) - set(names))
    if unknown:
        raise InvalidInput(
            f"{path}: parameters {', '.join(unknown[:5])} are not in this error model (a truth "
            "file of another robot, or of a 'pinocal simulate --error-model' older than the "
            "generic true_parameters: simulate it again)"
        )
    return {k: float(v) for k, v in truth.items()}


def prior_spec(args: CalibrateOptions, sigma_position: float):  # noqa: ANN202
    """The user's prior (--prior FILE, or --prior-mm / --prior-deg), None without one."""
    import numpy as np

    from pinocal.fit.prior import PriorSpec

    given = [v for v in (args.prior_mm, args.prior_deg) if v is not None]
    if args.prior is None and not given:
        return None
    return PriorSpec(
        None if args.prior_mm is None else args.prior_mm * 1e-3,
        None if args.prior_deg is None else float(np.deg2rad(args.prior_deg)),
        args.prior,
        sigma_position,
    )


def portable_path(path: str | Path, folder: str | Path) -> str:
    """``path`` as a file in ``folder`` refers to it: relative to ``folder`` (absolute only when
    no relative path exists, such as another drive)."""
    import os

    try:
        return os.path.relpath(Path(path).resolve(), Path(folder).resolve())
    except ValueError:
        return str(Path(path).resolve())


def noise_source(args: CalibrateOptions, measurements) -> str:  # noqa: ANN001
    """``given`` (a --noise-* flag), ``assumed`` (the default, for data with repetitions or
    pixels) or ``estimated`` (from the fit's residual: nobody measured the noise)."""
    import numpy as np

    if args.noise_mm is not None or args.noise_deg is not None:
        return "given"
    if args.observation == "pixels" or np.any(np.asarray(measurements.repetitions) > 1):
        return "assumed"
    return "estimated"


def prior_record(model, prior) -> dict | None:  # noqa: ANN001
    """The prior in calibration.json: its label and tolerances [m, rad] of the parameters."""
    if prior is None:
        return None
    sigmas = {
        n: float(s) for n, s in zip(model.names, prior.sigmas, strict=True) if s < float("inf")
    }
    return {"label": prior.label, "scale_m": prior.scale, "tolerances": sigmas}


def payload_of(args: Options):  # noqa: ANN201
    """The payload of ``--payload-kg`` / ``--payload-com``, None without one."""
    from pinocal.model.error_models.compliance import Payload

    if args.payload_kg is None:
        return None
    x, y, z = (0.0, 0.0, 0.0) if args.payload_com is None else args.payload_com
    return Payload(args.payload_kg, (x, y, z))


def compliance_options(args: CalibrateOptions):  # noqa: ANN201
    """``calibrate``'s joint compliance: ``--compliance`` and the payload."""
    from pinocal.workflows.crossval import ComplianceOptions

    return ComplianceOptions(args.compliance, payload_of(args))
