"""Loop kernels: one derivative evaluation of the fused free-flying NF loop
(:class:`~nfvs_drake.systems.FreeFlyingServoLoop`) in one compiled call — the camera's view
(eqs. 7–9), the planner (eq. 28, :mod:`.planner_kernel`), the decomposition of the measured
image (eqs. 5, 10, :mod:`.homography_kernel`) with the estimator's plausibility filter, the
tracking law with its branch choice and saturation (eqs. 36–42, :mod:`.tracking_kernel`)
and the camera kinematics (eq. 14, :mod:`.camera_kernel`).

It calls the same compiled functions, with the same arguments, as the system's Python path
(``FreeFlyingServoLoop.evaluate``: ``CameraKinematics.view_of_state``,
``NavigationFunctionPlanner.evaluate``, ``HomographyEstimator.decomposition`` and
``AdaptiveHomographyController.law``), so ẋ is the same, bit for bit; only the Python
between them (memo keys, named tuples, port objects) is gone. The one step written here, the
plausibility filter (a branch is kept when n*·n_prior ≥ cos 70°), sums its dot product left to
right: a branch within an ulp of the 70° bound could fall on the other side than numpy's (the
step-end evaluation checks the rows it kept against the estimator's own filter and otherwise
takes the Python path). :func:`nf_evaluation` is the same evaluation with everything it
computes, for the loop's outputs, records, witness and step-start decision at the end of a step.
Any status other than ``OK`` from a kernel sends the caller to the Python path, which answers
every case (the references, and their words for degenerate input).

:func:`servo_derivative` is the hardware servo's (:class:`~nfvs_drake.systems.FusedServoController`):
the planner and the law on a camera driver's frame, whose decomposition the estimator memoises;
:func:`servo_outputs` the same two calls with all they return, for its outputs and records.
"""

from __future__ import annotations

import numpy as np

from .camera_kernel import derivative, view
from .homography_kernel import _decompose
from .jit import njit
from .planner_kernel import _evaluate as _plan
from .status_codes import NEEDS_REFERENCE, OK
from .tracking_kernel import _evaluate_branch


@njit
def _loop_terms(x, points_W, A_camera, plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1,
                phi_hold, z1_star_max, v_max, w_max, goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max, law_A,
                n_ref, K_omega, K_v, k2, v_limit, omega_limit, normaliser, held_features, held_upsilon_d, held):
    """Everything one evaluation of the fused loop computes, for :func:`nf_derivative` and
    :func:`nf_evaluation`: (status, m̄_i (4, 3), p̄ (8), the planner kernel's tuple, the
    decomposition kernel's tuple (before the plausibility filter), the number of plausible
    branches and their rows, the tracking kernel's tuple, ẋ (14)). Where the status is not
    ``OK`` the later terms are placeholders (the tracking kernel's answer for no solution, ẋ 0)."""
    x_dot = np.zeros(14)
    cam = x[0:7].copy()
    points_C, features = view(cam, points_W, A_camera)
    y = x[7:13].copy()
    plan = _plan(plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star_max,
                 v_max, w_max, y)
    upsilon_d_dot = plan[3]
    if held:
        p, y_d = held_features.copy(), held_upsilon_d.copy()
    else:
        p, y_d = features, y
    dec = _decompose(goal_T, goal_x, goal_m, A, A_inv, p.reshape(4, 2).copy())  # non-finite pixels: not OK
    alphas, count, Rs, ns = dec[3], dec[4], dec[5], dec[7]
    status = plan[0]
    if status == OK and dec[0] != OK:
        status = NEEDS_REFERENCE
    keep = np.zeros(4, dtype=np.int64)  # HomographyEstimator._plausible
    kept = 0
    if status == OK:
        for k in range(count):
            if ns[k, 0] * n_prior_unit[0] + ns[k, 1] * n_prior_unit[1] + ns[k, 2] * n_prior_unit[2] >= cos_max:
                keep[kept] = k
                kept += 1
        if kept == 0:  # answered as a rotation by the estimator: the Python path
            status = NEEDS_REFERENCE
    if status == OK and kept < count:
        Rs_kept = np.empty((kept, 3, 3))
        ns_kept = np.empty((kept, 3))
        for j in range(kept):
            Rs_kept[j] = Rs[keep[j]]
            ns_kept[j] = ns[keep[j]]
        Rs, ns = Rs_kept, ns_kept
    law = _evaluate_branch(law_A, A_inv, p, alphas, kept if status == OK else 0, Rs, ns, n_ref, y_d, upsilon_d_dot,
                           x[13], K_omega, K_v, k2, v_limit, omega_limit, normaliser)
    if status == OK:
        status = law[0]
    if status == OK:
        x_dot[0:7] = derivative(cam, law[5])
        x_dot[7:13] = upsilon_d_dot
        x_dot[13] = law[7]
    return status, points_C, features, plan, dec, kept, keep, law, x_dot


