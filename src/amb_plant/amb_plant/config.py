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
    check: Callable[[Any], str | None] | None = None  # returns a complaint or None
    length: int | None = None  # for "floats", "ints"
    group: str | None = None  # key group (None: every model; SECTION_GROUPS for a section);
    # models that do not read the group reject the key and have None in the validated tree


def _positive(value: float) -> str | None:
    return None if value > 0 else f"must be > 0, got {value}"


def _non_negative(value: float) -> str | None:
    return None if value >= 0 else f"must be >= 0, got {value}"


def _one_of(*choices: str) -> Callable[[Any], str | None]:
    def check(value: str) -> str | None:
        return None if value in choices else f"must be one of {list(choices)}, got {value!r}"

    return check


def _distinct(values: list[float]) -> str | None:
    if len(set(values)) == len(values):
        return None
    return f"planes must be at distinct positions (T would be singular), got {values}"


def _all_negative(values: list[float]) -> str | None:
    if values and all(v < 0 for v in values):
        return None
    return f"must be a non-empty list of negative real poles [1/s], got {values}"


def _lever_arms(values: list[float]) -> str | None:
    if all(v >= 0 for v in values) and sum(values) > 0:
        return None
    return f"must be two distances >= 0 with a positive sum, got {values}"


def _terms(value: int) -> str | None:
    return None if 2 <= value <= 40 else f"must be between 2 and 40, got {value}"


def _all_positive(values: list[float]) -> str | None:
    return None if all(v > 0 for v in values) else f"must all be > 0, got {values}"


def _all_non_negative(values: list[float]) -> str | None:
    return None if all(v >= 0 for v in values) else f"must all be >= 0, got {values}"


def _increasing_positive(values: list[float]) -> str | None:
    pairs = zip(values, values[1:], strict=False)
    if all(v > 0 for v in values) and all(a < b for a, b in pairs):
        return None
    return f"must be positive and increasing, got {values}"


def _open_angle(value: float) -> str | None:
    return None if 0 < value < 90 else f"must be in (0, 90) deg, got {value}"


def _unit_margin(value: float) -> str | None:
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
    """One of the installed types; anything when none is installed (no amb_controller)."""
    types = controller_types()
    if not types or value in types:
        return None
    return f"must be one of the installed controllers {list(types)}, got {value!r}"


def _registered_model(value: str) -> str | None:
    from amb_plant.models import model_types  # the models import this module

    names = list(model_types())
    return None if value in names else f"must be one of {names}, got {value!r}"


CONTROLLER_INPUTS = ("collocated", "raw")

