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
``measured_velocity: bool`` (optional, default true)
    false when ``update`` ignores the velocities it is given and differences positions
    instead (``smc`` with ``sensors.velocity`` false); the switch interlock then closes the
    loop with positions only when an observer supplies velocities.
``diagnostics() -> dict`` (optional)
    the controller's own counters, added as key/values to the node's /diagnostics (e.g.
    ``smc``: ``negative_coil_samples``).

Construction: ``Class(config)`` from a validated ``BenchConfig``; raise ``ValueError`` naming
the config key for a config it cannot control (e.g. an unstable sampled loop).

Adding a controller: the class, and one entry point ``name = module:Class`` (any callable
``config -> controller``) in the group ``amb_controller.controllers`` of a package's
setup.py (amb_controller's own lists pd, lqr and smc), then ``colcon build``.  The config
checks ``controller.type`` against the installed names on load (package metadata, no
import); ``CONTROLLERS`` loads them when this module is imported, and a name whose module
does not import (or that two entry points claim) is in ``UNAVAILABLE`` with the reason,
which ``build_controller`` gives.  A controller with config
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


def installed_controllers() -> tuple[dict[str, Callable[[BenchConfig], Controller]],
                                     dict[str, str]]:
    """(controller.type -> factory, controller.type -> why it is not available) from the
    installed entry points, sorted by name.  A name given by two entry points, or one whose
    module does not import, is unavailable (with the reason) instead of breaking the rest."""
    by_name: dict[str, list] = {}
    for ep in entry_points(group=CONTROLLER_GROUP):
        by_name.setdefault(ep.name, []).append(ep)
    loaded, broken = {}, {}
    for name in sorted(by_name):
        points = by_name[name]
        if len({ep.value for ep in points}) > 1:
            broken[name] = f"two entry points claim it ({', '.join(ep.value for ep in points)})"
            continue
        try:
            loaded[name] = points[0].load()
        except Exception as error:  # noqa: BLE001 - a plugin's import error, reported by name
            broken[name] = f"{points[0].value} does not load ({type(error).__name__}: {error})"
    return loaded, broken


#: controller.type -> factory(config) -> Controller; UNAVAILABLE: name -> reason
CONTROLLERS, UNAVAILABLE = installed_controllers()


def build_controller(config: BenchConfig) -> Controller:
    """The controller named by ``controller.type`` (a key of ``CONTROLLERS``).

    ``lqr`` computes its gain and estimator here and raises ValueError if the sampled
    closed loop would not be stable, or if it would get its collocated input from the
    recollocation observer (``recollocation.mode`` observer, or auto resolving to it).
    """
    name = config.controller.type
    factory = CONTROLLERS.get(name)
    if factory is None:
        reason = UNAVAILABLE.get(name) or (
            f"registered: {', '.join(CONTROLLERS)}" if CONTROLLERS else
            f"no entry points in {CONTROLLER_GROUP}: is the workspace built (colcon build)?")
        raise ValueError(f"controller.type: {name!r} is not available ({reason})")
    return factory(config)
