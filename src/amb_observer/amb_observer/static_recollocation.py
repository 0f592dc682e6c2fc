"""Static virtual recollocation of sensor signals to the bearing planes (seed 000, eqs. 14, 24-25).

For a rigid rotor the displacement along the shaft is linear in z, so the
bearing-plane displacements follow from the sensor-plane ones by
``p_b = T_b T_m^-1 p_m`` in each plane (eq. 14); the same matrix maps the
velocities (seed 000 §5.2, eq. 85).
"""

from __future__ import annotations

import numpy as np

from amb_plant.config import BenchConfig
from amb_plant.lti import BEARING_AXES, SENSOR_AXES
from amb_plant.rigid_rotor import both_planes, plane_transformation
from amb_plant.validation import check_vector


def recollocation_matrix(bearing_positions: tuple[float, float],
                         sensor_positions: tuple[float, float]) -> np.ndarray:
    """P = T_b T_m^-1 of one plane (eq. 14): maps [x_c, x_d] to [x_a, x_b].

    With bearings at z = -a, +b and sensors at z = -c, +d this is
    [[(d+a)/(c+d), (c-a)/(c+d)], [(d-b)/(c+d), (c+b)/(c+d)]].
    """
    t_m = plane_transformation(sensor_positions)
    if abs(np.linalg.det(t_m)) < 1e-12:
        raise ValueError(f"sensors.positions: sensor planes {sensor_positions} make T_m singular")
    return plane_transformation(bearing_positions) @ np.linalg.inv(t_m)


class StaticRecollocation:
    """Maps sensor-axis signals [x_c, x_d, y_c, y_d] to bearing axes [x_a, x_b, y_a, y_b]."""

    input_axes = SENSOR_AXES
    output_axes = BEARING_AXES

    def __init__(self, config: BenchConfig, plane_matrix: np.ndarray | None = None) -> None:
        """P of eq. (14) from the config's plane positions, unless ``plane_matrix`` is given."""
        self.plane_matrix = plane_matrix if plane_matrix is not None else recollocation_matrix(
            config.bearings.positions, config.sensors.positions)
        self.matrix = both_planes(self.plane_matrix)

    def apply(self, sensor_signal: np.ndarray) -> np.ndarray:
        """Bearing-plane positions (or velocities) from sensor-plane ones."""
        return self.matrix @ check_vector(sensor_signal, len(SENSOR_AXES), "sensor signal")
