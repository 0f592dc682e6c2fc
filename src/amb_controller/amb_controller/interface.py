"""The controller interface: what the controller node, the switch host and the analysis call.

A controller type is one class that subclasses ``Controller`` (the protocol below) and is
built as ``Class(config)`` from a validated ``BenchConfig``; it raises ``ValueError`` naming
the config key for a config it cannot control (e.g. an unstable sampled loop).  Members:

``name: str``
    the registry key (``controller.type``), e.g. ``"pd"``.
``description: str``
    one line for the node's log, e.g. the gains (default: empty, the node logs the name).
``sample_time: float``, ``n_axes: int``
    [s] and the number of bearing axes (4: ``x_a, x_b, y_a, y_b``).
``measured_velocity: bool``
    false when ``update`` ignores the velocities it is given and differences positions
    instead (``smc`` with ``sensors.velocity`` false); the switch interlock then closes the
    loop with positions only when an observer supplies velocities (default: true).
``update(position, velocity=None) -> ControlOutput``
    one sample: positions [m] of the axes the node controls on (bearing planes after
    recollocation, or sensor planes with ``controller.input: raw``), velocities [m/s] or
    None when not measured; returns the clipped currents [A] and whether any was clipped.
    Raises ``InputRejected`` for an input it cannot use (never feeds it to its state).
``reset() -> None``
    zero internal state (integrators, estimator, filters, sliding-surface integral).
``initialize(position, velocity, current) -> None``
    start as if it had been running (bumpless transfer, as ros2_control's ``on_activate``
    lets each controller decide how it takes over): internal state from the last
    measurement and the last current applied by the controller handing over, so that the
    next output continues that current.  Default: ``reset()``.
``discrete_system(measured_velocity: bool) -> DiscreteController``
    the controller as a discrete LTI system from y (positions, then velocities when
    measured) to the currents, clipping aside, with ``dt = sample_time``.  A nonlinear law
    returns its linearization about the levitated rotor (e.g. a sliding-mode law inside its
    boundary layer).  The switch interlock closes the loop with it.
``diagnostics() -> dict``
    the controller's own counters, added as key/values to the node's /diagnostics (e.g.
    ``smc``: ``negative_coil_samples``).  Default: none.

The defaults are inherited by subclassing ``Controller`` (PEP 544: a protocol's methods are
inherited by explicit subclasses); a class that does not subclass it must define every
member (``amb_controller.registry.build_controller`` refuses one that lacks any).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import control
import numpy as np

#: A controller as a discrete LTI system from its input y to the currents u, sample time dt:
#: xc[k+1] = A xc[k] + B y[k], u[k] = C xc[k] + D y[k] (python-control's StateSpace).
DiscreteController = control.StateSpace


@dataclass
class ControlOutput:
    """Currents for one sample and whether any was clipped."""

    currents: np.ndarray  # [A]
    saturated: bool


def limited(raw: np.ndarray, limit: float) -> ControlOutput:
    """``raw`` currents clipped to +-``limit`` [A], saturated when any was clipped: the
    values of ``np.clip`` and ``np.any(clipped != raw)`` at a fraction of their per-call cost
    for a few currents."""
    currents = np.minimum(np.maximum(raw, -limit), limit)
    return ControlOutput(currents, currents.tolist() != raw.tolist())


@runtime_checkable
class Controller(Protocol):
    """What ``controller_node``, ``amb_controller.switching`` and the analysis use."""

    name: str
    description: str = ""
    sample_time: float
    n_axes: int
    measured_velocity: bool = True

    def update(self, position: np.ndarray,
               velocity: np.ndarray | None = None) -> ControlOutput: ...

    def reset(self) -> None: ...

    def initialize(self, position: np.ndarray, velocity: np.ndarray | None,
                   current: np.ndarray) -> None:
        """Bumpless transfer; this default starts from zero internal state."""
        self.reset()

    def discrete_system(self, measured_velocity: bool) -> DiscreteController: ...

    def diagnostics(self) -> dict[str, int | float | str]:
        """The controller's own counters for /diagnostics; this default has none."""
        return {}
