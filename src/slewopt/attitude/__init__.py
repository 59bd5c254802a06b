"""Three-axis rigid-body attitude control: the globally stabilizing laws of Junkins, Rahman &
Bang (1991), Eqs 1-4 (Rodrigues parameters), the quaternion law, their kinematics, Lyapunov
functions and an exact switched simulation."""

from slewopt.attitude.kinematics import (
    axis_angle_to_quaternion,
    axis_angle_to_rodrigues,
    principal_angle,
    quaternion_rates,
    quaternion_to_axis_angle,
    quaternion_to_rodrigues,
    rodrigues_rates,
    rodrigues_to_axis_angle,
    rodrigues_to_quaternion,
    rotation_matrix,
)
from slewopt.attitude.laws import (
    QuaternionLaw,
    RigidBody,
    RodriguesLaw,
    angular_acceleration,
    closed_loop_lyapunov_rate,
    lyapunov,
    lyapunov_rate,
)
from slewopt.attitude.simulation import AttitudeSimulation, simulate_attitude

__all__ = [
    "AttitudeSimulation",
    "QuaternionLaw",
    "RigidBody",
    "RodriguesLaw",
    "angular_acceleration",
    "axis_angle_to_quaternion",
    "axis_angle_to_rodrigues",
    "closed_loop_lyapunov_rate",
    "lyapunov",
    "lyapunov_rate",
    "principal_angle",
    "quaternion_rates",
    "quaternion_to_axis_angle",
    "quaternion_to_rodrigues",
    "rodrigues_rates",
    "rodrigues_to_axis_angle",
    "rodrigues_to_quaternion",
    "rotation_matrix",
    "simulate_attitude",
]
