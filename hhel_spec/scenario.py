"""Scenario files: the single source of every constant of a run (hhel_spec/scenarios/*.yaml).

`load_scenario(name_or_path)` reads a built-in scenario by name (`paper`) or any YAML file,
resolves its `base:` (hhel_spec.documents: a scenario states only what differs from its base),
checks every field (type, finiteness, physical range, unknown keys, missing keys) and returns a
frozen Scenario, or raises ScenarioError naming the file the value came from and the field.
Nothing runs before. `with_parameters` re-validates a scenario after ROS parameters replaced
some of its values.

Gains: a section per algorithm kind of the registry (hhel_spec.registry), holding that
algorithm's gains dataclass; fields with a default may be left out, and a section may be left
out altogether if every field has one (a plug-in's gains). hhel's own gains have no defaults in
code: their values and reasons are in the paper scenario, the base of the others.

Rail surfaces (`adhesion.surfaces`): `{optimal_creep_speed, max_adhesion}` (model exponential,
the default) or `{model: polach, preset: dry|wet}` with any of Polach's parameters overriding the
preset, or all of them without one (hhel_plant/polach.py). Optional sections, all off when
absent: `patches` (surfaces on stretches of track, [m]), `rail_cleaning` (trailing axles of each
bogie see a contaminated surface's mu times a factor), `axle_layout` (axle positions, HXD1
defaults), `load_transfer` (axle loads under traction; hhel_plant.locomotive), `consist`
(several locomotives of this type in the train, coupled through its mass; hhel_plant.train),
`demand` (the driver's demand over time: +1 full traction, -1 full electric brake; +1 throughout
when absent, and then no part of the graph: constant_signals), `electric_brake` (its
force-speed envelope; hhel_plant.locomotive.ElectricBrake), `sanding` (a sander per bogie, its
valves commanded by the sander node of `kind`, whose gains are the section of that kind;
hhel_plant.sanding), `true_axles` (the plant's true r_i, J_i and torque factor per axle, the
nominal ones staying in `locomotive` for the control) and `drive` (the converter's delay, slew
limit and torque lag; both hhel_plant.traction_drive).
In a consist, `locomotive.total_mass` is the whole train's, every locomotive included, and the
schedule's `axles` are each locomotive's own (1..axle_count, the same on every locomotive).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from hhel_core.signals import DEMAND, SANDER
from hhel_plant.adhesion import SHAPE_RATIO, Curve, fit_exponential_curve
from hhel_plant.locomotive import (
    AxleLayout,
    ElectricBrake,
    LoadTransfer,
    LocomotiveParameters,
    SensorSettings,
)
from hhel_plant.polach import PRESETS, PolachParameters, polach_curve
from hhel_plant.sanding import SandingSettings
from hhel_plant.traction_drive import DriveDynamics, TrueAxles
from hhel_plant.train import Consist
from hhel_spec.documents import EXPONENT_WITHOUT_SIGN, Origins, ScenarioError, resolve_document, scenario_path
from hhel_spec.registry import registry

SCALARS = ("control_rate", "duration", "plant_substeps", "initial_vehicle_speed")
"""Top-level numbers of a scenario, each also a ROS parameter of the same name."""

Source = str | Origins
"""What errors name: a file, or the Origins of a merged document (the file of each field)."""

DEFAULT_CREEP_BARRIER = 0.01
"""[m/s] Scenario.creep_barrier of a scenario without the ABLF's gains."""

MAX_CREEP_SPEED = 10.0
"""[m/s] Largest optimal creep speed of a surface: far beyond any measured (0.05-1 m/s)."""

MAX_AXLES = 64
"""Most axles a scenario may have: the graph starts an observer, a seeker and a controller per axle."""

INT64 = range(-(2**63), 2**63)
"""Values of a ROS 2 integer parameter: every integer of a scenario is declared as one."""

@dataclass(frozen=True)
class SurfaceChange:
    """From `start` [s] on, the axles `axles` (1-based) run on `surface`."""

    start: float
    surface: str
    axles: tuple[int, ...]


@dataclass(frozen=True)
class Patch:
    """From `start` [m] for `length` [m] along the track, the rail is `surface` (over the schedule)."""

    start: float
    length: float
    surface: str


