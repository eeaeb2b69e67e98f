"""The ROS parameters of a node as data: one table that the node declares and its `--help` prints.

A node class lists its parameters (hhel_msgs_py.node.HhelNode.parameters) as `Parameter`
entries (name, default, description with its unit, allowed values) and `Section` entries
(every field of a dataclass as `section.field`, its attribute docstring the description). A
default may be a function of the scenario, so the one table gives every scenario's defaults:
the node declares them with the values of the scenario it runs, the help prints them for the
scenario on its command line, without a ROS context.

This module is pure Python (no rclpy import).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any

from hhel_spec.registry import registry
from hhel_spec.scenario import Scenario


@cache
def field_descriptions(cls: type) -> dict[str, str]:
    """Attribute docstrings of a dataclass, by field name (the text under each field)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    described = {}
    for statement, following in zip(body, body[1:]):
        if isinstance(statement, ast.AnnAssign) and isinstance(following, ast.Expr):
            if isinstance(following.value, ast.Constant) and isinstance(following.value.value, str):
                described[statement.target.id] = " ".join(following.value.value.split())
    return described


@dataclass(frozen=True)
class Parameter:
    """One ROS parameter: its name, its default (a value, or a function of the scenario), its
    description (with the unit), the values allowed (a choice, if given) and whether it
    overrides the scenario's value of the same name (control_rate, duration, ...)."""

    name: str
    default: Any
    description: str
    choices: tuple[str, ...] = ()
    overrides_scenario: bool = False

    def default_in(self, scenario: Scenario | None) -> Any:
        """The default with `scenario`'s values."""
        return self.default(scenario) if callable(self.default) else self.default

    @property
    def text(self) -> str:
        """The description as declared: with the choices, if any."""
        return self.description + (f" ({', '.join(self.choices)})" if self.choices else "")

    def check(self, value: Any) -> Any:
        """`value` if allowed; ValueError naming the parameter otherwise."""
        if self.choices and value not in self.choices:
            raise ValueError(f"parameter {self.name}: {value!r} is not one of {', '.join(self.choices)}")
        return value


@dataclass(frozen=True)
class Section:
    """`name.field` for every field of a dataclass: the scenario's section `name` (the gains of
    algorithm `name`, or its locomotive or sensors), which the values then override; or, with
    `defaults`, that dataclass instance (the plant's own fail_safe.*)."""

    name: str
    defaults: Any = None

    @property
    def overrides_scenario(self) -> bool:
        """The values replace the scenario's section."""
        return self.defaults is None

    def defaults_in(self, scenario: Scenario) -> Any:
        """The dataclass instance of the defaults."""
        if self.defaults is not None:
            return self.defaults
        return scenario.gains_of(self.name) if self.name in registry().algorithms else getattr(scenario, self.name)

    def fields(self, defaults: Any) -> list[tuple[str, Any, str]]:
        """(field, default, description) of each field of `defaults` (an instance of the dataclass)."""
        descriptions = field_descriptions(type(defaults))
        return [(field.name, getattr(defaults, field.name), descriptions.get(field.name, field.name))
                for field in dataclasses.fields(defaults) if field.init]

    def build(self, defaults: Any, values: dict[str, Any]) -> Any:
        """`defaults` with the fields' `values`; ValueError naming the section if they do not fit."""
        try:
            return dataclasses.replace(defaults, **values)
        except ValueError as error:
            raise ValueError(f"parameters {self.name}.*: {error}") from None


Entry = Parameter | Section


def scenario_value(name: str, description: str) -> Parameter:
    """A scalar of the scenario (control_rate, duration, ...) as a parameter that overrides it."""
    return Parameter(name, lambda scenario: getattr(scenario, name), description, overrides_scenario=True)


CONTROL_RATE = scenario_value("control_rate", "observer, seeker and controller rate [Hz]")
REALTIME = Parameter("realtime", False, "the plant steps on the wall clock at the control rate (a late command: "
                     "the last held); per-step readers keep the newest message only")
AXLES = Parameter("axles", lambda scenario: list(range(1, scenario.locomotive.axle_count + 1)),
                  "axles with a controller (in a consist: on every locomotive)")


def rows(table: Iterable[Entry], scenario: Scenario | None) -> list[tuple[str, Any, str]]:
    """(name, default, description) of every parameter of `table`, sections expanded into
    `section.field`, the defaults of `scenario`."""
    found = []
    for entry in table:
        if isinstance(entry, Section):
            found += [(f"{entry.name}.{name}", default, description)
                      for name, default, description in entry.fields(entry.defaults_in(scenario))]
        else:
            found.append((entry.name, entry.default_in(scenario), entry.text))
    return found


def declare(table: Iterable[Entry], scenario: Scenario | None,
            declare_one: Callable[[str, Any, str], Any]) -> dict[str, Any]:
    """Declare every parameter of `table` with `declare_one(name, default, description)` (which
    returns the value given or the default); name -> value, a section's as its dataclass."""
    values: dict[str, Any] = {}
    for entry in table:
        if isinstance(entry, Section):
            defaults = entry.defaults_in(scenario)
            given = {name: declare_one(f"{entry.name}.{name}", default, description)
                     for name, default, description in entry.fields(defaults)}
            values[entry.name] = entry.build(defaults, given)
        else:
            values[entry.name] = entry.check(declare_one(entry.name, entry.default_in(scenario), entry.text))
    return values


def with_values(scenario: Scenario, table: Iterable[Entry], values: dict[str, Any]) -> Scenario:
    """`scenario` with the values of the table's entries that override it."""
    changes: dict[str, Any] = {"gains": dict(scenario.gains)}
    for entry in table:
        if not entry.overrides_scenario:
            continue
        if isinstance(entry, Section) and entry.name in registry().algorithms:
            changes["gains"][entry.name] = values[entry.name]
        else:
            changes[entry.name] = values[entry.name]
    return dataclasses.replace(scenario, **changes)
