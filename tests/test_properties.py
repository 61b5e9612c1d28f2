"""Property-based tests on random serial arms (hypothesis).

Each example draws a random D-H arm of 3 to 7 revolute joints (twists from {0, +-90 deg} or any
angle, a and d in [-0.5, 0.5] m, limits +-(90..180) deg), random errors of about 1 mm / 0.2 deg on
every parameter of :class:`~pinocal.model.error_models.dh.DHErrorModel`, 8 to 20 random
configurations
within the limits and a random plate pose (it need not be visible: the maths does not care).
Measurements are noise-free. The properties:

1. the residual is zero at the truth, in every formulation;
2. the relative residuals (``adjacent``, ``all-pairs``) do not depend on the plate pose;
3. LM recovers the identifiable errors exactly, and the relative poses of the truth.

Example counts are deterministic (``derandomize=True``) and fixed by ``max_examples`` in each
test's settings; every test counts the examples that reached its assertions in :data:`EXAMPLES`,
and :func:`test_example_counts` (last in the file) checks and records the counts. Run with
``pytest --hypothesis-show-statistics`` to see hypothesis's own count.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.dh import DHTable
from pinocal.model.dh_urdf import urdf_from_dh
from pinocal.model.error_models.dh import DHErrorModel
from pinocal.model.robot import load_robot
from pinocal.report.validation import view_errors
from pinocal.simulation.camera import NoiseModel, Plate, simulate_measurements

RELATIVE = ("adjacent", "all-pairs")
FORMULATIONS = (*RELATIVE, "plate")
SIGMA = {"m": 1e-3, "rad": np.deg2rad(0.2)}  # scale of the injected errors
GAUGE = {"theta1", "d1"}  # a base rotation about / translation along axis 1: invisible
MAX_CONDITION = 1e6  # examples whose identified columns are worse conditioned are skipped
EXAMPLES: Counter[str] = Counter()  # examples that reached the assertions, per test
MAX_EXAMPLES = {  # hypothesis max_examples per test: examples that pass every assume()
    "residual_zero_at_truth": 200,
    "relative_residuals_ignore_plate": 200,
    "lm_recovers_identifiable_errors": 200,
}


def _settings(name: str) -> settings:
    return settings(
        max_examples=MAX_EXAMPLES[name],
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )


ANGLE = st.one_of(
    st.sampled_from([0.0, np.pi / 2, -np.pi / 2]),
    st.floats(-np.pi, np.pi, allow_nan=False),
)
LENGTH = st.floats(-0.5, 0.5, allow_nan=False)


@st.composite
def dh_tables(draw: st.DrawFn) -> DHTable:
    """A random D-H arm of 3..7 joints (beta = 0: Hayati's twist is nominally zero)."""
    n = draw(st.integers(3, 7))

    def column(strategy: st.SearchStrategy[float]) -> np.ndarray:
        return np.array(draw(st.lists(strategy, min_size=n, max_size=n)))

    limits = np.deg2rad(column(st.floats(90.0, 180.0)))
    return DHTable(
        name="random_arm",
        theta0=column(ANGLE),
        d=column(LENGTH),
        a=column(LENGTH),
        alpha=column(ANGLE),
        beta=np.zeros(n),
        lower=-limits,
        upper=limits,
    )


def coincident_axes(table: DHTable, tolerance: float = 1e-3) -> bool:
    """Whether some joint axis i+1 lies on axis i (|a_i| and |sin alpha_i| below tolerance)."""
    same = (np.abs(table.a) < tolerance) & (np.abs(np.sin(table.alpha)) < tolerance)
    return bool(np.any(same[:-1]))


def error_model_of(table: DHTable) -> DHErrorModel:
    """The D-H error model of the URDF generated from ``table``."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "random_arm.urdf"
        path.write_text(urdf_from_dh(table))
        robot = load_robot(path, camera_frame="camera")
    return DHErrorModel(robot, table)


def random_errors(model: DHErrorModel, rng: np.random.Generator) -> np.ndarray:
    """Errors of about 1 mm / 0.2 deg on every parameter, shape (n,) [m, rad]."""
    return np.array([rng.normal(0.0, SIGMA[unit]) for unit in model.units])


def random_plate(rng: np.random.Generator) -> Plate:
    """A plate anywhere within 2 m of the base, in any orientation."""
    return Plate(pin.SE3(pin.exp3(rng.normal(0.0, 2.0, 3)), rng.uniform(-2.0, 2.0, 3)))


def random_configurations(model: DHErrorModel, n: int, rng: np.random.Generator) -> np.ndarray:
    """n uniform configurations within the joint limits, shape (n, nq) [rad]."""
    robot_model = model.robot.model
    lower, upper = robot_model.lowerPositionLimit, robot_model.upperPositionLimit
    return rng.uniform(lower, upper, (n, robot_model.nq))


def measure(model: DHErrorModel, p_true: np.ndarray, plate: Plate, qs: np.ndarray):
    """Noise-free measurements of the robot with errors p_true."""
    rng = np.random.default_rng(0)  # unused by noise-free simulation, required by the signature
    noise = NoiseModel().scaled(0.0)
    return simulate_measurements(model.apply(p_true), plate, qs, rng, noise, 1)


@st.composite
def scenarios(draw: st.DrawFn):
    """(error model, true errors, configurations, random generator, D-H table) of a random arm."""
    table = draw(dh_tables())
    model = error_model_of(table)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(8, 20))
    return model, random_errors(model, rng), random_configurations(model, n, rng), rng, table


@_settings("residual_zero_at_truth")
@given(scenario=scenarios(), formulation=st.sampled_from(FORMULATIONS))
def test_residual_zero_at_truth(scenario, formulation):
    """The residual at the true errors is below 1e-10 (200 examples).

    Built with p0 = truth, so x0() is the truth; in the ``plate`` formulation the initial plate
    estimate oMt_0 tMc_0 is then exact too.
    """
    model, p_true, qs, rng, _ = scenario
    data = measure(model, p_true, random_plate(rng), qs)
    problem = Problem(model, data, formulation, p0=p_true)
    EXAMPLES["residual_zero_at_truth"] += 1
    assert np.abs(problem.residuals(problem.x0())).max() < 1e-10


@_settings("relative_residuals_ignore_plate")
@given(scenario=scenarios(), formulation=st.sampled_from(RELATIVE))
def test_relative_residuals_ignore_plate(scenario, formulation):
    """Two plates, same configurations: equal residuals to 1e-9 at any parameters (200 examples).

    Checked at the nominal parameters, at the truth and at a random parameter vector.
    """
    model, p_true, qs, rng, _ = scenario
    one = Problem(model, measure(model, p_true, random_plate(rng), qs), formulation)
    two = Problem(model, measure(model, p_true, random_plate(rng), qs), formulation)
    EXAMPLES["relative_residuals_ignore_plate"] += 1
    for p in (model.zeros(), p_true, 3 * random_errors(model, rng)):
        np.testing.assert_allclose(one.residuals(p), two.residuals(p), rtol=0, atol=1e-9)


@pytest.mark.slow
@_settings("lm_recovers_identifiable_errors")
@given(scenario=scenarios(), formulation=st.sampled_from(FORMULATIONS))
def test_lm_recovers_identifiable_errors(scenario, formulation):
    """Without noise LM finds the identifiable errors (200 examples not skipped).

    analyse -> with_free -> calibrate("lm") from the nominal parameters. The identifiable set is
    that of the nominal arm (at zero residual the Jacobian depends only on the configurations).
    Dropped parameters are of two kinds. The gauge, theta1 and d1, moves the whole arm about and
    along the first joint axis, which no formulation sees (the plate formulation's plate absorbs
    it): it keeps its random true errors. Any other dropped parameter is redundant with kept ones
    (or without effect) only at the nominal geometry, to first order: e.g. theta2 of an arm whose
    axes all coincide, which the errors on the twists make distinct. The truth is then not
    exactly representable by the kept parameters, so these true errors are set to zero.

    Arms with two consecutive coincident joint axes (a_i = 0 and alpha_i = 0 or pi) are skipped
    with ``assume``: there the D-H parameters have a second, equally near exact solution (link
    i's frame turned by pi: a_i, alpha_i, beta_i change sign, theta_i and theta_{i+1} gain pi,
    which the arm cannot see when those axes coincide), and LM may converge to either.

    Examples whose identified columns (normalised, as in
    :func:`~pinocal.fit.identifiability.analyse`)
    have a condition number above MAX_CONDITION = 1e6 are skipped with ``assume``: random arms can
    be nearly singular (e.g. a twist of 1.5 deg makes d nearly redundant with the next joint's d)
    and no tolerance is meaningful there.

    Checks: the cost reaches ~0; the identified parameters equal the truth to 1e-7 [m, rad]; the
    relative poses of the fitted model equal the truth's to 1e-9 m / 1e-9 rad, at the calibration
    configurations and at 20 fresh ones.
    """
    model, p_true, qs, rng, table = scenario
    assume(not coincident_axes(table))
    plate = random_plate(rng)
    identifiability = analyse(Problem(model, measure(model, model.zeros(), plate, qs), formulation))
    sv = identifiability.singular_values
    assume(sv[0] / sv[identifiability.rank - 1] < MAX_CONDITION)
    EXAMPLES["lm_recovers_identifiable_errors"] += 1
    p_true = p_true.copy()
    for name in set(identifiability.dropped) - GAUGE:
        p_true[model.names.index(name)] = 0.0
    full = Problem(model, measure(model, p_true, plate, qs), formulation)
    problem = full.with_free(identifiability.free)
    result = calibrate(problem, "lm")
    assert result.success, result.message
    assert result.cost < 1e-20
    free = list(problem.free)
    difference = result.parameters[free] - p_true[free]
    angles = np.array([model.units[i] == "rad" for i in free])
    difference[angles] = np.angle(np.exp(1j * difference[angles]))  # 2 pi apart is the same
    assert np.abs(difference).max() < 1e-7, dict(zip(problem.names, difference, strict=True))
    for configurations in (qs, random_configurations(model, 20, rng)):
        errors = view_errors(model, p_true, result.parameters, configurations, problem.free)
        position, orientation = errors["relative"]
        assert position.max() < 1e-9 and orientation.max() < 1e-9


def test_example_counts(check_example_counts):
    """Each property test that ran in this session ran its max_examples examples."""
    check_example_counts(EXAMPLES, MAX_EXAMPLES, "property")