@dataclass(frozen=True)
class DemandChange:
    """From `start` [s] on, the driver's demand is `demand` [-]: +1 full traction, -1 full electric brake."""

    start: float
    demand: float


CLEANING_FACTOR = 1.5
"""Default mu multiplier of a trailing axle on a cleaned surface: an assumption, see docs/model.md."""


@dataclass(frozen=True)
class RailCleaning:
    """The leading axle of each bogie sees the rail as it is; on the `surfaces` named here the
    trailing axle, on rail its leading axle has just run over, sees mu times `factor`."""

    factor: float
    surfaces: tuple[str, ...]
    cleaned: dict[str, Curve]
    """Surface name -> its curve scaled by `factor` (one object each, so the plant can reuse it)."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    source: str
    duration: float
    """[s]"""
    control_rate: float
    """[Hz]"""
    plant_substeps: int
    initial_vehicle_speed: float
    """[m/s]"""
    locomotive: LocomotiveParameters
    surfaces: dict[str, Curve]
    schedule: tuple[SurfaceChange, ...]
    sensors: SensorSettings
    gains: dict[str, Any]
    """Algorithm kind -> its gains dataclass (module docstring)."""
    axle_layout: AxleLayout = dataclasses.field(default_factory=AxleLayout)
    patches: tuple[Patch, ...] = ()
    rail_cleaning: RailCleaning | None = None
    load_transfer: LoadTransfer | None = None
    consist: Consist | None = None
    demand: tuple[DemandChange, ...] = ()
    """The driver's demand schedule; empty: +1 (full traction) throughout, as in the paper."""
    electric_brake: ElectricBrake | None = None
    sanding: SandingSettings | None = None
    true_axles: TrueAxles | None = None
    drive: DriveDynamics | None = None
    text: str = ""
    """What /hhel/scenario carries: the file's text, or with a base the resolved document (a bag
    needs no other file to be analysed)."""

    @property
    def creep_barrier(self) -> float:
        """k_b [m/s] against which creep excursions are judged (diagnostics WARN, barrier metrics):
        the ABLF's k_b, the paper's anti-slip range (section 5); 0.01 m/s without an ablf section."""
        return self.gains["ablf"].kb if "ablf" in self.gains else DEFAULT_CREEP_BARRIER

    def gains_of(self, kind: str) -> Any:
        """The gains of algorithm `kind`; ScenarioError if the scenario has none for it."""
        if kind not in self.gains:
            raise ScenarioError(self.source, kind, f"missing: algorithm {kind} needs its gains (no base gives them, "
                                "and its gains dataclass has no default for every field)")
        return self.gains[kind]

    @property
    def locomotive_count(self) -> int:
        """Locomotives in the train: 1, or the consist's."""
        return 1 if self.consist is None else self.consist.locomotives

    @property
    def control_period(self) -> float:
        """T_s [s]."""
        return 1.0 / self.control_rate

    @property
    def step_count(self) -> int:
        """Number of control periods in the run."""
        return round(self.duration * self.control_rate)

    def change_step(self, change: SurfaceChange) -> int:
        """Index of the control period in which `change` takes effect."""
        return round(change.start * self.control_rate)

    def surfaces_at(self, step_index: int, axle_positions: np.ndarray | None = None) -> list[Curve]:
        """The adhesion curve under each axle during control period `step_index`: the schedule's,
        then (given each axle's track position [m]) the last patch the axle is on, then cleaning."""
        under = [""] * self.locomotive.axle_count
        for change in self.schedule:
            if self.change_step(change) <= step_index:
                for axle in change.axles:
                    under[axle - 1] = change.surface
        if self.patches and axle_positions is not None:
            for patch in self.patches:
                for axle, position in enumerate(axle_positions):
                    if patch.start <= position < patch.start + patch.length:
                        under[axle] = patch.surface
        curves = [self.surfaces[name] for name in under]
        if self.rail_cleaning is not None:
            cleaned = self.rail_cleaning.cleaned
            leading = AxleLayout.leading(len(curves))
            curves = [curve if leading[axle] else cleaned.get(name, curve)
                      for axle, (name, curve) in enumerate(zip(under, curves))]
        return curves

    @property
    def constant_signals(self) -> dict[str, tuple[float, ...]]:
        """The plant's signals that hold one value over the whole run, each with the values of its
        quantities: the driver's demand without a schedule (d = +1, full traction throughout, as
        in the paper). The graph leaves them out (no topic, no subscription: the wiring,
        hhel_spec.registry.Registry.wiring, has them as constants), and every algorithm that reads
        one steps with these values, in the graph and in the reference runner alike."""
        return {} if self.demand else {DEMAND.name: (self.demand_at(0),)}

    def demand_at(self, step_index: int) -> float:
        """The driver's demand d [-] during control period `step_index` (+1 without a schedule)."""
        demand = 1.0
        for change in self.demand:
            if round(change.start * self.control_rate) <= step_index:
                demand = change.demand
        return demand

    def switch_steps(self) -> list[int]:
        """Sorted distinct step indices at which the time schedule changes some axle's surface (0
        included); `patches` change surfaces where the axles are, at steps known only in the run."""
        return sorted({self.change_step(c) for c in self.schedule})

    def sections(self) -> dict[str, Any]:
        """Section name -> frozen dataclass of its values: locomotive, sensors and the gains."""
        return {"locomotive": self.locomotive, "sensors": self.sensors, **self.gains}


