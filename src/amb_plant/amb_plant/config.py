"""Bench configuration: one YAML file is the single source of truth for a model.

A config is named either by a built-in name (``rigid_seed000``, files in
``amb_plant/configs``) or by a path to a user YAML file.  It is validated on
load; every error names the dotted key it is about (``rotor.mass: must be > 0``).
Overrides use the same dotted keys with YAML values (``rotor.speed=3000``).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A config that cannot be used; the message names the offending key."""


@dataclass(frozen=True)
class Field:
    """One leaf of the config schema."""

    kind: str  # "float", "int", "bool", "str", "floats", "ints", "matrix" (list of rows)
    required: bool = True
    default: Any = None
    check: Callable[[Any], str | None] | None = None  # returns a complaint or None;
    # its docstring states the rule in a few words (the "check" column of `amb config --keys`)
    length: int | None = None  # for "floats", "ints"
    group: str | None = None  # key group (None: every model; SECTION_GROUPS for a section);
    # models that do not read the group reject the key and have None in the validated tree
    description: str = ""  # meaning, symbol and unit [in brackets], citing the seed equation


def _positive(value: float) -> str | None:
    """> 0"""
    return None if value > 0 else f"must be > 0, got {value}"


def _non_negative(value: float) -> str | None:
    """>= 0"""
    return None if value >= 0 else f"must be >= 0, got {value}"


def _one_of(*choices: str) -> Callable[[Any], str | None]:
    def check(value: str) -> str | None:
        return None if value in choices else f"must be one of {list(choices)}, got {value!r}"

    check.__doc__ = f"one of {', '.join(choices)}"
    return check


def _distinct(values: list[float]) -> str | None:
    """distinct positions"""
    if len(set(values)) == len(values):
        return None
    return f"planes must be at distinct positions (T would be singular), got {values}"


def _all_negative(values: list[float]) -> str | None:
    """non-empty, all < 0"""
    if values and all(v < 0 for v in values):
        return None
    return f"must be a non-empty list of negative real poles [1/s], got {values}"


def _lever_arms(values: list[float]) -> str | None:
    """>= 0, positive sum"""
    if all(v >= 0 for v in values) and sum(values) > 0:
        return None
    return f"must be two distances >= 0 with a positive sum, got {values}"


def _terms(value: int) -> str | None:
    """2 to 40"""
    return None if 2 <= value <= 40 else f"must be between 2 and 40, got {value}"


def _all_positive(values: list[float]) -> str | None:
    """all > 0"""
    return None if all(v > 0 for v in values) else f"must all be > 0, got {values}"


def _all_non_negative(values: list[float]) -> str | None:
    """all >= 0"""
    return None if all(v >= 0 for v in values) else f"must all be >= 0, got {values}"


def _increasing_positive(values: list[float]) -> str | None:
    """> 0, increasing"""
    pairs = zip(values, values[1:], strict=False)
    if all(v > 0 for v in values) and all(a < b for a, b in pairs):
        return None
    return f"must be positive and increasing, got {values}"


def _open_angle(value: float) -> str | None:
    """in (0, 90)"""
    return None if 0 < value < 90 else f"must be in (0, 90) deg, got {value}"


def _unit_margin(value: float) -> str | None:
    """in [0, 1)"""
    return None if 0 <= value < 1 else f"must be in [0, 1), got {value}"


RECOLLOCATION_MODES = ("auto", "static", "observer")
#: key groups read by the models with the four bench axes and by those with axial plane
#: positions (amb_plant.models: a model type's bench_axes, plane_positions)
BENCH_GROUP = "bench"
PLANES_GROUP = "planes"
#: entry-point group of the controller types (amb_controller's setup.py: one entry each)
CONTROLLER_GROUP = "amb_controller.controllers"


@functools.cache
def controller_types() -> tuple[str, ...]:
    """The installed controller types: names in the CONTROLLER_GROUP entry points (package
    metadata only, nothing is imported), sorted; read once per process (a scan of sys.path
    takes about 6 ms)."""
    from importlib.metadata import entry_points

    return tuple(sorted({ep.name for ep in entry_points(group=CONTROLLER_GROUP)}))


def _controller_type(value: str) -> str | None:
    """an installed controller type (any without amb_controller)"""
    types = controller_types()
    if not types or value in types:
        return None
    return f"must be one of the installed controllers {list(types)}, got {value!r}"


def _registered_model(value: str) -> str | None:
    """a registered model type"""
    from amb_plant.models import model_types  # the models import this module

    names = list(model_types())
    return None if value in names else f"must be one of {names}, got {value!r}"


CONTROLLER_INPUTS = ("collocated", "raw")