@njit
def nf_derivative(x, points_W, A_camera, plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1,
                  phi_hold, z1_star_max, v_max, w_max, goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max, law_A,
                  n_ref, K_omega, K_v, k2, v_limit, omega_limit, normaliser, held_features, held_upsilon_d, held):
    """(status, ẋ (14)) of the fused loop's state ``x`` = [camera pose (7), Υ_d (6), ẑ1* (1)].

    The camera ``points_W`` (N, 3, m) and ``A_camera`` (its true intrinsics); the planner's
    pose-image map (``plan_A``, ``plan_A_inv``, ``m_star``, ``n_star``), its navigation
    function's parameters (``K`` … ``zeta_star``), gain, hold and speed limits; the estimator's
    goal image (``goal_T``, ``goal_x``, ``goal_m``), intrinsics (``A``, ``A_inv``: the calibration)
    and plausibility bound (``n_prior_unit``, ``cos_max``); the controller's intrinsics
    ``law_A``, branch normal ``n_ref``, gains and twist limits. ``held``: the law reads the held frame
    ``held_features`` (8, px) and ``held_upsilon_d`` (6) — a sampled camera — instead of the
    camera's view and Υ_d."""
    terms = _loop_terms(x, points_W, A_camera, plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star,
                        k1, phi_hold, z1_star_max, v_max, w_max, goal_T, goal_x, goal_m, A, A_inv, n_prior_unit,
                        cos_max, law_A, n_ref, K_omega, K_v, k2, v_limit, omega_limit, normaliser, held_features,
                        held_upsilon_d, held)
    return terms[0], terms[8]


@njit
def nf_evaluation(x, points_W, A_camera, plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1,
                  phi_hold, z1_star_max, v_max, w_max, goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max, law_A,
                  n_ref, K_omega, K_v, k2, v_limit, omega_limit, normaliser, held_features, held_upsilon_d, held):
    """:func:`nf_derivative`'s evaluation with everything it computes (:func:`_loop_terms`'
    tuple): what the fused loop's outputs, log records, witness and step-start decision read at
    the end of a step, in one compiled call."""
    return _loop_terms(x, points_W, A_camera, plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star,
                       k1, phi_hold, z1_star_max, v_max, w_max, goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max,
                       law_A, n_ref, K_omega, K_v, k2, v_limit, omega_limit, normaliser, held_features, held_upsilon_d,
                       held)