def locomotive_numbers(count: int) -> tuple[int | None, ...]:
    """The locomotive numbers of a train of `count`: (None,) for a single locomotive (its topics
    and nodes have no /locoN prefix), 1..count for a consist."""
    return (None,) if count == 1 else tuple(range(1, count + 1))


def _number(value: Any, source: Source, field: str, integer: bool = False) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if integer else "a number"
        hint = ""
        if isinstance(value, str) and EXPONENT_WITHOUT_SIGN.fullmatch(value.strip()):
            hint = " (YAML reads an exponent without sign as text: write 3.0e+4, not 3.0e4)"
        raise ScenarioError(source, field, f"must be {kind}, got {value!r}{hint}")
    if integer:
        if not isinstance(value, int):
            raise ScenarioError(source, field, f"must be an integer, got {value!r}")
        if value not in INT64:
            raise ScenarioError(source, field, "must be a 64-bit integer (a ROS 2 integer parameter)")
        return value
    if isinstance(value, int) and abs(value) > sys.float_info.max:
        raise ScenarioError(source, field, "must be finite, got an integer beyond the float range")
    if not math.isfinite(value):
        raise ScenarioError(source, field, f"must be finite, got {value!r}")
    return float(value)


def _mapping(value: Any, source: Source, field: str) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(source, field, f"must be a mapping, got {type(value).__name__}")
    return value


def _check_keys(mapping: dict, allowed: set[str], required: set[str], source: Source, field: str) -> None:
    unknown = sorted(str(k) for k in set(mapping) - allowed)
    if unknown:
        key = f"{field}.{unknown[0]}" if field else unknown[0]
        raise ScenarioError(source.file_of(key) if isinstance(source, Origins) else source, field,
                            f"unknown key {unknown[0]!r}")
    missing = sorted(required - set(mapping))
    if missing:
        raise ScenarioError(source, f"{field}.{missing[0]}" if field else missing[0], "missing")


def _dataclass(cls: type, value: Any, source: Source, field: str, optional: frozenset[str] = frozenset()):
    """Build frozen dataclass `cls` from a YAML mapping, checking every field."""
    mapping = _mapping(value, source, field)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    _check_keys(mapping, set(fields), set(fields) - optional, source, field)
    kwargs = {}
    for name, raw in mapping.items():
        annotation = fields[name].type
        kwargs[name] = _number(raw, source, f"{field}.{name}", integer=annotation in (int, "int"))
    try:
        return cls(**kwargs)
    except ValueError as error:
        raise ScenarioError(source, field, str(error)) from None


SURFACE_MODELS = ("exponential", "polach")