SCHEMA: dict[str, Field] = {
    "model": Field("str", check=_registered_model,
                   description=("structural model, a registered model type: rigid_rotor (seed "
                                "000), flexible_beam (seed 002 eqs. 1-10), rfe (seed 001 §2), "
                                "matrices, or a plug-in's")),
    "rotor.mass": Field("float", check=_positive, group="rigid",
                        description="m, rotor mass [kg]"),
    "rotor.inertia_transverse": Field("float", check=_positive, group="rigid",
                                      description=("I_x = I_y, transverse moment of inertia [kg "
                                                   "m²]")),
    "rotor.inertia_polar": Field("float", check=_non_negative, group="rigid",
                                 description=("I_z, polar moment of inertia (gyroscopic coupling)"
                                              " [kg m²]")),
    "rotor.speed": Field("float", required=False, default=0.0, group=BENCH_GROUP,
                         description="Ω, rotor speed (start speed of a speed_ramp) [rad/s]"),
    "bearings.positions": Field("floats", length=2, check=_distinct, group=PLANES_GROUP,
                                description=("signed axial positions of bearing planes a, b "
                                             "(rigid_rotor: from the mass centre; flexible_beam: "
                                             "z from the left shaft end) [m]")),
    "bearings.k_s": Field("float", check=_non_negative, group=BENCH_GROUP,
                          description="position stiffness k_s of F = k_i i + k_s x [N/m]"),
    "bearings.k_i": Field("float", check=_positive, group=BENCH_GROUP,
                          description="current stiffness k_i [N/A]"),
    "bearings.current_limit": Field("float", check=_positive, group=BENCH_GROUP,
                                    description="control current limit per axis [A]"),
    "sensors.positions": Field("floats", length=2, check=_distinct, group=PLANES_GROUP,
                               description=("signed axial positions of sensor planes c, d (as "
                                            "bearings.positions) [m]")),
    "sensors.velocity": Field("bool", required=False, default=True, group=BENCH_GROUP,
                              description="the sensors also deliver velocities"),
    "controller.type": Field("str", required=False, default="pd",
                             check=_controller_type,
                             description=("controller type: pd (seed 000 eq. 17), lqr (discrete "
                                          "LQR + estimator), smc (seed 002 sliding mode) or a "
                                          "plugin's name")),
    "controller.input": Field("str", required=False, default="collocated",
                              check=_one_of(*CONTROLLER_INPUTS),
                              description=("collocated (after recollocation) or raw (sensor "
                                           "planes)")),
    "controller.k_p": Field("float", required=False, check=_positive,
                            description=("PD proportional gain [A/m] (default 1.5 k_s / k_i, seed"
                                         " 000 §3.1)")),
    "controller.k_d": Field("float", required=False, check=_non_negative,
                            description="PD derivative gain [A s/m] (default 0.001 k_p)"),
    "controller.derivative_filter": Field("float", required=False, default=2.0e-4,
                                          check=_non_negative,
                                          description=("time constant of the filtered difference "
                                                       "used when no velocity is measured [s]")),
    # controller.type lqr (amb_controller.lqr.LQRController)
    "controller.q_position": Field("float", required=False, default=1.0e11, check=_positive,
                                   description=("lqr: weight on the bearing-plane displacements "
                                                "in Σ xᵀQx + uᵀRu on the ZOH plant [1/m²]")),
    "controller.q_velocity": Field("float", required=False, default=0.0, check=_non_negative,
                                   description=("lqr: weight on the bearing-plane velocities "
                                                "[s²/m²]")),
    "controller.r": Field("float", required=False, default=1.0, check=_positive,
                          description="lqr: weight on each coil current [1/A²]"),
    "controller.integral": Field("bool", required=False, default=False,
                                 description=("lqr: integral action on the bearing-plane "
                                              "displacements")),
    "controller.q_integral": Field("float", required=False, default=1.0e15, check=_positive,
                                   description=("lqr: weight on the time integrals of the "
                                                "displacements [1/(m² s²)]")),
    "controller.estimator": Field("str", required=False, default="kalman",
                                  check=_one_of("kalman", "luenberger"),
                                  description=("lqr: full-order estimator, kalman (steady state) "
                                               "or luenberger (estimator_poles)")),
    "controller.process_noise": Field("float", required=False, default=1.0, check=_positive,
                                      description=("lqr Kalman: std of a force held over a sample"
                                                   " at each bearing axis [N]")),
    "controller.position_noise": Field("float", required=False, default=1.0e-7,
                                       check=_positive,
                                       description="lqr Kalman: std of each sensor position [m]"),
    "controller.velocity_noise": Field("float", required=False, default=1.0e-4,
                                       check=_positive,
                                       description=("lqr Kalman: std of each sensor velocity "
                                                    "[m/s]")),
    "controller.estimator_poles": Field("floats", required=False, check=_all_negative,
                                        description=("lqr Luenberger: estimator poles, repeated "
                                                     "cyclically to the plant order (required "
                                                     "with luenberger) [1/s]")),
    "controller.design_speed": Field("float", required=False,
                                     description=("rotor speed of the design model (default "
                                                  "rotor.speed) [rad/s]")),
    "recollocation.mode": Field("str", required=False, default="auto",
                                check=_one_of(*RECOLLOCATION_MODES),
                                description=("auto (static when P_r has the zero blocks of seed "
                                             "000 eq. 85, else observer), static (eq. 14) or "
                                             "observer (eqs. 73-76)")),
    "recollocation.observer_poles": Field("floats", required=False, check=_all_negative,
                                          description=("reduced-order observer poles, n - m "
                                                       "negative reals (default evenly from -2000"
                                                       " to -2600) [1/s]")),
    "sample_time": Field("float", check=_positive,
                         description="control sample period [s]"),
    "plant.integration_step": Field("float", required=False, check=_positive,
                                    description=("plant step; sample_time must be a whole "
                                                 "multiple (default sample_time) [s]")),
    # --- structural models (flexible_beam, rfe, matrices) --------------------------------
    # flexible_beam: seed 002 eqs. (1)-(10) (amb_plant.flexible_rotor); z from the left end
    "beam.length": Field("float", check=_positive,
                         description="L, shaft length [m]"),
    "beam.mass_per_length": Field("float", check=_positive,
                                  description="m, shaft mass per length [kg/m]"),
    "beam.EI": Field("float", check=_positive,
                     description="EI, bending stiffness [N m²]"),
    "beam.damping_cd": Field("float", required=False, default=0.0, check=_non_negative,
                             description="C_D of the damping matrix C_D K [s]"),
    "beam.galerkin_terms": Field("int", required=False, default=10, check=_terms,
                                 description=("N, free-free beam eigenfunctions per plane (seed "
                                              "002 eq. 5)")),
    "beam.reduction": Field("str", required=False, default="none",
                            check=_one_of("none", "modal"),
                            description=("none (full Galerkin model on the bench) or modal "
                                         "(retained normal modes, seed 002 eq. 8)")),
    "beam.retained_modes": Field("int", required=False, default=3, check=_terms,
                                 description=("n, retained modes per plane for modal and the "
                                              "reduced model (3: 2 rigid + 1 flexible)")),
    "disks.positions": Field("floats", required=False, default=[],
                             description="axial z of each rigid disk from the left shaft end [m]"),
    "disks.masses": Field("floats", required=False, default=[], check=_all_positive,
                          description="disk masses [kg]"),
    "disks.inertia_transverse": Field("floats", required=False, default=[],
                                      check=_all_non_negative,
                                      description="I_t of each disk about a diameter [kg m²]"),
    "disks.inertia_polar": Field("floats", required=False, default=[],
                                 check=_all_non_negative,
                                 description="I_p of each disk (gyroscopic) [kg m²]"),
    "disks.unbalanced": Field("int", required=False, default=0,
                              description=("index of the disk carrying the unbalance "
                                           "(B_unbalance, D of seed 002 eq. 9)")),
    # rfe: seed 001 §2 eqs. (1)-(8) (amb_plant.rfe), one translation per rigid element
    "rfe.masses": Field("floats", check=_all_non_negative,
                        description=("mass of each rigid element; elements of given motion may "
                                     "have 0 [kg]")),
    "rfe.given": Field("ints", required=False, default=[],
                       description=("indices of the elements with given (kinematic) motion, e.g. "
                                    "the ground")),
    "rfe.sde.first": Field("ints",
                           description=("first element index joined by each spring-damping "
                                        "element")),
    "rfe.sde.second": Field("ints",
                            description=("second element index joined by each spring-damping "
                                         "element")),
    "rfe.sde.stiffness": Field("floats", check=_all_non_negative,
                               description="k of each spring-damping element [N/m]"),
    "rfe.sde.damping": Field("floats", required=False, check=_all_non_negative,
                             description="b of each spring-damping element (default 0) [N s/m]"),
    "rfe.inputs": Field("ints", required=False, default=[],
                        description=("elements where the control forces u act (default: every "
                                     "unknown element)")),
    # matrices: M q'' + (C + Omega G) q' + K q = B F (amb_plant.matrix_model)
    "matrices.M": Field("matrix",
                        description=("n x n mass matrix (symmetric, positive definite) [kg, kg "
                                     "m²]")),
    "matrices.C": Field("matrix", required=False,
                        description=("n x n damping matrix (symmetric, positive semidefinite; "
                                     "default 0) [N s/m]")),
    "matrices.G": Field("matrix", required=False,
                        description=("n x n gyroscopic matrix per unit speed, times rotor.speed "
                                     "(skew; default 0) [kg m²]")),
    "matrices.K": Field("matrix",
                        description="n x n stiffness matrix (symmetric) [N/m]"),
    "matrices.B": Field("matrix",
                        description=("n x 4 generalized forces of unit forces at x_a, x_b, y_a, "
                                     "y_b")),
    "matrices.C_sensor": Field("matrix",
                               description="4 x n displacements at x_c, x_d, y_c, y_d"),
    "matrices.C_actuator": Field("matrix", required=False,
                                 description=("4 x n displacements at the bearing axes (default "
                                              "Bᵀ)")),
    "matrices.B_unbalance": Field("matrix", required=False,
                                  description=("n x 2 generalized forces of unit unbalance forces"
                                               " in x, y")),
    # --- bearings, amplifier, sensors, unbalance, touchdown ------------------------------
    # magnets: seed 002 Appendix A.1-A.3 (amb_plant.magnets)
    "magnets.air_gap": Field("float", required=False, check=_positive,
                             description="h_0, nominal air gap (seed 002 A.1) [m]"),
    "magnets.pole_area": Field("float", required=False, check=_positive,
                               description="A_p, face area per pole [m²]"),
    "magnets.turns": Field("float", required=False, check=_positive,
                           description="N_p, turns per coil"),
    "magnets.angle": Field("float", required=False, default=45.0, check=_open_angle,
                           description="θ, magnet axes from the vertical [deg]"),
    "magnets.mu_0": Field("float", required=False, default=1.258e-6, check=_positive,
                          description="μ_0 as printed in seed 002 Table I [N/A²]"),
    "magnets.bias_current": Field("float", required=False, check=_positive,
                                  description=("I_0, bias current of the bottom magnets; I_b2 "
                                               "follows from A.2 [A]")),
    "magnets.supported_mass": Field("float", required=False, check=_non_negative,
                                    description=("m_t, the mass whose weight the bearings carry "
                                                 "[kg]")),
    "magnets.lever_arms": Field("floats", required=False, length=2, check=_lever_arms,
                                description=("[l_1, l_2], distances of bearings a, b from the "
                                             "mass centre (default equal) [m]")),
    "magnets.gravity": Field("float", required=False, default=9.81, check=_non_negative,
                             description="g (0: no weight, I_b2 = I_0) [m/s²]"),
    "bearings.law": Field("str", required=False, default="linear",
                          check=_one_of("linear", "nonlinear"),
                          description=("linear (F = k_i i + k_s x) or nonlinear (magnet law seed "
                                       "002 A.1, needs the magnets keys)")),
    # amplifier, sensors, unbalance, speed ramp, touchdown (amb_plant.simulator and its parts)
    "amplifier.current_limit": Field("float", required=False, check=_positive,
                                     description=("commanded currents are clipped to ± this "
                                                  "(default none) [A]")),
    "amplifier.bandwidth": Field("float", required=False, check=_positive,
                                 description=("-3 dB bandwidth f_c of the first-order lag di/dt ="
                                              " (i_cmd - i)/τ, τ = 1/(2π f_c); adds 4 states "
                                              "(default ideal) [Hz]")),
    "sensors.gain": Field("float", required=False, default=1.0, check=_positive,
                          description=("calibration factor on measured displacements and "
                                       "velocities")),
    "sensors.noise": Field("float", required=False, default=0.0, check=_non_negative,
                           description="std of the position noise, one draw per sample [m]"),
    "sensors.velocity_noise": Field("float", required=False, default=0.0, check=_non_negative,
                                    description="std of the velocity noise [m/s]"),
    "sensors.quantization": Field("float", required=False, default=0.0, check=_non_negative,
                                  description="position resolution (LSB); 0: none [m]"),
    "sensors.seed": Field("int", required=False, default=0,
                          description="seed of the noise generator (same seed, same run)"),
    "unbalance.mass": Field("float", required=False, default=0.0, check=_non_negative,
                            description=("ρ, unbalance mass on the unbalanced disk (rigid rotor: "
                                         "at the mass centre) [kg]")),
    "unbalance.eccentricity": Field("float", required=False, default=0.0, check=_non_negative,
                                    description=("e; force ρ e Ω² (cos Ωt, sin Ωt) (seed 002 eq. "
                                                 "4) [m]")),
    "unbalance.phase": Field("float", required=False, default=0.0,
                             description="angular position of the unbalance at t = 0 [deg]"),
    "speed_ramp.rate": Field("float", required=False, default=0.0,
                             description=("α: Ω(t) = rotor.speed + α t, its sign that of "
                                          "speed_ramp.target - rotor.speed [rad/s²]")),
    "speed_ramp.target": Field("float", required=False,
                               description=("speed where the ramp ends and is held (required when"
                                            " the rate is not 0) [rad/s]")),
    "touchdown.clearance": Field("float", required=False, check=_positive,
                                 description=("radial clearance c of the touchdown rings, < 0.95 "
                                              "magnets.air_gap (unset: no rings) [m]")),
    "touchdown.positions": Field("floats", required=False, length=2, check=_distinct,
                                 description=("axial z of the two rings, planes a, b (default the"
                                              " bearing planes) [m]")),
    "touchdown.stiffness": Field("float", required=False, default=1.0e8, check=_positive,
                                 description="contact stiffness k [N/m]"),
    "touchdown.damping": Field("float", required=False, default=2.0e3, check=_non_negative,
                               description="contact damping d [N s/m]"),
    "touchdown.friction": Field("float", required=False, default=0.1, check=_non_negative,
                                description="Coulomb friction coefficient μ"),
    "touchdown.journal_radius": Field("float", required=False, default=0.0,
                                      check=_non_negative,
                                      description="R: rotor surface speed Ω R in the slip [m]"),
    "touchdown.slip_velocity": Field("float", required=False, default=1.0e-3,
                                     check=_positive,
                                     description=("v_eps of the regularized friction sign v / "
                                                  "sqrt(v² + v_eps²) [m/s]")),
    # --- runtime switching, watchdog, command source, excitation, assessment -------------
    # runtime controller switch (amb_controller.switching), watchdog, command source
    "switching.max_current_step": Field("float", required=False, default=0.5, check=_positive,
                                        description=("bound on the current step per axis at a "
                                                     "controller switch [A]")),
    "switching.min_stability_margin": Field("float", required=False, default=5.0,
                                            check=_non_negative,
                                            description=("least decay rate -ln(max |z|)/T of the "
                                                         "candidate's sampled closed loop [1/s]")),
    "switching.transfer_time": Field("float", required=False, default=2.0e-3,
                                     check=_non_negative,
                                     description=("decay time of the bumpless-transfer term (0: "
                                                  "none; an excess step then refuses the switch) "
                                                  "[s]")),
    "watchdog.periods": Field("int", required=False, default=50, check=_positive,
                              description=("sample periods without a valid measurement before the"
                                           " safe output [samples]")),
    "watchdog.min_timeout": Field("float", required=False, default=0.25, check=_positive,
                                  description="least watchdog time [s, wall]"),
    "watchdog.safe_current": Field("floats", required=False, default=[0.0, 0.0, 0.0, 0.0],
                                   length=4,
                                   description=("output per bearing axis while the watchdog is "
                                                "tripped [A]")),
    "command_source.release_after": Field("float", required=False, default=1.0,
                                          check=_positive,
                                          description=("silence of the active /amb/currents "
                                                       "source before another may take over [s, "
                                                       "wall]")),
    # excitation added to the control error (amb_controller.excitation) and the
    # assessment of recordings (amb_bench.bag.assess)
    "excitation.type": Field("str", required=False, default="none",
                             check=_one_of("none", "chirp", "swept_sine"),
                             description=("test signal added to the control error: none, chirp "
                                          "(linear sweep) or swept_sine (logarithmic sweep)")),
    "excitation.axis": Field("str", required=False, default="all",
                             description=("one controller input axis (e.g. x_a) or all (one after"
                                          " the other)")),
    "excitation.amplitude": Field("float", required=False, default=2.0e-6, check=_positive,
                                  description="amplitude of the test signal [m]"),
    "excitation.f_start": Field("float", required=False, default=20.0, check=_positive,
                                description="start frequency, < f_stop [Hz]"),
    "excitation.f_stop": Field("float", required=False, default=2000.0, check=_positive,
                               description="stop frequency, below Nyquist [Hz]"),
    "excitation.period": Field("float", required=False, default=0.05, check=_positive,
                               description="duration of one sweep, at least 8 samples [s]"),
    "excitation.repeats": Field("int", required=False, default=4, check=_positive,
                                description="periods per axis; the estimator drops the first"),
    "excitation.start": Field("float", required=False, default=0.0, check=_non_negative,
                              description="sim time of the first period [s]"),
    "excitation.seed": Field("int", required=False, default=0,
                             description="seed of the start phase"),
    "assessment.clearance": Field("float", required=False, check=_positive,
                                  description=("minimum radial clearance for the zones (default "
                                               "touchdown.clearance, else 2.5e-4) [m]")),
    "assessment.zones": Field("floats", required=False, default=[0.3, 0.4, 0.5], length=3,
                              check=_increasing_positive,
                              description=("ISO 14839-2 zone limits A/B, B/C, C/D as fractions of"
                                           " the clearance")),
    "assessment.sensitivity_zones": Field("floats", required=False, default=[3.0, 4.0, 5.0],
                                          length=3, check=_increasing_positive,
                                          description=("ISO 14839-3 limits of the peak |S| (9.5, "
                                                       "12.0, 14.0 dB by default)")),
    "assessment.settling_band": Field("float", required=False, default=0.02,
                                      check=_unit_margin,
                                      description="settling band as a fraction of the peak"),
    # --- sliding-mode controller and coil currents (amb_controller.smc) ------------------
    "smc.lambda": Field("float", required=False, default=1000.0, check=_positive,
                        description=("λ of the four sliding hyperplanes (seed 002 eqs. 11-16) "
                                     "[rad/s]")),
    "smc.eta": Field("float", required=False, default=0.5, check=_positive,
                     description="η of seed 002 eq. 27 [N/kg]"),
    "smc.unbalance_bound": Field("float", required=False, check=_non_negative,
                                 description=("bound on each component of F_d in eqs. 27-28 "
                                              "(default ρ e Ω² at the design speed) [N]")),
    "smc.initial_state_bound": Field("floats", required=False, default=[],
                                     check=_all_non_negative,
                                     description=("bound on |X_0 - X̂_0| per design state, "
                                                  "missing states 0 [m, m/s]")),
    "smc.currents": Field("str", required=False, default="linear",
                          check=_one_of("linear", "nonlinear"),
                          description=("linear (seed 002 A.3) or nonlinear (A.6-A.9 with the "
                                       "magnets keys) coil currents")),
    "smc.design_model": Field("str", required=False, default="reduced",
                              check=_one_of("reduced", "full"),
                              description=("reduced (flexible_beam: retained modes of seed 002 "
                                           "eqs. 7-10) or full (the bench model)")),
}

