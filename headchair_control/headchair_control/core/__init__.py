"""Pure-Python core of headchair_control (no rclpy): paper section 3 plus the safety gate.

kinematic: Eq. 30-31 head-to-velocity law; calibration: neutral pose; gate: enable/estop/watchdog;
compensation: Eq. 32-34 inverse dynamics; limits and drive: the output safety layer;
step_response: closed-loop metrics on an injected chair model.
"""
from headchair_control.core.calibration import CalibrationResult, Neutral, NeutralCalibrator
from headchair_control.core.compensation import (PAPER_GAINS, PAPER_THETA, CompensationParams,
                                                 FilteredDerivative, compensate, sigma)
from headchair_control.core.drive import DriveController, DriveOutput, DriveParams, DriveState
from headchair_control.core.errors import ControlError
from headchair_control.core.gate import GateOutput, GateParams, GateState, SafetyGate
from headchair_control.core.kinematic import (AlphaGate, CameraMount, KinematicParams, dead_zone,
                                              orientation_error, velocity_reference, wrap_angle)
from headchair_control.core.limits import AxisLimits, limit_command
from headchair_control.core.permit import GatePermit
from headchair_control.core.step_response import (Plant, StepMetrics, StepTrace, simulate_step,
                                                  step_metrics)

__all__ = [
    'PAPER_GAINS', 'PAPER_THETA', 'AlphaGate', 'AxisLimits', 'CalibrationResult', 'CameraMount',
    'CompensationParams', 'ControlError', 'DriveController', 'DriveOutput', 'DriveParams',
    'DriveState', 'FilteredDerivative', 'GateOutput', 'GateParams', 'GatePermit', 'GateState',
    'KinematicParams', 'Neutral', 'NeutralCalibrator', 'Plant', 'SafetyGate', 'StepMetrics',
    'StepTrace', 'compensate', 'dead_zone', 'limit_command', 'orientation_error', 'sigma',
    'simulate_step', 'step_metrics', 'velocity_reference', 'wrap_angle',
]