def _surfaces(value: Any, source: Source, wheel_load: float) -> dict[str, Curve]:
    """The `adhesion` section: each surface's law, exponential (fitted to its optimum) or Polach's
    (for wheel load Q [N])."""
    adhesion = _mapping(value, source, "adhesion")
    _check_keys(adhesion, {"shape_ratio", "surfaces"}, {"surfaces"}, source, "adhesion")
    ratio = _number(adhesion.get("shape_ratio", SHAPE_RATIO), source, "adhesion.shape_ratio")
    surfaces = {}
    for surface, spec in _mapping(adhesion["surfaces"], source, "adhesion.surfaces").items():
        field = f"adhesion.surfaces.{surface}"
        if not isinstance(surface, str) or not surface:
            raise ScenarioError(source, field, "a surface name must be a non-empty string")
        spec = _mapping(spec, source, field)
        model = spec.get("model", "exponential")
        if not isinstance(model, str) or model not in SURFACE_MODELS:
            raise ScenarioError(source, field + ".model", f"must be one of {', '.join(SURFACE_MODELS)}, got {model!r}")
        try:
            if model == "polach":
                surfaces[surface] = polach_curve(surface, _polach_parameters(spec, source, field), wheel_load)
            else:
                keys = {"optimal_creep_speed", "max_adhesion"}
                _check_keys(spec, keys | {"model"}, keys, source, field)
                optimum = _number(spec["optimal_creep_speed"], source, field + ".optimal_creep_speed")
                maximum = _number(spec["max_adhesion"], source, field + ".max_adhesion")
                if not 0.0 < maximum <= 1.0:
                    raise ScenarioError(source, field + ".max_adhesion",
                                        f"must lie in (0, 1] (an adhesion coefficient), got {maximum}")
                if not 0.0 < optimum <= MAX_CREEP_SPEED:
                    raise ScenarioError(source, field + ".optimal_creep_speed",
                                        f"must lie in (0, {MAX_CREEP_SPEED:g}] m/s, got {optimum}")
                surfaces[surface] = fit_exponential_curve(surface, optimum, maximum, ratio)
        except ValueError as error:
            if isinstance(error, ScenarioError):
                raise
            raise ScenarioError(source, field, str(error)) from None
    if not surfaces:
        raise ScenarioError(source, "adhesion.surfaces", "no surface defined")
    return surfaces


def _polach_parameters(spec: dict, source: Source, field: str) -> PolachParameters:
    """A Polach surface's parameters: its preset's, overridden by those the surface gives."""
    names = {f.name for f in dataclasses.fields(PolachParameters)}
    preset = spec.get("preset")
    _check_keys(spec, names | {"model", "preset"}, set() if preset is not None else names - {"min_speed"},
                source, field)
    if preset is not None and (not isinstance(preset, str) or preset not in PRESETS):
        raise ScenarioError(source, field + ".preset", f"must be one of {', '.join(PRESETS)}, got {preset!r}")
    values = dataclasses.asdict(PRESETS[preset if preset is not None else "dry"])
    values.update({name: spec[name] for name in names & set(spec)})
    return _dataclass(PolachParameters, values, source, field)


def _entries(value: Any, source: Source, section: str, keys: set[str], required: set[str], non_empty: bool,
             expected: str) -> list[tuple[str, dict]]:
    """The entries of list section `section` as (field name, mapping), each with keys among
    `keys` and all of `required`; ScenarioError "must be `expected`" for anything but a list (or
    an empty one where `non_empty`)."""
    if not isinstance(value, list) or (non_empty and not value):
        raise ScenarioError(source, section, f"must be {expected}")
    entries = []
    for index, entry in enumerate(value):
        field = f"{section}[{index}]"
        entry = _mapping(entry, source, field)
        _check_keys(entry, keys, required, source, field)
        entries.append((field, entry))
    return entries


