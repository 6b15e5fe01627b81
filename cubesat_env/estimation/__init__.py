"""Attitude estimation: MEKF, USQUE, complementary filter, least squares, steady-state Kalman
filter and closed-loop linear covariance analysis (see docs/estimation.md).

Every filter keeps batched state arrays (batch axis first) updated in place by compiled batch
loops over per-spacecraft kernels (suffix ``_k``; the MEKF and USQUE kernels take a
per-spacecraft work buffer so the environment step allocates nothing per call); the classes are
thin validating front ends. Error-state convention (both Kalman filters):
``q_true = q_hat (x) dq(delta_alpha)`` with ``delta_alpha`` in body axes,
``beta_true = beta_hat + delta_beta``.
"""

from ._common import (
    WORK_ROWS,
    AttitudeFilterBase,
    chi2_bounds,
    estimation_error,
    estimation_error_k,
    linear_update_k,
    make_work,
    multiplicative_reset_k,
    nees,
    nees_k,
)
from .complementary import (
    ComplementaryFilter,
    complementary_correction_k,
    complementary_step_batch,
    complementary_step_k,
)
from .initialization import (
    INIT_METHODS,
    attitude_init_batch,
    attitude_init_k,
    initialize_from_vectors,
    triad_covariance_k,
)
from .least_squares import (
    SequentialLeastSquares,
    expm,
    kf_predict,
    kf_update,
    least_squares,
    least_squares_with_prior,
    minimum_norm_solution,
    sequential_ls_update_k,
    van_loan,
)
from .lincov import LinCovResult, closed_loop_lincov, solve_discrete_lyapunov
from .mekf import (
    MEKF,
    mekf_phi,
    mekf_phi_k,
    mekf_process_noise,
    mekf_process_noise_k,
    mekf_propagate_batch,
    mekf_propagate_k,
    mekf_update_star_tracker_batch,
    mekf_update_star_tracker_k,
    mekf_update_vector_batch,
    mekf_update_vector_k,
    star_tracker_covariance_b,
)
from .steady_state import (
    SteadyStateFilter,
    SteadyStateKF,
    attitude_steady_state,
    solve_dare,
    steady_state_gain,
    steady_state_propagate_batch,
    steady_state_propagate_k,
    steady_state_update_batch,
    steady_state_update_k,
)
from .usque import (
    USQUE,
    USQUE_WORK_ROWS,
    grp_to_quat_k,
    quat_to_grp_k,
    usque_propagate_batch,
    usque_propagate_k,
    usque_update_star_tracker_batch,
    usque_update_star_tracker_k,
    usque_update_vector_batch,
    usque_update_vector_k,
)

__all__ = [
    "WORK_ROWS", "USQUE_WORK_ROWS", "make_work",
    "AttitudeFilterBase", "MEKF", "USQUE", "ComplementaryFilter", "SteadyStateFilter",
    "SteadyStateKF", "SequentialLeastSquares", "LinCovResult", "INIT_METHODS",
    "chi2_bounds", "estimation_error", "nees", "initialize_from_vectors",
    "mekf_phi", "mekf_process_noise", "star_tracker_covariance_b",
    "attitude_steady_state", "steady_state_gain", "solve_dare",
    "closed_loop_lincov", "solve_discrete_lyapunov",
    "least_squares", "minimum_norm_solution", "least_squares_with_prior", "kf_predict",
    "kf_update", "van_loan", "expm",
    "estimation_error_k", "nees_k", "linear_update_k", "multiplicative_reset_k",
    "mekf_phi_k", "mekf_process_noise_k", "mekf_propagate_k", "mekf_propagate_batch",
    "mekf_update_vector_k", "mekf_update_vector_batch", "mekf_update_star_tracker_k",
    "mekf_update_star_tracker_batch",
    "grp_to_quat_k", "quat_to_grp_k", "usque_propagate_k", "usque_propagate_batch",
    "usque_update_vector_k", "usque_update_vector_batch", "usque_update_star_tracker_k",
    "usque_update_star_tracker_batch",
    "complementary_correction_k", "complementary_step_k", "complementary_step_batch",
    "attitude_init_k", "attitude_init_batch", "triad_covariance_k",
    "steady_state_propagate_k", "steady_state_update_k", "steady_state_propagate_batch",
    "steady_state_update_batch", "sequential_ls_update_k",
]
