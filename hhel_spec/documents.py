"""Scenario and parameters files as YAML documents: strict reading, `base:` resolution, and which
file each value came from.

- read_yaml refuses what YAML would let through silently: a key given twice in one mapping (the
  last would win), besides malformed text; the error names the file and the line.
- A scenario may name `base:` (a built-in name or a path, relative to its own folder) and state
  only what differs: the documents are merged key by key, the derived file's values winning;
  a list (schedule, patches, ...) and each rail surface's spec are replaced whole, and `key: null`
  removes a key of the base. Bases may have bases; a cycle is an error.
- Origins remembers which file gave each value, so an error names that file and the key.
- Built-in scenarios ship as package data of hhel_spec (importlib.resources), so a regular
  `pip install` finds them by name.
"""

from __future__ import annotations

import re
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml

BASE = "base"
ATOMIC = (("adhesion", "surfaces", "*"),)
"""Paths whose mapping is replaced whole by a derived scenario, not merged ('*': any key)."""

EXPONENT_WITHOUT_SIGN = re.compile(r"[-+]?([0-9]+(\.[0-9]*)?|\.[0-9]+)[eE][0-9]+$")
"""3.0e4: a float for rcl and YAML 1.2, a string for PyYAML (YAML 1.1 wants 3.0e+4)."""

YAML_ERRORS = (yaml.YAMLError, ValueError, LookupError, AttributeError, RecursionError)
"""What yaml.load raises on malformed text: besides YAMLError, its constructors raise ValueError,
KeyError or AttributeError on bad timestamps and tagged scalars (2019-99-99, !!bool x, !!timestamp x),
and it recurses once per nesting level."""


class ScenarioError(ValueError):
    """A scenario (or parameters) file that cannot be run; the message names the file and the field.

    `source` is the file (or an Origins, which tells the file of `field`), `field` the dotted path
    of the offending field ('' for the whole file), `reason` what is wrong.
    """

    def __init__(self, source: str | Origins, field: str = "", reason: str = "") -> None:
        if isinstance(source, Origins):
            source = source.file_of(field)
        super().__init__(": ".join(part for part in (source, field, reason) if part))
        self.source, self.field, self.reason = source, field, reason


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A key given twice in one YAML mapping."""


SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader, on libyaml's parser where PyYAML has it (a paper bag's metadata in 15 ms,
not 120 ms)."""


class UniqueKeyLoader(SAFE_LOADER):
    """SafeLoader that refuses a key given twice in one mapping; libyaml's parser where PyYAML has
    it (a graph's nodes each read the scenario: 28 reads of 12 ms each, composed, in pure Python)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        """The mapping of `node`; ConstructorError on a repeated key, naming both lines."""
        first_line: dict[Any, int] = {}
        for key_node, _ in node.value if isinstance(node, yaml.MappingNode) else ():  # else SafeLoader refuses it
            key = self.construct_object(key_node, deep=True)
            try:
                if key in first_line:
                    raise DuplicateKeyError(None, None, f"line {key_node.start_mark.line + 1}: duplicate key {key!r} "
                                            f"(first given on line {first_line[key] + 1}; YAML would keep the last)")
                first_line[key] = key_node.start_mark.line
            except TypeError:  # an unhashable key: SafeLoader refuses it below
                pass
        return super().construct_mapping(node, deep)


def read_yaml(path: Path, what: str, loader: type[yaml.SafeLoader] = UniqueKeyLoader) -> Any:
    """The document of the YAML file `path` (None if empty).

    Raises ScenarioError naming the file if it cannot be read or parsed; `what` names the kind of file.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, ValueError) as error:  # ValueError: not UTF-8, or a NUL in the path
        raise ScenarioError(str(path), "",
                            f"cannot read {what} ({getattr(error, 'strerror', None) or error})") from None
    try:
        return yaml.load(text, Loader=loader)
    except DuplicateKeyError as error:
        raise ScenarioError(str(path), "", error.problem) from None
    except YAML_ERRORS as error:
        raise ScenarioError(str(path), "", f"malformed YAML: {error}") from None


