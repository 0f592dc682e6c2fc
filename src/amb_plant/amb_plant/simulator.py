"""Time-stepping plant: the rigid rotor advanced by exact ZOH steps (no rclpy).

The plant integrates with ``integration_step`` and holds the currents over one
control sample of ``sample_time`` (``substeps`` integration steps per sample).
"""

from __future__ import annotations

import numpy as np

from amb_plant.config import BenchConfig
from amb_plant.models import plant_model
from amb_plant.rigid_rotor import BEARING_AXES, discretize
from amb_plant.validation import InputRejected, check_vector


class PlantSimulator:
    """Sampled rigid-rotor plant with the state and sample index it has reached."""

    def __init__(self, config: BenchConfig) -> None:
        self.config = config
        self.model = plant_model(config)
        self.ss = self.model.state_space()
        self.phi, self.gamma = discretize(self.ss.A, self.ss.B, config.integration_step)
        self.state = np.zeros(self.ss.A.shape[0])
        self.sample = 0

    @property
    def time(self) -> float:
        """Sim time of the present sample [s]."""
        return self.sample * self.config.sample_time

    @property
    def q(self) -> np.ndarray:
        """Generalized coordinates [x, beta, y, minus_alpha]."""
        return self.state[:4].copy()

    @property
    def dq(self) -> np.ndarray:
        return self.state[4:].copy()

    def sensor_positions(self) -> np.ndarray:
        """Displacements at the sensor axes [x_c, x_d, y_c, y_d] [m]."""
        return self.ss.C_sensor @ self.state

    def sensor_velocities(self) -> np.ndarray:
        """Velocities at the sensor axes [m/s]."""
        return self.ss.C_sensor_velocity @ self.state

    def bearing_positions(self) -> np.ndarray:
        """Displacements at the bearing axes [x_a, x_b, y_a, y_b] [m] (truth)."""
        return self.ss.C_actuator @ self.state

    def apply_impulse(self, axis: str, impulse: float) -> None:
        """Force impulse [N s] at a bearing axis: an instant jump of the velocities."""
        if axis not in BEARING_AXES:
            raise InputRejected("axes", f"impulse axis {axis!r} is not one of {BEARING_AXES}")
        if not np.isfinite(impulse):
            raise InputRejected("nan", f"impulse on {axis} is not finite: {impulse}")
        self.state = self.state + self.ss.B_force[:, BEARING_AXES.index(axis)] * impulse

    def step(self, currents: np.ndarray) -> None:
        """Advance one control sample holding the currents [x_a, x_b, y_a, y_b] [A]."""
        u = check_vector(currents, len(BEARING_AXES), "currents")
        x = self.state
        for _ in range(self.config.substeps):
            x = self.phi @ x + self.gamma @ u
        self.state = x
        self.sample += 1
