"""ROS-free analytic error model of the rotational INS (Kim et al. 2018), in six modules:

* :mod:`~rins_analytic.dynamics`: the linear error equations (eqs. 1-2), their exact
  discretisation (Van Loan) and vectorised propagation, ``LinearErrorModel``;
* :mod:`~rins_analytic.inputs`: the model's input, the IMU emulator's own sensor errors
  on the exact truth increments, rotated into ENU and summed per grid step;
* :mod:`~rins_analytic.moving`: the moving vehicle's per-step dynamics
  (``MovingErrorModel``);
* :mod:`~rins_analytic.runner`: the linear model over a whole scenario
  (``run_linear_model``);
* :mod:`~rins_analytic.covariance`: the covariance of the INS error from the sensor
  specification (``CovarianceTracker``);
* :mod:`~rins_analytic.closed_form`: the paper's closed-form responses (eqs. 16-46).

The names below are re-exported for callers that want the whole model in one import
(``import rins_analytic as an``); each is defined in the module named above.
"""
from rins_common.conventions import (
    COVARIANCE_TYPE_APPROXIMATED,
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    VERTICAL_FREE,
    VERTICAL_HOLD,
)

from .covariance import CovarianceTracker
from .dynamics import (
    STATE_NAMES,
    LinearErrorModel,
    ModalPropagator,
    active_states,
    enu_from_position_states,
    error_dynamics,
    position_errors_m,
    van_loan,
    van_loan_noise,
)
from .inputs import (
    NavErrorInputs,
    TruthSamples,
    deterministic_config,
    grid_sum,
    rotate_to_nav,
    samples_per_step,
)
from .runner import LinearModelResult, initial_state, run_linear_model

__all__ = [
    "STATE_NAMES", "VERTICAL_HOLD", "VERTICAL_FREE", "error_dynamics", "active_states",
    "van_loan", "van_loan_noise", "ModalPropagator", "LinearErrorModel",
    "position_errors_m", "enu_from_position_states", "grid_sum", "rotate_to_nav",
    "deterministic_config", "TruthSamples", "NavErrorInputs", "samples_per_step",
    "initial_state", "LinearModelResult", "run_linear_model", "CovarianceTracker",
    "COVARIANCE_TYPE_UNKNOWN", "COVARIANCE_TYPE_APPROXIMATED",
    "COVARIANCE_TYPE_DIAGONAL_KNOWN", "COVARIANCE_TYPE_KNOWN",
]