@njit
def servo_derivative(plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star_max,
                     v_max, w_max, y, law_A, A_inv, p, alphas, count, Rs, ns, n_ref, y_d, z1_hat, K_omega, K_v, k2,
                     v_limit, omega_limit, normaliser):
    """(status, ẋ (7)) of the hardware servo's state [Υ_d (6), ẑ1* (1, m)]
    (:class:`~nfvs_drake.systems.FusedServoController`): the planner (eq. 28) at ``y`` = Υ_d and
    the tracking law with its branch choice (eqs. 36–42) on the frame ``p`` (8, px), its
    decomposition's solutions (``alphas``, ``count``, ``Rs``, ``ns``: the estimator's memoised
    ones) and Υ_d at its capture ``y_d`` — the same two compiled functions, on the same arguments,
    as the system's Python path (``NavigationFunctionPlanner.evaluate`` and
    ``AdaptiveHomographyController.law``), so ẋ is the same, bit for bit."""
    x_dot = np.zeros(7)
    plan = _plan(plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star_max,
                 v_max, w_max, y)
    if plan[0] != OK:
        return plan[0], x_dot
    law = _evaluate_branch(law_A, A_inv, p, alphas, count, Rs, ns, n_ref, y_d, plan[3], z1_hat, K_omega, K_v, k2,
                           v_limit, omega_limit, normaliser)
    if law[0] != OK:
        return law[0], x_dot
    x_dot[0:6] = plan[3]
    x_dot[6] = law[7]
    return OK, x_dot


@njit
def servo_outputs(plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star_max,
                  v_max, w_max, y, law_A, A_inv, p, alphas, count, Rs, ns, n_ref, y_d, z1_hat, K_omega, K_v, k2,
                  v_limit, omega_limit, normaliser):
    """(the planner kernel's tuple, the tracking kernel's tuple) of the hardware servo at ``y``
    — :func:`servo_derivative`'s two calls on the same arguments, with everything they return:
    what the servo's outputs and log records show (the twist, the errors, Π(Υ_d), φ, …), so the
    step-end evaluation is one compiled call too. The law runs on the planner's Υ̇_d even where
    the planner's status is not OK (its zeros): the caller then takes the Python path."""
    plan = _plan(plan_A, plan_A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star_max,
                 v_max, w_max, y)
    law = _evaluate_branch(law_A, A_inv, p, alphas, count, Rs, ns, n_ref, y_d, plan[3], z1_hat, K_omega, K_v, k2,
                           v_limit, omega_limit, normaliser)
    return plan, law


def warm(A, goal, m_star, goal_T, goal_x):
    """Compile / load :func:`nf_derivative`, :func:`nf_evaluation` and the servo's kernels on a
    sample (continuous and held frames: one specialisation, ``held`` is an argument)."""
    K = np.diag(np.full(8, 10.0))
    scale, offset = np.full(8, 2.0 / 512.0), np.ones(8)
    zeta = scale * goal.reshape(8) - offset
    A_inv = np.linalg.inv(A)
    x = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.4, goal[0, 0] + 2.0, goal[0, 1], 0.01, 0.01, 0.02, 0.03, 0.4])
    points_W = np.array([[-0.04, -0.04, 0.0], [0.04, -0.04, 0.0], [0.04, 0.04, 0.0], [-0.04, 0.04, 0.0]])
    n = np.array([0.0, 0.0, 1.0])
    for kernel in (nf_derivative, nf_evaluation):
        kernel(x, points_W, A, A, A_inv, m_star, n, K, 8.0, scale, offset, zeta, 1e5, 0.0, 1.0, np.inf, np.inf,
               goal_T, goal_x, m_star, A, A_inv, n, 0.34, A, n, np.full(3, 0.3), np.ones(3), 0.04, np.inf, np.inf,
               0.0, goal.reshape(8) + 1.0, np.zeros(6), True)
    y = x[7:13].copy()
    for kernel in (servo_derivative, servo_outputs):
        kernel(A, A_inv, m_star, n, K, 8.0, scale, offset, zeta, 1e5, 0.0, 1.0, np.inf, np.inf, y, A, A_inv,
               goal.reshape(8) + 1.0, np.ones(1), 1, np.eye(3).reshape(1, 3, 3), n.reshape(1, 3), n, y, 0.4,
               np.full(3, 0.3), np.ones(3), 0.04, np.inf, np.inf, 0.0)


__all__ = ["nf_derivative", "nf_evaluation", "servo_derivative", "servo_outputs", "warm"]