def _schedule(value: Any, surfaces: dict, axle_count: int, duration: float, rate: float, source: Source):
    changes = []
    for field, entry in _entries(value, source, "schedule", {"start", "surface", "axles"}, {"start", "surface"},
                                 True, "a non-empty list of surface changes"):
        start = _number(entry["start"], source, f"{field}.start")
        if not 0.0 <= start < duration:
            raise ScenarioError(source, field + ".start", f"must lie in [0, duration), got {start}")
        if abs(start * rate - round(start * rate)) > 1e-6:
            raise ScenarioError(source, field + ".start", f"{start} s is not a control instant")
        surface = entry["surface"]
        if not isinstance(surface, str) or surface not in surfaces:
            raise ScenarioError(source, field + ".surface", f"unknown surface {surface!r}")
        axles = entry.get("axles", list(range(1, axle_count + 1)))
        if not isinstance(axles, list) or not axles:
            raise ScenarioError(source, field + ".axles", "must be a non-empty list")
        for axle in axles:
            if isinstance(axle, bool) or not isinstance(axle, int) or not 1 <= axle <= axle_count:
                raise ScenarioError(source, field + ".axles", f"{axle!r} is not an axle 1..{axle_count}")
        changes.append(SurfaceChange(start, surface, tuple(axles)))
    at_start = {a for c in changes if c.start == 0.0 for a in c.axles}
    if at_start != set(range(1, axle_count + 1)):
        missing = sorted(set(range(1, axle_count + 1)) - at_start)
        raise ScenarioError(source, "schedule", f"axle {missing[0]} has no surface at start 0")
    return tuple(sorted(changes, key=lambda c: c.start))


TRACK_SECTIONS = ("axle_layout", "patches", "rail_cleaning", "load_transfer", "consist", "demand", "electric_brake",
                  "sanding", "true_axles", "drive")
"""Optional top-level sections about the track, the axles, the drives, the train, the driver's
demand and the sanders (Scenario fields of the same names)."""

SECTIONS = {"name", *SCALARS, "locomotive", "adhesion", "schedule", "sensors", *TRACK_SECTIONS}
"""Every top-level key but the gains sections (one per algorithm kind of the registry)."""


def _patches(value: Any, surfaces: dict[str, Curve], source: Source) -> tuple[Patch, ...]:
    keys = {"start", "length", "surface"}
    patches = []
    for field, entry in _entries(value, source, "patches", keys, keys, False, "a list of {start, length, surface}"):
        start = _number(entry["start"], source, field + ".start")
        length = _number(entry["length"], source, field + ".length")
        if not (0 < length and math.isfinite(start + length)):
            raise ScenarioError(source, field + ".length",
                                f"must be positive, with start + length finite, got {length}")
        surface = entry["surface"]
        if not isinstance(surface, str) or surface not in surfaces:
            raise ScenarioError(source, field + ".surface", f"unknown surface {surface!r}")
        patches.append(Patch(start, length, surface))
    return tuple(patches)


def _demand(value: Any, brake: ElectricBrake | None, source: Source) -> tuple[DemandChange, ...]:
    """The `demand` schedule: [{start [s], demand [-]}, ...], the first at 0, each demand in
    [-1, 0) (electric brake, needs section electric_brake) or (0, 1] (traction)."""
    keys = {"start", "demand"}
    changes: list[DemandChange] = []
    for field, entry in _entries(value, source, "demand", keys, keys, True, "a non-empty list of {start, demand}"):
        start = _number(entry["start"], source, field + ".start")
        demand = _number(entry["demand"], source, field + ".demand")
        if not changes and start != 0.0:
            raise ScenarioError(source, field + ".start", f"the first demand must start at 0, got {start}")
        if changes and not start > changes[-1].start:
            raise ScenarioError(source, field + ".start", f"must be later than the previous start, got {start}")
        if demand == 0.0 or not -1.0 <= demand <= 1.0:
            raise ScenarioError(source, field + ".demand", f"must lie in [-1, 0) (brake) or (0, 1] (traction), "
                                f"got {demand}")
        if demand < 0 and brake is None:
            raise ScenarioError(source, field + ".demand", "a brake demand needs the section electric_brake")
        changes.append(DemandChange(start, demand))
    return tuple(changes)


