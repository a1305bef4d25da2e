"""The hardware servo's compiled calls (:class:`~nfvs_drake.systems.FusedServoController`):
ẋ at an integrator stage (``loop_kernel.servo_derivative``) and the evaluation behind its
outputs and log records at the end of a step (``loop_kernel.servo_outputs``) — the planner
(eq. 28) and the tracking law (eqs. 36–42) compiled, on the arguments the servo's Python path
gives ``NavigationFunctionPlanner.evaluate`` and ``AdaptiveHomographyController.law``, so the
same values, bit for bit (tests/runs/test_hardware_fused_servo.py). The arguments that do not
change within a step (all but Υ_d and ẑ1*) are assembled once a step."""

from __future__ import annotations

import numpy as np

from ..core.kernels import loop_kernel
from ..core.kernels.status_codes import OK
from ..core.navigation_plan import PlannerEvaluation
from .branch_records import LawOutputs
from .nf_step_events import BRANCH, N_STAR, reference_normal

UPSILON_D, Z1_HAT = slice(0, 6), 6  # rows of the servo's continuous state [Υ_d (6), ẑ1* (1, m)]


class CompiledServo:
    """The compiled calls for ``planner`` and ``controller`` on the servo's values: (memo key,
    x, d, Υ_d at capture or None before the first frame, p (8, px), valid), where the key's
    rows after the first (the continuous state's bytes) identify everything but x. Each call
    returns None where a kernel leaves the case to the Python path (which answers every case)."""

    def __init__(self, planner, controller):
        self.planner, self.controller = planner, controller
        self._memo: tuple | None = None  # (key but x, arguments) of the last _arguments()

    def derivative(self, values) -> np.ndarray | None:
        """ẋ (7: Υ̇_d, ż1*) in one ``servo_derivative`` call (an integrator stage is not a state the
        outputs are read at: no records)."""
        called = self._call(loop_kernel.servo_derivative, values)
        if called is None:
            return None
        (status, x_dot), _, _ = called
        return x_dot if status == OK else None

    def evaluation(self, values) -> tuple | None:
        """(PlannerEvaluation, LawOutputs) of one ``servo_outputs`` call, as the Python path
        builds them from the same kernels' results."""
        called = self._call(loop_kernel.servo_outputs, values)
        if called is None:
            return None
        (k, r), y, dec = called
        if k[0] != OK or r[0] != OK:
            return None
        return PlannerEvaluation.of_kernel(k, y), LawOutputs.of_kernel(r, dec)

    def _call(self, kernel, values) -> tuple | None:
        """(``kernel``'s result, Υ_d, the decomposition) of ``servo_derivative`` or ``servo_outputs``
        (the same arguments) at the values' Υ_d and ẑ1*; None where the reference decomposed the image."""
        args = self._arguments(values)
        if args is None:
            return None
        planner_args, law_args, gains, dec = args
        _, x, _, held, _, _ = values
        y = x[UPSILON_D].copy()
        return kernel(*planner_args, y, *law_args, y if held is None else held, float(x[Z1_HAT]), *gains), y, dec

    def _arguments(self, values) -> tuple | None:
        """(the planner kernel's arguments for n*, the law's for the frame, its decomposition and
        the branch's normal, the gains, the decomposition), or None where the reference
        decomposed the image: the same at every stage of a step, so assembled once."""
        key, _, d, _, p, _ = values
        if self._memo is not None and self._memo[0] == key[1:]:
            return self._memo[1]
        dec = self.controller.estimator.decomposition(p)
        k = dec.arrays
        args = None
        if k is not None:
            n_star = d[N_STAR].copy()
            args = (self.planner.kernel_arguments(n_star),
                    (self.controller.A, self.controller.estimator.A_inv, np.array(p, dtype=float), dec.alphas, k.count,
                     k.Rs, k.ns, np.array(reference_normal(d[BRANCH].copy(), n_star), dtype=float)),
                    self.controller.law_kernel_gains(), dec)
        self._memo = (key[1:], args)
        return args


__all__ = ["CompiledServo", "UPSILON_D", "Z1_HAT"]
