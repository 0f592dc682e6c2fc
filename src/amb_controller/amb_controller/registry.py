"""The controllers a config can name (``controller.type``), built from the config."""

from __future__ import annotations

from amb_controller.lqr import LQRController
from amb_controller.pd import DecentralizedPD
from amb_observer.recollocation import build_recollocation
from amb_plant.config import BenchConfig


def build_controller(config: BenchConfig) -> DecentralizedPD | LQRController:
    """The controller named by ``controller.type``: ``pd`` or ``lqr``.

    ``lqr`` computes its gain and estimator here and raises ValueError if the sampled
    closed loop would not be stable, or if it would get its collocated input from the
    recollocation observer (``recollocation.mode`` observer, or auto resolving to it).
    """
    if config.controller.type == "pd":
        return DecentralizedPD(config)
    if config.controller.type == "lqr":
        if config.controller.input == "collocated" and \
                build_recollocation(config).mode == "observer":
            raise ValueError(
                "controller.type lqr: controller.input collocated with the recollocation "
                "observer is not supported (the LQR has its own full-order estimator and its "
                "stability check assumes static recollocation); use controller.input raw")
        return LQRController(config)
    raise ValueError(f"controller.type: {config.controller.type!r} is not available")