def _sanding(value: Any, surfaces: dict[str, Curve], source: Source) -> SandingSettings:
    """The `sanding` section: SandingSettings, its `kind` a registered sander, its `surfaces` a
    list of known surface names."""
    sanding = _mapping(value, source, "sanding")
    fields = {f.name for f in dataclasses.fields(SandingSettings)}
    _check_keys(sanding, fields, fields, source, "sanding")
    kind, sanders = sanding["kind"], registry().kinds(SANDER)
    if not isinstance(kind, str) or kind not in sanders:
        raise ScenarioError(source, "sanding.kind", f"unknown sander {kind!r}; known: {', '.join(sanders) or 'none'}")
    names = sanding["surfaces"]
    if not isinstance(names, list) or not names:
        raise ScenarioError(source, "sanding.surfaces", "must be a non-empty list of surface names")
    for name in names:
        if not isinstance(name, str) or name not in surfaces:
            raise ScenarioError(source, "sanding.surfaces", f"unknown surface {name!r}")
    numbers = {name: _number(sanding[name], source, f"sanding.{name}")
               for name in sorted(fields - {"surfaces", "kind"})}
    try:
        return SandingSettings(kind=kind, surfaces=tuple(names), **numbers)
    except ValueError as error:
        raise ScenarioError(source, "sanding", str(error)) from None


def _rail_cleaning(value: Any, surfaces: dict[str, Curve], source: Source) -> RailCleaning:
    cleaning = _mapping(value, source, "rail_cleaning")
    _check_keys(cleaning, {"factor", "surfaces"}, {"surfaces"}, source, "rail_cleaning")
    factor = _number(cleaning.get("factor", CLEANING_FACTOR), source, "rail_cleaning.factor")
    if not 1.0 <= factor <= 10.0:
        raise ScenarioError(source, "rail_cleaning.factor", f"must lie in [1, 10], got {factor}")
    names = cleaning["surfaces"]
    if not isinstance(names, list) or not names:
        raise ScenarioError(source, "rail_cleaning.surfaces", "must be a non-empty list of surface names")
    cleaned = {}
    for name in names:
        if not isinstance(name, str) or name not in surfaces:
            raise ScenarioError(source, "rail_cleaning.surfaces", f"unknown surface {name!r}")
        cleaned[name] = surfaces[name].scaled(factor)
        peak = cleaned[name].optimum(0.0)[1]
        if not (math.isfinite(peak) and peak <= 1.0):
            raise ScenarioError(source, "rail_cleaning.factor", f"surface {name!r} times {factor} has mu_max {peak:g}; "
                                "an adhesion coefficient lies in (0, 1]")
    return RailCleaning(factor, tuple(names), cleaned)


def _true_axles(value: Any, locomotive: LocomotiveParameters, source: Source) -> TrueAxles:
    """The `true_axles` section: each field one number for every axle or a list of one per axle;
    a field left out is the nominal value (`locomotive`'s r and J_m, torque factor 1)."""
    section = _mapping(value, source, "true_axles")
    names = [f.name for f in dataclasses.fields(TrueAxles)]
    _check_keys(section, set(names), set(), source, "true_axles")
    count = locomotive.axle_count
    values = dataclasses.asdict(TrueAxles.nominal(count, locomotive.wheel_radius, locomotive.motor_inertia))
    for name, raw in section.items():
        field = f"true_axles.{name}"
        if isinstance(raw, list):
            if len(raw) != count:
                raise ScenarioError(source, field, f"must be one number or a list of {count} (one per axle), "
                                    f"got a list of {len(raw)}")
            values[name] = tuple(_number(v, source, f"{field}[{i}]") for i, v in enumerate(raw))
        else:
            values[name] = (_number(raw, source, field),) * count
    try:
        return TrueAxles(**values)
    except ValueError as error:
        raise ScenarioError(source, "true_axles", str(error)) from None


