"""Pure-Python core of headchair_sim: the paper's chair model (Eq. 28-29) and its integrator,
the simulated chair behind sim_node and the chair firmware behind chair_emulator."""
from headchair_sim.core.chair_firmware import ChairFirmware, FirmwareConfig, FirmwareCounters
from headchair_sim.core.dynamics import (PAPER_THETA, ChairParams, ChairPose, dynamics_rate,
                                         kinematics_rate, steady_state_velocity, step)
from headchair_sim.core.simulated_chair import SimSample, SimulatedChair

__all__ = ['PAPER_THETA', 'ChairFirmware', 'ChairParams', 'ChairPose', 'FirmwareConfig',
           'FirmwareCounters', 'SimSample', 'SimulatedChair', 'dynamics_rate', 'kinematics_rate',
           'steady_state_velocity', 'step']
