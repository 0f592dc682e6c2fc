"""The controllers a config can name (``controller.type``), built from the config.

Controller interface
--------------------
Every controller type is one class with these members (``Controller`` below); the
controller node, the runtime switch (``amb_controller.switching``) and the analysis use
nothing else:

``name: str``
    the registry key (``controller.type``), e.g. ``"pd"``.
``description: str`` (optional)
    one line for the node's log, e.g. the gains.
``sample_time: float``, ``n_axes: int``
    [s] and the number of bearing axes (4: ``x_a, x_b, y_a, y_b``).
``update(position, velocity=None) -> ControlOutput``
    one sample: positions [m] of the axes the node controls on (bearing planes after
    recollocation, or sensor planes with ``controller.input: raw``), velocities [m/s] or
    None when not measured; returns the clipped currents [A] and whether any was clipped.
    Raises ``InputRejected`` for an input it cannot use (never feeds it to its state).
``reset() -> None``
    zero internal state (integrators, estimator, filters, sliding-surface integral).
``discrete_system(measured_velocity: bool) -> (A_c, B_c, C_c, D_c)``
    the controller as a discrete LTI system from y (positions, then velocities when
    measured) to the currents, clipping aside: xc[k+1] = A_c xc + B_c y, u = C_c xc + D_c y.
    A nonlinear law returns its linearization about the levitated rotor (e.g. a sliding-mode
    law inside its boundary layer).  The switch interlock closes the loop with it.
``initialize(position, velocity, current) -> None`` (optional)
    bumpless transfer: set the internal state from the last measurement and the last
    current applied (by the controller handing over) so that the next output continues that
    current; without it ``amb_controller.switching.initialize`` uses its built-in rule for
    ``pd`` and ``lqr`` and ``reset()`` otherwise.
``diagnostics() -> dict`` (optional)
    the controller's own counters, added as key/values to the node's /diagnostics (e.g.
    ``smc``: ``negative_coil_samples``).

Construction: ``Class(config)`` from a validated ``BenchConfig``; raise ``ValueError`` naming
the config key for a config it cannot control (e.g. an unstable sampled loop).

Adding a controller: the class, and one entry point ``name = module:Class`` (any callable
``config -> controller``) in the group ``amb_controller.controllers`` of a package's
setup.py (amb_controller's own lists pd, lqr and smc), then ``colcon build``.  The config
checks ``controller.type`` against the installed names on load (package metadata, no
import); ``CONTROLLERS`` loads them when this module is imported.  A controller with config
keys of its own also adds them to ``amb_plant.config.SCHEMA``.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Protocol

import numpy as np

from amb_controller.lqr import LQRController
from amb_controller.pd import ControlOutput
from amb_observer.recollocation import build_recollocation
from amb_plant.config import CONTROLLER_GROUP, BenchConfig


class Controller(Protocol):
    """What ``controller_node`` and ``amb_controller.switching`` need of a controller."""

    name: str
    sample_time: float
    n_axes: int

    def update(self, position: np.ndarray,
               velocity: np.ndarray | None = None) -> ControlOutput: ...

    def reset(self) -> None: ...

    def discrete_system(self, measured_velocity: bool) -> tuple[np.ndarray, ...]: ...


def lqr_controller(config: BenchConfig) -> LQRController:
    """``lqr``: refuses the recollocation observer as its collocated input."""
    if config.controller.input == "collocated" and \
            build_recollocation(config).mode == "observer":
        raise ValueError(
            "controller.type lqr: controller.input collocated with the recollocation "
            "observer is not supported (the LQR has its own full-order estimator and its "
            "stability check assumes static recollocation); use controller.input raw")
    return LQRController(config)


def installed_controllers() -> dict[str, Callable[[BenchConfig], Controller]]:
    """controller.type -> factory, from the installed entry points (sorted by name)."""
    found = {ep.name: ep for ep in entry_points(group=CONTROLLER_GROUP)}
    return {name: found[name].load() for name in sorted(found)}


#: controller.type -> factory(config) -> Controller
CONTROLLERS: dict[str, Callable[[BenchConfig], Controller]] = installed_controllers()


def build_controller(config: BenchConfig) -> Controller:
    """The controller named by ``controller.type`` (a key of ``CONTROLLERS``).

    ``lqr`` computes its gain and estimator here and raises ValueError if the sampled
    closed loop would not be stable, or if it would get its collocated input from the
    recollocation observer (``recollocation.mode`` observer, or auto resolving to it).
    """
    factory = CONTROLLERS.get(config.controller.type)
    if factory is None:
        raise ValueError(f"controller.type: {config.controller.type!r} is not available "
                         f"(registered: {', '.join(CONTROLLERS)})")
    return factory(config)