class Origins:
    """Which file each value of a (merged) scenario document came from."""

    def __init__(self, main: str) -> None:
        self.main = main
        """The scenario's own file."""
        self.files: dict[tuple[str, ...], str] = {}

    def set(self, path: tuple[str, ...], file: str) -> None:
        """Values at `path` and below come from `file` now."""
        for known in [p for p in self.files if p[:len(path)] == path]:
            del self.files[known]
        self.files[path] = file

    def file_of(self, field: str) -> str:
        """The file of a dotted field path such as 'adhesion.surfaces.wet.max_adhesion' or 'schedule[2].start'."""
        path = tuple(part for part in re.split(r"[.\[\]]+", field) if part)
        for length in range(len(path), -1, -1):
            if path[:length] in self.files:
                return self.files[path[:length]]
        return self.main

    def __str__(self) -> str:
        return self.main


def builtin_scenarios() -> list[str]:
    """Names of the scenarios that ship with hhel."""
    return sorted(entry.name.removesuffix(".yaml") for entry in files("hhel_spec").joinpath("scenarios").iterdir()
                  if entry.name.endswith(".yaml"))


def scenario_path(name_or_path: str, relative_to: Path | None = None) -> Path:
    """Path of a built-in scenario name or of a YAML file (a relative path taken from `relative_to`)."""
    builtin = Path(str(files("hhel_spec").joinpath("scenarios").joinpath(f"{name_or_path}.yaml")))
    if "/" not in name_or_path and builtin.is_file():
        return builtin
    path = Path(name_or_path)
    return relative_to / path if relative_to is not None and not path.is_absolute() else path


def _atomic(path: tuple[str, ...]) -> bool:
    """A mapping at `path` is replaced whole (ATOMIC)."""
    return any(len(path) == len(pattern) and all(p in ("*", q) for p, q in zip(pattern, path)) for pattern in ATOMIC)


def _merge(base: dict, derived: dict, origins: Origins, file: str, path: tuple[str, ...] = ()) -> dict:
    """`derived` over `base`, key by key (module docstring), noting each value's file in `origins`."""
    merged = dict(base)
    for key, value in derived.items():
        here = (*path, str(key))
        origins.set(here, file)
        if value is None:
            merged.pop(key, None)
        elif isinstance(value, dict) and isinstance(merged.get(key), dict) and not _atomic(here):
            merged[key] = _merge(merged[key], value, origins, file, here)
        else:
            merged[key] = value
    return merged


def resolve_document(path: Path, seen: tuple[Path, ...] = ()) -> tuple[Any, Origins, bool]:
    """The scenario document of `path` with its bases merged in, which file gave what, and
    whether it had a base. Raises ScenarioError for unreadable files, a base that cannot be
    found and a cycle of bases."""
    document = read_yaml(path, "scenario")
    if not isinstance(document, dict) or BASE not in document:
        origins = Origins(str(path))
        return document, origins, False
    base = document.pop(BASE)
    if not isinstance(base, str) or not base:
        raise ScenarioError(str(path), BASE, f"must name a built-in scenario or a YAML file, got {base!r}")
    if "name" not in document:
        raise ScenarioError(str(path), "name", "missing (a scenario states its own name; the base's is not inherited)")
    base_path = scenario_path(base, path.parent)
    if base_path.resolve() in (p.resolve() for p in (*seen, path)):
        raise ScenarioError(str(path), BASE, f"{base!r} leads back to {path}: bases form a cycle")
    if not base_path.is_file():
        raise ScenarioError(str(path), BASE, f"no built-in scenario or file {base!r} ({base_path})")
    base_document, origins, _ = resolve_document(base_path, (*seen, path))
    if not isinstance(base_document, dict):
        raise ScenarioError(str(base_path), "", "the base must be a mapping")
    origins.main = str(path)
    if not origins.files:
        origins.set((), str(base_path))
    return _merge(base_document, document, origins, str(path)), origins, True
