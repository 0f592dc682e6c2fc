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
    raise ConfigError(f"model: no builder for {config.model!r}")
