"""Model factory: the structural model a config names (no rclpy).

Every runnable model exposes ``speed`` [rad/s], ``coordinates`` (names of the
generalized coordinates q) and ``state_space() -> StateSpace`` with the bench's
four bearing axes ``x_a, x_b, y_a, y_b`` and four sensor axes ``x_c, x_d, y_c, y_d``.
"""

from __future__ import annotations

from amb_plant.config import BenchConfig, ConfigError
from amb_plant.rigid_rotor import RigidRotorModel


def plant_model(config: BenchConfig, speed: float | None = None):
    """The model of ``config.model`` at rotor speed ``speed`` (default ``rotor.speed``)."""
    if config.model == "rigid_rotor":
        return RigidRotorModel(config, speed)
    if config.model == "flexible_beam":
        from amb_plant.flexible_rotor import FlexibleRotorModel

        return FlexibleRotorModel(config, speed)
    if config.model == "matrices":
        from amb_plant.matrix_model import MatrixModel

        return MatrixModel(config, speed)
    if config.model == "rfe":
        raise ConfigError("model: 'rfe' is a one-dimensional chain without the bench axes "
                          "x_a, x_b, y_a, y_b; it serves analysis only (amb_plant.rfe, "
                          "amb analyze), not the bench plant")
    raise ConfigError(f"model: no builder for {config.model!r}")