# Key groups of whole sections (a Field's own ``group`` takes precedence).
SECTION_GROUPS: dict[str, str] = {
    "controller": BENCH_GROUP, "recollocation": BENCH_GROUP, "sample_time": BENCH_GROUP,
    "plant": BENCH_GROUP, "beam": "beam", "disks": "beam", "rfe": "rfe", "matrices": "matrices",
}


@functools.cache
def schema() -> dict[str, Field]:
    """SCHEMA with the keys the registered model types add (``schema`` of a model class;
    group: the key's top-level section unless its Field names one)."""
    from amb_plant.models import model_types

    full = dict(SCHEMA)
    for model in model_types().values():
        for key, field in model.schema.items():
            full[key] = field if field.group else dataclasses.replace(
                field, group=key.split(".")[0])
    return full


def key_group(key: str) -> str | None:
    """The group of a dotted key (None: every model reads it)."""
    field = schema()[key]
    return field.group if field.group is not None else SECTION_GROUPS.get(key.split(".")[0])


def key_models(key: str) -> tuple[str, ...] | None:
    """The registered models that use a dotted key (None: every model)."""
    from amb_plant.models import key_groups, model_types

    group = key_group(key)
    if group is None:
        return None
    return tuple(name for name, model in model_types().items() if group in key_groups(model))