def _track(top: dict, surfaces: dict[str, Curve], source: Source, locomotive: LocomotiveParameters) -> dict[str, Any]:
    """The TRACK_SECTIONS of a document as Scenario fields (defaults where absent)."""
    layout_fields = frozenset(f.name for f in dataclasses.fields(AxleLayout))
    transfer_fields = frozenset(f.name for f in dataclasses.fields(LoadTransfer))
    brake = (_dataclass(ElectricBrake, top["electric_brake"], source, "electric_brake")
             if "electric_brake" in top else None)
    drive_fields = frozenset(f.name for f in dataclasses.fields(DriveDynamics))
    return {
        "axle_layout": _dataclass(AxleLayout, top.get("axle_layout", {}), source, "axle_layout",
                                  optional=layout_fields),
        "patches": _patches(top.get("patches", []), surfaces, source),
        "rail_cleaning": _rail_cleaning(top["rail_cleaning"], surfaces, source) if "rail_cleaning" in top else None,
        "load_transfer": (_dataclass(LoadTransfer, top["load_transfer"], source, "load_transfer",
                                     optional=transfer_fields)
                          if "load_transfer" in top else None),
        "consist": (_dataclass(Consist, top["consist"], source, "consist", optional=frozenset({"spacing"}))
                    if "consist" in top else None),
        "electric_brake": brake,
        "sanding": _sanding(top["sanding"], surfaces, source) if "sanding" in top else None,
        "demand": _demand(top["demand"], brake, source) if "demand" in top else (),
        "true_axles": _true_axles(top["true_axles"], locomotive, source) if "true_axles" in top else None,
        "drive": (_dataclass(DriveDynamics, top["drive"], source, "drive", optional=drive_fields)
                  if "drive" in top else None),
    }


def _assemble(top: dict, surfaces: dict[str, Curve], source: Source, track: dict[str, Any]) -> Scenario:
    """The Scenario of a document whose top-level keys are checked, with its surfaces fitted and
    its track sections (`_track`) parsed."""
    name = top["name"]
    if not isinstance(name, str) or not name:
        raise ScenarioError(source, "name", "must be a non-empty string")
    duration = _number(top["duration"], source, "duration")
    rate = _number(top["control_rate"], source, "control_rate")
    substeps = _number(top["plant_substeps"], source, "plant_substeps", integer=True)
    speed = _number(top["initial_vehicle_speed"], source, "initial_vehicle_speed")
    for field, value in (("duration", duration), ("control_rate", rate), ("plant_substeps", substeps)):
        if not value > 0:
            raise ScenarioError(source, field, f"must be positive, got {value}")
    if not 1 <= duration * rate < 2**63:
        raise ScenarioError(source, "duration", f"must last 1 to 2**63 control periods, got {duration * rate:g}")
    if speed < 0:
        raise ScenarioError(source, "initial_vehicle_speed", f"must be non-negative, got {speed}")
    locomotive = _dataclass(LocomotiveParameters, top["locomotive"], source, "locomotive")
    if locomotive.axle_count > MAX_AXLES:
        raise ScenarioError(source, "locomotive.axle_count",
                            f"must be at most {MAX_AXLES}, got {locomotive.axle_count}")
    true_axles = track["true_axles"]
    if true_axles is not None and len(true_axles.wheel_radius) != locomotive.axle_count:
        raise ScenarioError(source, "true_axles", f"has {len(true_axles.wheel_radius)} axles, the locomotive "
                            f"{locomotive.axle_count}")
    consist = track["consist"]
    if consist is not None:
        _check_consist(consist, locomotive, track["axle_layout"], source)
    schedule = _schedule(top["schedule"], surfaces, locomotive.axle_count, duration, rate, source)
    sensor_fields = frozenset(f.name for f in dataclasses.fields(SensorSettings) if f.init)
    sensors = _dataclass(SensorSettings, top.get("sensors", {}), source, "sensors", optional=sensor_fields)
    for field in sorted(sensor_fields - {"radar_bias"}):
        if getattr(sensors, field) < 0:
            raise ScenarioError(source, "sensors." + field, "must be non-negative")
    return Scenario(name, str(source), duration, rate, substeps, speed, locomotive, surfaces, schedule, sensors,
                    _gains(top, source), **track)


def _gains(top: dict, source: Source) -> dict[str, Any]:
    """Algorithm kind -> gains: each registered algorithm's section, its fields with defaults
    optional; a section left out is its dataclass's defaults, if every field has one."""
    gains = {}
    for kind, algorithm in registry().algorithms.items():
        fields = [f for f in dataclasses.fields(algorithm.gains) if f.init]
        defaulted = frozenset(f.name for f in fields if f.default is not dataclasses.MISSING
                              or f.default_factory is not dataclasses.MISSING)
        if kind in top:
            gains[kind] = _dataclass(algorithm.gains, top[kind], source, kind, optional=defaulted)
        elif len(defaulted) == len(fields):
            gains[kind] = _dataclass(algorithm.gains, {}, source, kind, optional=defaulted)
    return gains


