"""Pure-Python core of headchair_sim: the paper's chair model (Eq. 28-29) and its integrator."""
from headchair_sim.core.dynamics import (PAPER_THETA, ChairParams, ChairPose, dynamics_rate,
                                         kinematics_rate, steady_state_velocity, step)

__all__ = ['PAPER_THETA', 'ChairParams', 'ChairPose', 'dynamics_rate', 'kinematics_rate',
           'steady_state_velocity', 'step']