@dataclass(frozen=True)
class RotorConfig:
    mass: float | None  # m [kg] (rigid_rotor; None for the other models)
    inertia_transverse: float | None  # I_x = I_y [kg m^2] (rigid_rotor)
    inertia_polar: float | None  # I_z [kg m^2] (rigid_rotor)
    speed: float  # Omega [rad/s]


@dataclass(frozen=True)
class BearingsConfig:
    positions: tuple[float, float] | None  # axial z of planes a, b [m] (None: matrices)
    k_s: float  # position stiffness [N/m]
    k_i: float  # current stiffness [N/A]
    current_limit: float  # [A]


@dataclass(frozen=True)
class SensorsConfig:
    positions: tuple[float, float] | None  # axial z of planes c, d [m] (None: matrices)
    velocity: bool  # velocities measured too
    gain: float = 1.0  # calibration factor on the measured displacement and velocity
    noise: float = 0.0  # std of the position noise [m] (seeded, one draw per sample)
    velocity_noise: float = 0.0  # std of the velocity noise [m/s]
    quantization: float = 0.0  # position resolution (LSB) [m]; 0: none
    seed: int = 0  # seed of the noise generator


@dataclass(frozen=True)
class ControllerConfig:
    type: str
    input: str  # "collocated" or "raw"
    k_p: float  # [A/m]
    k_d: float  # [A s/m]
    derivative_filter: float  # [s]
    # lqr: weights of sum x^T Q x + u^T R u on the ZOH plant, estimator, integral action
    q_position: float  # [1/m^2] on bearing-plane displacements
    q_velocity: float  # [s^2/m^2] on bearing-plane velocities
    r: float  # [1/A^2] on each coil current
    integral: bool  # integral action on the bearing-plane displacements
    q_integral: float  # [1/(m^2 s^2)] on their time integrals
    estimator: str  # kalman (steady state) | luenberger (estimator_poles)
    process_noise: float  # [N] std of a force held over a sample at each bearing axis
    position_noise: float  # [m] std of each sensor position
    velocity_noise: float  # [m/s] std of each sensor velocity
    estimator_poles: tuple[float, ...] | list[float] | None  # [1/s], luenberger
    design_speed: float | None  # [rad/s] speed of the design model (None: rotor.speed)


