"""The cost of many unknown vectors at once: all particles x all configurations, batched.

:meth:`pinocal.fit.problem.Problem.cost` evaluates one x with Pinocchio, one configuration at a
time. A PSO iteration needs the cost of every particle, so :class:`BatchCost` computes it from the
batched kinematics of :mod:`pinocal.model.batch`:

1. joint placements of every particle, shape (P, njoints - 1, 4, 4), from the error model;
2. forward kinematics of every particle at every configuration, shape (P, N, 3, 4);
3. the formulation's errors (relative pairs, or absolute against the plate pose) and their SE(3)
   logarithm;
4. the weighted cost ``H = sum |dp|^2 + k_w |delta|^2`` per particle.

In numpy these steps are call-overhead-bound (a few dozen small arrays per call), so
:class:`BatchCost` runs them as compiled loops, :mod:`pinocal.model.batch_numba` (same formulas,
same branches; steps 2-4 in one pass per particle, and step 1 too for pinocal's two error models).
The numpy code (``engine="numpy"``) is the vectorised reference the kernels are tested against,
and recomputes the rare particles whose errors turn by ~pi; without numba,
:meth:`pinocal.fit.problem.Problem.costs` does not take the batch (:meth:`BatchCost.serves`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
import numpy.typing as npt

from pinocal.exceptions import InvalidInput
from pinocal.model.batch import (
    Chain,
    Motions,
    camera_poses_batch,
    compiled_placements,
    exp6,
    log6,
    numba_kernels,
    placements_function,
)
from pinocal.model.error_models.compliance import CompliantErrorModel
from pinocal.model.lie import inverse
from pinocal.observations.target_in_camera import TargetInCamera, pairs
from pinocal.progress import stage

if TYPE_CHECKING:
    import pinocchio as pin

    from pinocal.fit.prior import Prior
    from pinocal.model.error_models.base import ErrorModel
    from pinocal.observations.measurements import Measurements, PointMeasurements


class Problem(Protocol):
    """What :class:`BatchCost` reads of a :class:`pinocal.fit.problem.Problem`, named here
    rather than imported: ``problem.py`` builds the batch, and the batch must not import it
    back (no circle between files, ``scripts/import_graph.py --check``)."""

    @property
    def error_model(self) -> ErrorModel: ...
    @property
    def measurements(self) -> Measurements | PointMeasurements: ...
    @property
    def formulation(self) -> str: ...
    @property
    def free(self) -> tuple[int, ...]: ...
    @property
    def k_w(self) -> float: ...
    @property
    def p0(self) -> np.ndarray: ...
    @property
    def observation(self) -> str: ...
    @property
    def row_weights(self) -> np.ndarray | None: ...
    @property
    def prior(self) -> Prior | None: ...
    @property
    def size(self) -> int: ...
    @property
    def _oMc0(self) -> pin.SE3 | None: ...
    def cost(self, x: npt.ArrayLike) -> float: ...


ENGINES = ("auto", "numba", "numpy")


@dataclass(frozen=True)
class _Compiled:
    """What the numba kernels need of a problem, in their layout (see
    :mod:`pinocal.model.batch_numba`).

    Attributes:
        kernels: The :mod:`pinocal.model.batch_numba` module.
        p0, free: The problem's fixed parameter values and estimated indices.
        placements: ``ps (P, size) -> (P, njoints, 3 or 4, 4)``, joint placements then the camera's.
        select, Q: Index of each chain joint in those placements, and its axis rotation (n, 3, 3);
            None when the chain is every joint in order with its axis along z (nothing to do).
        motion, revolute: :func:`pinocal.model.batch_numba.motion_table` of the configurations.
        oMc0: Initial plate pose (plate formulation), shape (4, 4) [m].
        measured: The measured poses the errors compare with, component-first, shape (3, 4, M)
            [m]: relative poses of the pairs, or the inverses cMt of the plate poses.
    """

    kernels: ModuleType
    p0: np.ndarray
    free: np.ndarray
    placements: Callable[[np.ndarray], np.ndarray]
    select: np.ndarray | None
    Q: np.ndarray | None
    motion: np.ndarray
    revolute: np.ndarray
    oMc0: np.ndarray | None
    measured: np.ndarray

    @classmethod
    def of(
        cls, kernels: ModuleType, problem: Problem, chain: Chain, measured: np.ndarray
    ) -> _Compiled:
        """Arrange the problem for the kernels; measured: (M, 4, 4) poses (see Attributes)."""
        model = problem.error_model
        njoints = model.robot.model.njoints
        select = np.array([j - 1 for j in chain.joints])
        trivial = chain.aligned and np.array_equal(select, np.arange(njoints - 1))
        motion, revolute = kernels.motion_table(
            problem.measurements.qs, chain.q_index, chain.revolute, chain.unbounded
        )
        plate = problem.formulation == "plate"
        oMc0 = None
        if plate:
            frame = problem._oMc0
            assert frame is not None  # the plate formulation estimates the fixed frame
            oMc0 = np.ascontiguousarray(frame.homogeneous)
        return cls(
            kernels,
            np.ascontiguousarray(problem.p0, dtype=float),
            np.array(problem.free, dtype=np.int64),
            compiled_placements(model),
            None if trivial else select,
            None if trivial else np.ascontiguousarray(chain.Q[:, :3, :3]),
            motion,
            revolute,
            oMc0,
            np.ascontiguousarray(np.moveaxis(measured[:, :3], 0, -1)),
        )

    def parameters(self, xs: np.ndarray) -> np.ndarray:
        """The error-model vector of each row of xs, shape (P, size)."""
        ps = np.empty((len(xs), len(self.p0)))
        self.kernels.full_parameters(self.p0, self.free, xs, ps)
        return ps

    def chain_placements(self, placements: np.ndarray) -> np.ndarray:
        """The chain's axis-aligned placements then the camera's, shape (P, n + 1, 3, 4) [m]."""
        if self.select is None:
            return placements
        out = np.empty((len(placements), len(self.select) + 1, 3, 4))
        self.kernels.align_axes(placements, self.select, self.Q, out)
        return out


def _compile_message(kernel: Any) -> str:  # a numba Dispatcher (numba ships no stubs)
    """What the first call of a numba kernel in this process will do: compile, or load."""
    try:
        cached = Path(kernel._cache._cache_file._index_path).is_file()  # numba internals
    except AttributeError:
        cached = False
    return "loading compiled kernels" if cached else "compiling kernels (first run only)"


class BatchCost:
    """``Problem.cost`` of many unknown vectors at once (a callable, built once per problem).

    It holds what does not depend on x: the chain, the configurations, and the measurements
    arranged for the formulation (measured relative poses of each pair, or the inverse of each
    measured plate pose).

    Args:
        problem: The calibration problem.
        engine: ``numba`` (the compiled kernels; InvalidInput without numba), ``numpy`` (the
            vectorised code), or ``auto``: numba when importable, else numpy.

    Attributes:
        engine: The engine in use, ``numba`` or ``numpy``.
    """

    @staticmethod
    def serves(problem: Problem) -> bool:
        """Whether :meth:`Problem.costs` takes the batch: target-in-camera data of one serial
        chain, without row weights or a prior, and the compiled kernels importable. Otherwise the
        cost is evaluated row by row by Pinocchio, the reference: the numpy engine is the kernels'
        reference (and their fallback near pi), not a production path of its own."""
        unweighted = problem.row_weights is None and problem.prior is None
        serial = problem.error_model.robot.target_frame is None  # the batch is of one chain
        served = problem.observation == TargetInCamera.name and unweighted and serial
        return served and numba_kernels() is not None

    def __init__(self, problem: Problem, engine: str = "auto"):
        if engine not in ENGINES:
            raise InvalidInput(f"engine must be one of {ENGINES}, got {engine!r}")
        self.problem = problem
        self.chain = Chain.of(problem.error_model.robot)
        # BatchCost serves the target-in-camera kind only (Problem.costs): pose measurements
        measurements = cast("Measurements", problem.measurements)
        self.motions = Motions.of(self.chain, measurements.qs)
        n = len(measurements)
        if problem.formulation == "plate":
            self.cMt = inverse(measurements.tMc)  # (N, 4, 4)
        else:
            index = np.array(pairs(n, problem.formulation))
            tMc = measurements.tMc
            self.measured = tMc[index[:, 0]] @ inverse(tMc[index[:, 1]])  # (M, 4, 4)
            self.pairs = np.ascontiguousarray(index[:, 0]), np.ascontiguousarray(index[:, 1])
            self.k: slice | np.ndarray
            self.l: slice | np.ndarray
            if problem.formulation == "adjacent":  # slices are views: no copies per call
                self.k, self.l = slice(0, n - 1), slice(1, n)
            else:
                self.k, self.l = index[:, 0], index[:, 1]
        self.k_w = problem.k_w
        self.placements = placements_function(problem.error_model)
        self._kernels = None if engine == "numpy" else numba_kernels()
        if engine == "numba" and self._kernels is None:
            raise InvalidInput("engine 'numba' asked for, but numba is not importable")
        self.engine = "numpy" if self._kernels is None else "numba"
        if self._kernels is not None:
            measured = self.cMt if problem.formulation == "plate" else self.measured
            self._compiled = _Compiled.of(self._kernels, problem, self.chain, measured)

    def __call__(self, xs: npt.ArrayLike) -> np.ndarray:
        """H [m^2] of each row of xs, shape (P, size) -> (P,)."""
        xs = self._check(xs)
        if isinstance(self.problem.error_model, CompliantErrorModel):  # the batch cannot deflect
            return np.array([self.problem.cost(x) for x in xs])
        if self._kernels is None:
            return self._numpy_costs(xs)
        return self._compiled_costs(xs)

    def _numpy_costs(self, xs: np.ndarray) -> np.ndarray:
        e = self.errors(xs)
        return np.sum(e[..., :3] ** 2, axis=(-2, -1)) + self.k_w * np.sum(
            e[..., 3:] ** 2, axis=(-2, -1)
        )

    def _compiled_costs(self, xs: np.ndarray) -> np.ndarray:
        """Steps 1-4 in :mod:`pinocal.model.batch_numba`; particles whose errors turn by ~pi (which
        ``pin.log3`` handles, not the kernels) are recomputed in numpy."""
        kernels = self._kernels
        assert kernels is not None  # only called with the numba engine
        main = kernels.plate_costs if self._compiled.oMc0 is not None else None
        main = main or kernels.relative_costs
        if not main.signatures:  # seconds, once per process: say so rather than show an ETA
            with stage(_compile_message(main)):
                return self._run_kernels(xs)
        return self._run_kernels(xs)

    def _run_kernels(self, xs: np.ndarray) -> np.ndarray:
        c, kernels = self._compiled, self._kernels
        assert kernels is not None  # only called with the numba engine
        placed = c.chain_placements(c.placements(c.parameters(xs)))
        out, near_pi = np.empty(len(xs)), np.zeros(len(xs), dtype=np.bool_)
        if self.problem.formulation == "plate":
            oMc = np.empty((len(xs), 3, 4))
            kernels.plate_poses(c.oMc0, xs, len(self.problem.free), oMc)
            kernels.plate_costs(
                placed, c.revolute, c.motion, oMc, c.measured, self.k_w, out, near_pi
            )
        else:
            k, l = self.pairs
            kernels.relative_costs(
                placed, c.revolute, c.motion, k, l, c.measured, self.k_w, out, near_pi
            )
        if near_pi.any():
            out[near_pi] = self._numpy_costs(xs[near_pi])
        return out

    def errors(self, xs: npt.ArrayLike) -> np.ndarray:
        """Unweighted errors (dp [m], delta [rad]) of each row of xs, shape (P, n_errors, 6)."""
        xs = self._check(xs)
        joints, camera = self.placements(self._parameters(xs))
        T = camera_poses_batch(self.chain, joints, camera, self.motions)
        if self.problem.formulation == "plate":
            return log6(self._plate_errors(T, self._plate_poses(xs)))
        return log6(self._relative_errors(T))

    def _parameters(self, xs: np.ndarray) -> np.ndarray:
        """The full error-model vectors p of each row of xs, shape (P, error_model.size)."""
        problem = self.problem
        free = list(problem.free)
        ps = np.broadcast_to(problem.p0, (len(xs), len(problem.p0))).copy()
        ps[:, free] = xs[:, : len(free)]
        return ps

    def _plate_poses(self, xs: np.ndarray) -> np.ndarray:
        """Plate poses ``oMc0 exp6(xi)`` of each row of xs (plate formulation), (P, 4, 4) [m]."""
        oMc0 = self.problem._oMc0
        assert oMc0 is not None  # the plate formulation estimates the fixed frame
        return oMc0.homogeneous @ exp6(xs[:, len(self.problem.free) :])

    def _check(self, xs: npt.ArrayLike) -> np.ndarray:
        xs = np.asarray(xs, dtype=float)
        if xs.ndim != 2 or xs.shape[1] != self.problem.size:
            raise InvalidInput(f"xs must have shape (P, {self.problem.size}), got {xs.shape}")
        return xs

    def _relative_errors(self, T: np.ndarray) -> np.ndarray:
        """``(oMt_k^-1 oMt_l)^-1 dT_meas = oMt_l^-1 oMt_k dT_meas`` per pair, (P, M, 3, 4)."""
        A = T[:, self.k] @ self.measured  # [R_k R_m | R_k t_m + t_k]
        A[..., 3] -= T[:, self.l][..., 3]
        return np.swapaxes(T[:, self.l, :, :3], -1, -2) @ A

    def _plate_errors(self, T: np.ndarray, oMc: np.ndarray) -> np.ndarray:
        """``tMc_k^-1 oMt_k^-1 oMc`` per configuration, shape (P, N, 3, 4)."""
        B = np.broadcast_to(oMc[:, None, :3], T.shape).copy()  # [R_c | t_c]
        B[..., 3] -= T[..., 3]
        B = np.swapaxes(T[..., :3], -1, -2) @ B  # oMt^-1 oMc
        E = self.cMt[:, :3, :3] @ B
        E[..., 3] += self.cMt[:, :3, 3]
        return E