def _check_consist(consist: Consist, locomotive: LocomotiveParameters, layout: AxleLayout, source: Source) -> None:
    """A consist's locomotives fit in the train: axles, mass, and no overlap on the track."""
    axles = consist.locomotives * locomotive.axle_count
    if axles > MAX_AXLES:
        raise ScenarioError(source, "consist.locomotives", f"{axles} driven axles in all; at most {MAX_AXLES}")
    if axles * locomotive.axle_load > locomotive.total_mass:
        raise ScenarioError(source, "locomotive.total_mass", f"must be at least the {consist.locomotives} "
                            "locomotives' axle_count * axle_load (in a consist it is the whole train's mass)")
    span = float(layout.offsets(locomotive.axle_count)[-1])
    if not consist.spacing > span:
        raise ScenarioError(source, "consist.spacing", f"must exceed the {span:g} m from a locomotive's first "
                            f"axle to its last, got {consist.spacing}")


def parse_scenario(document: Any, source: Source, strict: bool = True) -> Scenario:
    """Validate a parsed YAML document (any Python value); `source` names it (or the file of
    each field) in errors. With `strict` False, top-level sections no registered algorithm knows
    are left out instead of refused (reading a bag recorded with a plug-in not installed here).

    Raises only ScenarioError, whose message starts with the file.
    """
    top = _mapping(document, source, "")
    kinds = set(registry().algorithms)
    if not strict:  # a bag of a plug-in's run read without the plug-in: its gains are not needed
        top = {key: value for key, value in top.items() if key in SECTIONS | kinds}
    _check_keys(top, SECTIONS | kinds, SECTIONS - {"sensors", *TRACK_SECTIONS}, source, "")
    locomotive = _dataclass(LocomotiveParameters, top["locomotive"], source, "locomotive")
    surfaces = _surfaces(top["adhesion"], source, locomotive.axle_load * locomotive.gravity / 2.0)
    return _assemble(top, surfaces, source, _track(top, surfaces, source, locomotive))


def with_parameters(scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
    """`scenario` with some values replaced, validated again like a scenario file.

    `values` maps ROS parameter names to values: the SCALARS ('duration' [s], ...) and the
    sections' `section.field` ('ablf.kb' [m/s], ...); the adhesion surfaces (Polach's for the
    file's wheel load), the schedule and the track sections stay. Raises ScenarioError naming
    scenario.source and the field (also in `error.field`).
    """
    document: dict[str, Any] = {
        "name": scenario.name,
        **{name: getattr(scenario, name) for name in SCALARS},
        **{s: {f.name: getattr(v, f.name) for f in dataclasses.fields(v) if f.init}
           for s, v in scenario.sections().items()},
        "schedule": [{"start": c.start, "surface": c.surface, "axles": list(c.axles)} for c in scenario.schedule],
    }
    for name, value in values.items():
        section, _, field = name.rpartition(".")
        target = document.get(section) if section else dict.fromkeys(SCALARS)
        if not isinstance(target, dict) or field not in target:
            raise ScenarioError(scenario.source, name, "unknown parameter")
        (document[section] if section else document)[field] = value
    track = {name: getattr(scenario, name) for name in TRACK_SECTIONS}
    return dataclasses.replace(_assemble(document, scenario.surfaces, scenario.source, track), text=scenario.text)


def load_scenario(name_or_path: str) -> Scenario:
    """Read and validate a scenario (built-in name or YAML path), its bases merged in.

    Raises only ScenarioError, whose message starts with the path of the file the offending
    value came from and names the field.
    """
    path = scenario_path(name_or_path)
    document, origins, based = resolve_document(path)
    scenario = parse_scenario(document, origins)
    text = path.read_text(encoding="utf-8")
    if based:
        text = f"# {scenario.name} ({path}), resolved against its base\n" + yaml.safe_dump(document, sort_keys=False)
    return dataclasses.replace(scenario, text=text)