@dataclass(frozen=True)
class RecollocationConfig:
    mode: str  # "auto": static when P_r has the zero blocks of eq. (85), else observer
    observer_poles: tuple[float, ...] | None  # reduced-order observer poles [1/s]


@dataclass(frozen=True)
class BenchConfig:
    """A validated bench config."""

    model: str
    # the bench sections are None for models without the bench axes (model rfe)
    rotor: RotorConfig | None
    bearings: BearingsConfig | None
    sensors: SensorsConfig | None
    controller: ControllerConfig | None
    recollocation: RecollocationConfig | None
    sample_time: float | None  # control sample period [s]
    integration_step: float | None  # plant integration step [s]
    source: str  # built-in name or file path it was loaded from
    raw: Mapping[str, Any]  # the validated tree, with defaults filled in

    def section(self, name: str) -> Mapping[str, Any]:
        """The validated (defaults filled) subtree of a top-level key, e.g. ``"magnets"``."""
        return self.raw.get(name, {})

    @property
    def substeps(self) -> int:
        """Plant integration steps per control sample."""
        return round(self.sample_time / self.integration_step)


def builtin_names() -> list[str]:
    """Names of the configs shipped with amb_plant."""
    folder = resources.files("amb_plant") / "configs"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_config(name_or_path: str, overrides: Iterable[str] = ()) -> BenchConfig:
    """Load a built-in config by name or a user file by path, apply overrides, validate."""
    tree = _read_tree(name_or_path)
    for item in overrides:
        key, value = parse_override(item)
        _set_dotted(tree, key, value)
    return config_from_tree(tree, source=name_or_path)