SCHEMA: dict[str, Field] = {
    "model": Field("str", check=_registered_model),
    "rotor.mass": Field("float", check=_positive, group="rigid"),
    "rotor.inertia_transverse": Field("float", check=_positive, group="rigid"),
    "rotor.inertia_polar": Field("float", check=_non_negative, group="rigid"),
    "rotor.speed": Field("float", required=False, default=0.0, group=BENCH_GROUP),
    "bearings.positions": Field("floats", length=2, check=_distinct, group=PLANES_GROUP),
    "bearings.k_s": Field("float", check=_non_negative, group=BENCH_GROUP),
    "bearings.k_i": Field("float", check=_positive, group=BENCH_GROUP),
    "bearings.current_limit": Field("float", check=_positive, group=BENCH_GROUP),
    "sensors.positions": Field("floats", length=2, check=_distinct, group=PLANES_GROUP),
    "sensors.velocity": Field("bool", required=False, default=True, group=BENCH_GROUP),
    "controller.type": Field("str", required=False, default="pd",
                             check=_controller_type),
    "controller.input": Field("str", required=False, default="collocated",
                              check=_one_of(*CONTROLLER_INPUTS)),
    "controller.k_p": Field("float", required=False, check=_positive),
    "controller.k_d": Field("float", required=False, check=_non_negative),
    "controller.derivative_filter": Field("float", required=False, default=2.0e-4,
                                          check=_non_negative),
    # controller.type lqr (amb_controller.lqr.LQRController)
    "controller.q_position": Field("float", required=False, default=1.0e11, check=_positive),
    "controller.q_velocity": Field("float", required=False, default=0.0, check=_non_negative),
    "controller.r": Field("float", required=False, default=1.0, check=_positive),
    "controller.integral": Field("bool", required=False, default=False),
    "controller.q_integral": Field("float", required=False, default=1.0e15, check=_positive),
    "controller.estimator": Field("str", required=False, default="kalman",
                                  check=_one_of("kalman", "luenberger")),
    "controller.process_noise": Field("float", required=False, default=1.0, check=_positive),
    "controller.position_noise": Field("float", required=False, default=1.0e-7,
                                       check=_positive),
    "controller.velocity_noise": Field("float", required=False, default=1.0e-4,
                                       check=_positive),
    "controller.estimator_poles": Field("floats", required=False, check=_all_negative),
    "controller.design_speed": Field("float", required=False),
    "recollocation.mode": Field("str", required=False, default="auto",
                                check=_one_of(*RECOLLOCATION_MODES)),
    "recollocation.observer_poles": Field("floats", required=False, check=_all_negative),
    "sample_time": Field("float", check=_positive),
    "plant.integration_step": Field("float", required=False, check=_positive),
    # --- structural models (flexible_beam, rfe, matrices): issue 4 -----------------------
    # flexible_beam: seed 002 eqs. (1)-(10) (amb_plant.flexible_rotor); z from the left end
    "beam.length": Field("float", check=_positive),
    "beam.mass_per_length": Field("float", check=_positive),
    "beam.EI": Field("float", check=_positive),
    "beam.damping_cd": Field("float", required=False, default=0.0, check=_non_negative),
    "beam.galerkin_terms": Field("int", required=False, default=10, check=_terms),
    "beam.reduction": Field("str", required=False, default="none",
                            check=_one_of("none", "modal")),
    "beam.retained_modes": Field("int", required=False, default=3, check=_terms),
    "disks.positions": Field("floats", required=False, default=[]),
    "disks.masses": Field("floats", required=False, default=[], check=_all_positive),
    "disks.inertia_transverse": Field("floats", required=False, default=[],
                                      check=_all_non_negative),
    "disks.inertia_polar": Field("floats", required=False, default=[],
                                 check=_all_non_negative),
    "disks.unbalanced": Field("int", required=False, default=0),
    # rfe: seed 001 §2 eqs. (1)-(8) (amb_plant.rfe), one translation per rigid element
    "rfe.masses": Field("floats", check=_all_non_negative),
    "rfe.given": Field("ints", required=False, default=[]),
    "rfe.sde.first": Field("ints"),
    "rfe.sde.second": Field("ints"),
    "rfe.sde.stiffness": Field("floats", check=_all_non_negative),
    "rfe.sde.damping": Field("floats", required=False, check=_all_non_negative),
    "rfe.inputs": Field("ints", required=False, default=[]),
    # matrices: M q'' + (C + Omega G) q' + K q = B F (amb_plant.matrix_model)
    "matrices.M": Field("matrix"),
    "matrices.C": Field("matrix", required=False),
    "matrices.G": Field("matrix", required=False),
    "matrices.K": Field("matrix"),
    "matrices.B": Field("matrix"),
    "matrices.C_sensor": Field("matrix"),
    "matrices.C_actuator": Field("matrix", required=False),
    "matrices.B_unbalance": Field("matrix", required=False),
    # --- bearings, amplifier, sensors, unbalance, touchdown: issue 4 ---------------------
    # magnets: seed 002 Appendix A.1-A.3 (amb_plant.magnets)
    "magnets.air_gap": Field("float", required=False, check=_positive),
    "magnets.pole_area": Field("float", required=False, check=_positive),
    "magnets.turns": Field("float", required=False, check=_positive),
    "magnets.angle": Field("float", required=False, default=45.0, check=_open_angle),
    "magnets.mu_0": Field("float", required=False, default=1.258e-6, check=_positive),
    "magnets.bias_current": Field("float", required=False, check=_positive),
    "magnets.supported_mass": Field("float", required=False, check=_non_negative),
    "magnets.lever_arms": Field("floats", required=False, length=2, check=_lever_arms),
    "magnets.gravity": Field("float", required=False, default=9.81, check=_non_negative),
    "bearings.law": Field("str", required=False, default="linear",
                          check=_one_of("linear", "nonlinear")),
    # amplifier, sensors, unbalance, speed ramp, touchdown (amb_plant.simulator and its parts)
    "amplifier.current_limit": Field("float", required=False, check=_positive),
    "amplifier.bandwidth": Field("float", required=False, check=_positive),
    "sensors.gain": Field("float", required=False, default=1.0, check=_positive),
    "sensors.noise": Field("float", required=False, default=0.0, check=_non_negative),
    "sensors.velocity_noise": Field("float", required=False, default=0.0, check=_non_negative),
    "sensors.quantization": Field("float", required=False, default=0.0, check=_non_negative),
    "sensors.seed": Field("int", required=False, default=0),
    "unbalance.mass": Field("float", required=False, default=0.0, check=_non_negative),
    "unbalance.eccentricity": Field("float", required=False, default=0.0, check=_non_negative),
    "unbalance.phase": Field("float", required=False, default=0.0),
    "speed_ramp.rate": Field("float", required=False, default=0.0),
    "speed_ramp.target": Field("float", required=False),
    "touchdown.clearance": Field("float", required=False, check=_positive),
    "touchdown.positions": Field("floats", required=False, length=2, check=_distinct),
    "touchdown.stiffness": Field("float", required=False, default=1.0e8, check=_positive),
    "touchdown.damping": Field("float", required=False, default=2.0e3, check=_non_negative),
    "touchdown.friction": Field("float", required=False, default=0.1, check=_non_negative),
    "touchdown.journal_radius": Field("float", required=False, default=0.0,
                                      check=_non_negative),
    "touchdown.slip_velocity": Field("float", required=False, default=1.0e-3,
                                     check=_positive),
    # --- runtime switching, watchdog, excitation: issue 7 / 8 ----------------------------
    # issue 7: runtime controller switch (amb_controller.switching), watchdog, command source
    "switching.max_current_step": Field("float", required=False, default=0.5, check=_positive),
    "switching.min_stability_margin": Field("float", required=False, default=5.0,
                                            check=_non_negative),
    "switching.transfer_time": Field("float", required=False, default=2.0e-3,
                                     check=_non_negative),
    "watchdog.periods": Field("int", required=False, default=50, check=_positive),
    "watchdog.min_timeout": Field("float", required=False, default=0.25, check=_positive),
    "watchdog.safe_current": Field("floats", required=False, default=[0.0, 0.0, 0.0, 0.0],
                                   length=4),
    "command_source.release_after": Field("float", required=False, default=1.0,
                                          check=_positive),
    # issue 8: excitation added to the control error (amb_controller.excitation) and the
    # assessment of recordings (amb_bench.bag.assess)
    "excitation.type": Field("str", required=False, default="none",
                             check=_one_of("none", "chirp", "swept_sine")),
    "excitation.axis": Field("str", required=False, default="all"),
    "excitation.amplitude": Field("float", required=False, default=2.0e-6, check=_positive),
    "excitation.f_start": Field("float", required=False, default=20.0, check=_positive),
    "excitation.f_stop": Field("float", required=False, default=2000.0, check=_positive),
    "excitation.period": Field("float", required=False, default=0.05, check=_positive),
    "excitation.repeats": Field("int", required=False, default=4, check=_positive),
    "excitation.start": Field("float", required=False, default=0.0, check=_non_negative),
    "excitation.seed": Field("int", required=False, default=0),
    "assessment.clearance": Field("float", required=False, check=_positive),
    "assessment.zones": Field("floats", required=False, default=[0.3, 0.4, 0.5], length=3,
                              check=_increasing_positive),
    "assessment.sensitivity_zones": Field("floats", required=False, default=[3.0, 4.0, 5.0],
                                          length=3, check=_increasing_positive),
    "assessment.settling_band": Field("float", required=False, default=0.02,
                                      check=_unit_margin),
    # --- sliding-mode controller and coil currents: issue 6 (amb_controller.smc) ----------
    "smc.lambda": Field("float", required=False, default=1000.0, check=_positive),
    "smc.eta": Field("float", required=False, default=0.5, check=_positive),
    "smc.unbalance_bound": Field("float", required=False, check=_non_negative),
    "smc.initial_state_bound": Field("floats", required=False, default=[],
                                     check=_all_non_negative),
    "smc.currents": Field("str", required=False, default="linear",
                          check=_one_of("linear", "nonlinear")),
    "smc.design_model": Field("str", required=False, default="reduced",
                              check=_one_of("reduced", "full")),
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