def replace_keys(config: BenchConfig, values: Mapping[str, Any]) -> BenchConfig:
    """A copy of a config with some dotted keys replaced, validated again."""
    tree = copy.deepcopy(dict(config.raw))
    for key, value in values.items():
        if key not in schema():
            raise ConfigError(f"{key}: unknown key")
        _set_dotted(tree, key, value)
    return config_from_tree(tree, source=config.source)


def parse_override(item: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE`` into a known dotted key and its YAML value."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"override {item!r}: expected KEY=VALUE")
    if key not in schema():
        raise ConfigError(f"{key}: unknown key (known: {', '.join(schema())})")
    try:
        return key, yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{key}: value {text!r} is not valid YAML ({exc})") from None


def config_from_tree(tree: Mapping[str, Any], source: str = "<dict>") -> BenchConfig:
    """Validate a nested mapping (as read from YAML) and build a BenchConfig."""
    if not isinstance(tree, Mapping):
        raise ConfigError(f"{source}: top level must be a mapping")
    flat = _flatten(tree)
    fields = schema()
    for key in flat:
        if key not in fields:
            raise ConfigError(f"{key}: unknown key")
    model = _leaf("model", fields["model"], flat)
    from amb_plant.models import key_groups, model_type

    groups = key_groups(model_type(model))
    for key in flat:
        if flat[key] is not None and key_group(key) not in (None, *groups):
            raise ConfigError(f"{key}: not used by model {model!r} "
                              f"(only by {', '.join(key_models(key))})")
    values = {key: _leaf(key, field, flat) if key_group(key) in (None, *groups) else None
              for key, field in fields.items()}
    _fill_derived(values)
    _check_cross_fields(values)
    return _build(values, source)


def _bench_axes(values: Mapping[str, Any]) -> bool:
    from amb_plant.models import model_type

    return model_type(values["model"]).bench_axes


def _read_tree(name_or_path: str) -> dict[str, Any]:
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ConfigError(f"{name_or_path}: no such config file")
        text = path.read_text(encoding="utf-8", errors="replace")
    elif name_or_path in builtin_names():
        text = (resources.files("amb_plant") / "configs" / f"{name_or_path}.yaml").read_text()
    else:
        raise ConfigError(
            f"{name_or_path}: neither a config file nor a built-in config "
            f"(built-in: {', '.join(builtin_names())})")
    try:
        tree = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{name_or_path}: not valid YAML ({exc})") from None
    if not isinstance(tree, dict):
        raise ConfigError(f"{name_or_path}: top level must be a mapping")
    return tree


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and dotted not in schema():
            flat.update(_flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def _set_dotted(tree: dict[str, Any], key: str, value: Any) -> None:
    node = tree
    *parents, leaf = key.split(".")
    for part in parents:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{key}: parent {part!r} is not a mapping")
    node[leaf] = value


def _leaf(key: str, field: Field, flat: Mapping[str, Any]) -> Any:
    if flat.get(key) is None:
        if field.required:
            raise ConfigError(f"{key}: missing")
        return copy.copy(field.default)
    value = _coerce(key, field, flat[key])
    if field.check is not None and (complaint := field.check(value)):
        raise ConfigError(f"{key}: {complaint}")
    return value


def _coerce(key: str, field: Field, value: Any) -> Any:
    if field.kind == "float":
        return _finite_float(key, value)
    if field.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: must be an integer, got {value!r}")
        return value
    if field.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: must be true or false, got {value!r}")
        return value
    if field.kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{key}: must be a string, got {value!r}")
        return value
    if field.kind == "matrix":
        return _matrix(key, value)
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{key}: must be a list of numbers, got {value!r}")
    if field.length is not None and len(value) != field.length:
        raise ConfigError(f"{key}: must have {field.length} entries, got {len(value)}")
    if field.kind == "ints":
        if any(isinstance(v, bool) or not isinstance(v, int) for v in value):
            raise ConfigError(f"{key}: must be a list of integers, got {value!r}")
        return list(value)
    return [_finite_float(key, v) for v in value]


def _matrix(key: str, value: Any) -> list[list[float]]:
    """A non-empty list of equally long rows of finite numbers."""
    if (not isinstance(value, list | tuple) or not value
            or not all(isinstance(row, list | tuple) and row for row in value)):
        raise ConfigError(f"{key}: must be a matrix (a list of rows), got {value!r}")
    if len({len(row) for row in value}) != 1:
        raise ConfigError(f"{key}: rows must have equal lengths, got "
                          f"{[len(row) for row in value]}")
    return [[_finite_float(key, v) for v in row] for row in value]


def _finite_float(key: str, value: Any) -> float:
    if isinstance(value, str):  # PyYAML reads 1e-4 (no dot) as a string
        try:
            value = float(value)
        except ValueError:
            raise ConfigError(f"{key}: must be a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{key}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key}: must be finite, got {value}")
    return float(value)


def _fill_derived(values: dict[str, Any]) -> None:
    """Defaults that depend on other keys: PD gains of seed 000 §3.1, integration step."""
    if not _bench_axes(values):
        return
    if values["controller.k_p"] is None:
        values["controller.k_p"] = 1.5 * values["bearings.k_s"] / values["bearings.k_i"]
    if values["controller.k_d"] is None:
        values["controller.k_d"] = 0.001 * values["controller.k_p"]
    if values["plant.integration_step"] is None:
        values["plant.integration_step"] = values["sample_time"]


def _check_cross_fields(values: Mapping[str, Any]) -> None:
    _check_structural_model(values)
    if not _bench_axes(values):
        return
    ratio = values["sample_time"] / values["plant.integration_step"]
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ConfigError(
            f"plant.integration_step: sample_time {values['sample_time']} must be a whole "
            f"multiple of it, got {values['plant.integration_step']}")
    _check_plant_physics(values)


def _check_plant_physics(values: Mapping[str, Any]) -> None:
    """Bearing law, speed ramp and touchdown keys that only make sense together."""
    if values["bearings.law"] == "nonlinear":
        for key in ("air_gap", "pole_area", "turns", "bias_current", "supported_mass"):
            if values[f"magnets.{key}"] is None:
                raise ConfigError(f"magnets.{key}: missing (bearings.law nonlinear needs it)")
        from amb_plant.magnets import magnet_bearings  # imports this module

        magnet_bearings({key.split(".", 1)[1]: value for key, value in values.items()
                         if key.startswith("magnets.")})  # (A.2) bias feasible: no NaN I_b2
    rate, target, speed = (values["speed_ramp.rate"], values["speed_ramp.target"],
                           values["rotor.speed"])
    if rate != 0 and target is None:
        raise ConfigError("speed_ramp.target: missing (speed_ramp.rate is not 0)")
    from amb_plant.disturbance import SpeedProfile  # imports this module

    SpeedProfile(speed, rate, target)  # refuses a ramp that points away from its target
    clearance, gap = values["touchdown.clearance"], values["magnets.air_gap"]
    if clearance is not None and gap is not None and clearance >= 0.95 * gap:
        raise ConfigError(f"touchdown.clearance: must be < 0.95 magnets.air_gap = "
                          f"{0.95 * gap} (the rotor must not reach the magnets), got {clearance}")


def _check_structural_model(values: Mapping[str, Any]) -> None:
    """The model type's checks across keys (shapes, positions, lists); a bench model without
    plane positions needs ``controller.input: raw``."""
    from amb_plant.models import model_type

    model = model_type(values["model"])
    model.check_config(values)
    if model.bench_axes and not model.plane_positions \
            and values["controller.input"] == "collocated":
        raise ConfigError(f"controller.input: must be raw for model {values['model']!r} (no "
                          f"plane positions for the recollocation)")


def _build(values: Mapping[str, Any], source: str) -> BenchConfig:
    tree: dict[str, Any] = {}
    for key, value in values.items():
        _set_dotted(tree, key, value)
    if not _bench_axes(values):  # e.g. rfe: analysis only, no bench sections
        return BenchConfig(model=values["model"], rotor=None, bearings=None, sensors=None,
                           controller=None, recollocation=None, sample_time=None,
                           integration_step=None, source=source, raw=tree)
    return BenchConfig(
        model=values["model"],
        rotor=RotorConfig(**tree["rotor"]),
        bearings=BearingsConfig(
            positions=_pair(tree["bearings"]["positions"]),
            k_s=tree["bearings"]["k_s"],
            k_i=tree["bearings"]["k_i"],
            current_limit=tree["bearings"]["current_limit"],
        ),
        sensors=SensorsConfig(positions=_pair(tree["sensors"]["positions"]),
                              **{k: v for k, v in tree["sensors"].items() if k != "positions"}),
        controller=ControllerConfig(**tree["controller"]),
        recollocation=RecollocationConfig(
            mode=tree["recollocation"]["mode"],
            observer_poles=None if tree["recollocation"]["observer_poles"] is None
            else tuple(tree["recollocation"]["observer_poles"])),
        sample_time=values["sample_time"],
        integration_step=values["plant.integration_step"],
        source=source,
        raw=tree,
    )


def _pair(values: list[float] | None) -> tuple[float, float] | None:
    return None if values is None else tuple(values)
