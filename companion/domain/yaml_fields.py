"""Typed reading of YAML mappings: every error names the file and the dotted key."""

import math
import re
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import yaml

from companion.domain.exceptions import ConfigError
from companion.domain.vectors import vec3

_MISSING = object()
REQUIRED = _MISSING
"""The default of a key that has none: reading it without a value is an error naming the key."""


def defaults_of(cls) -> SimpleNamespace:
    """The field defaults of dataclass `cls`, so that a YAML reader takes each default from the one place
    it is written (the dataclass) instead of repeating it."""
    out = {}
    for f in fields(cls):
        if f.default is not MISSING:
            out[f.name] = f.default
        elif f.default_factory is not MISSING:
            out[f.name] = f.default_factory()
    return SimpleNamespace(**out)


@dataclass(frozen=True)
class FieldSpec:
    """One setting, declared once: its key, type, default, range and unit. The YAML reader (read,
    read_fields), the dataclass's own check (check, check_fields, for values built in code) and the
    dataclass default (`x: float = X.default`) all take it from here, so a default or a range is written in
    one place. kind: float, int, bool or str; low/high bound the value (excluded when low_open/high_open:
    positive is low=0, low_open=True); choices the allowed texts."""

    name: str
    kind: type = float
    default: Any = REQUIRED
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    unit: str = ""

    def problem(self, value) -> str | None:
        """Why `value` is out of range (None when it is in range). Types are the reader's business."""
        if self.choices is not None and value not in self.choices:
            return f"must be one of {', '.join(self.choices)}, got {value!r}"
        if self.kind in (int, float) and not isinstance(value, bool) and isinstance(value, (int, float)):
            if self.low is not None and (value <= self.low if self.low_open else value < self.low):
                if self.low == 0 and self.low_open:
                    return f"must be positive, got {value!r}"
                return f"must be {'>' if self.low_open else '>='} {self.low:g}, got {value!r}"
            if self.high is not None and (value >= self.high if self.high_open else value > self.high):
                return f"must be {'<' if self.high_open else '<='} {self.high:g}, got {value!r}"
        return None

    def check(self, value, owner: str = "") -> None:
        """Raise ValueError naming the field (and `owner`, e.g. a motor's name) when value is out of range."""
        problem = self.problem(value)
        if problem is not None:
            raise ValueError(f"{owner + ': ' if owner else ''}{self.name} {problem}")

    def read(self, f: "Fields", default=_MISSING):
        """This setting from the mapping `f` (its default unless `default` is given); errors name the key."""
        d = self.default if default is _MISSING else default
        if self.kind is bool:
            value: Any = f.boolean(self.name, d)
        elif self.kind is int:
            value = f.integer(self.name, d)
        elif self.kind is str:
            value = f.text(self.name, d, choices=self.choices)
        else:
            value = f.number(self.name, d)
        problem = self.problem(value)
        if problem is not None:
            raise f.error(self.name, problem)
        return value

    def range_text(self) -> str:
        """The range for a docs table ("" when unbounded), e.g. "> 0", "1..512", "0.05..90 deg"."""
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None:
            if not (self.low_open or self.high_open):
                return f"{self.low:g}..{self.high:g}{unit}"
            return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}{unit}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}{unit}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {self.high:g}{unit}"
        return ""


def read_fields(f: "Fields", specs) -> dict:
    """{spec.name: value} of every spec in the mapping `f`: the keyword arguments of its dataclass."""
    return {s.name: s.read(f) for s in specs}


def check_fields(obj, specs, owner: str = "") -> None:
    """A dataclass's __post_init__ check: each spec's range on its attribute (ValueError names the field)."""
    for s in specs:
        s.check(getattr(obj, s.name), owner)


class DuplicateKeyError(yaml.YAMLError):
    """A mapping has the same key twice: PyYAML would keep the last one silently."""

    def __init__(self, key, line: int, first_line: int):
        super().__init__(f"line {line}: duplicate key {key!r} (first at line {first_line})")


class UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate mapping keys (`site:` twice in a config is an error
    naming the key and both lines, not the second one winning). Merge keys (<<) keep their meaning."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first_line: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = first_line.get(key)
                except TypeError:
                    continue
                line = key_node.start_mark.line + 1
                if seen is not None:
                    raise DuplicateKeyError(key, line, seen)
                first_line[key] = line
        return super().construct_mapping(node, deep)


def safe_load_unique(text: str):
    """yaml.safe_load, but a duplicate key raises DuplicateKeyError (a yaml.YAMLError)."""
    return yaml.load(text, Loader=UniqueKeyLoader)


def yaml_error_text(path, exc: yaml.YAMLError) -> str:
    """One line for a YAML parse error: `FILE:LINE:COL: not valid YAML: problem (context at LINE:COL)`.
    PyYAML's own text spans several lines with a quoted excerpt; its marks are 0-based."""
    mark = getattr(exc, "problem_mark", None)
    where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else f"{path}"
    problem = getattr(exc, "problem", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
    context, context_mark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if context and context_mark is not None:
        problem += f" ({context} at {context_mark.line + 1}:{context_mark.column + 1})"
    elif context:
        problem += f" ({context})"
    return f"{where}: not valid YAML: {' '.join(str(problem).split())}"


YAML_EXPONENT_NUMBER = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+")
"""A number in exponent notation as YAML 1.2 reads it. PyYAML implements YAML 1.1, whose float needs a dot
(`1.0e308`), so `1e308` loads as the text '1e308'; Fields.number and vector read it as the number it is."""


def _yaml_number(v):
    """v, or the float a YAML 1.1 string such as '1e308' (YAML_EXPONENT_NUMBER) spells."""
    if isinstance(v, str) and YAML_EXPONENT_NUMBER.fullmatch(v.strip()):
        return float(v)
    return v


def load_yaml_mapping(path) -> dict:
    """Load a YAML file whose top level must be a mapping."""
    path = Path(path)
    # from None below: each message names the file and carries the reader's own error; its traceback is noise
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    try:
        data = safe_load_unique(text)
    except DuplicateKeyError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(yaml_error_text(path, exc)) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping, got {type(data).__name__}")
    return data


class Fields:
    """A view of one YAML mapping at a dotted key path, for typed access with named errors."""

    def __init__(self, data, where: str, prefix: str = ""):
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: {prefix or 'top level'} must be a mapping, got {type(data).__name__}")
        self.data = data
        self.where = where
        self.prefix = prefix
        self._used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, message: str) -> ConfigError:
        return ConfigError(f"{self.where}: {self.key(name)}: {message}")

    def raw(self, name: str, default=_MISSING):
        self._used.add(name)
        if name not in self.data or self.data[name] is None:
            if default is _MISSING:
                raise ConfigError(f"{self.where}: missing key {self.key(name)}")
            return default
        return self.data[name]

    def has(self, name: str) -> bool:
        return name in self.data and self.data[name] is not None

    def section(self, name: str, default=_MISSING) -> "Fields":
        value = self.raw(name, default)
        return Fields(value, self.where, self.key(name))

    def number(self, name: str, default=_MISSING, *, min_value=None, max_value=None, positive=False) -> float:
        given = self.raw(name, default)
        v = _yaml_number(given)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(name, f"must be a finite number, got {given!r}")
        if positive and v <= 0:
            raise self.error(name, f"must be positive, got {v!r}")
        if min_value is not None and v < min_value:
            raise self.error(name, f"must be >= {min_value}, got {v!r}")
        if max_value is not None and v > max_value:
            raise self.error(name, f"must be <= {max_value}, got {v!r}")
        return float(v)

    def integer(self, name: str, default=_MISSING, *, min_value=None, max_value=None) -> int:
        v = self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"must be an integer, got {v!r}")
        if min_value is not None and v < min_value:
            raise self.error(name, f"must be >= {min_value}, got {v!r}")
        if max_value is not None and v > max_value:
            raise self.error(name, f"must be <= {max_value}, got {v!r}")
        return int(v)

    def boolean(self, name: str, default=_MISSING) -> bool:
        v = self.raw(name, default)
        if not isinstance(v, bool):
            raise self.error(name, f"must be true or false, got {v!r}")
        return v

    def text(self, name: str, default=_MISSING, choices=None) -> str:
        v = self.raw(name, default)
        if not isinstance(v, str):
            raise self.error(name, f"must be text, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}, got {v!r}")
        return v

    def vector(self, name: str, length: int, default=_MISSING, *, min_value=None) -> tuple[float, ...]:
        """A list of `length` finite numbers; a single number is repeated for every axis."""
        v = _yaml_number(self.raw(name, default))
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * length
        if not isinstance(v, (list, tuple)) or len(v) != length:
            raise self.error(name, f"must be a number or a list of {length} numbers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            x = _yaml_number(x)
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise self.error(name, f"element {i} must be a finite number, got {x!r}")
            if min_value is not None and x < min_value:
                raise self.error(name, f"element {i} must be >= {min_value}, got {x!r}")
            out.append(float(x))
        return tuple(out)

    def vector3(self, name: str, default=_MISSING, *, min_value=None) -> tuple[float, float, float]:
        """vector(name, 3): the (x, y, z) the dataclasses hold, typed as three floats."""
        return vec3(self.vector(name, 3, default, min_value=min_value))

    def expect_format(self, name: str, version: int) -> None:
        """The `format` and `version` keys every file format of ours starts with."""
        if self.text("format") != name:
            raise self.error("format", f"expected {name!r}")
        if self.integer("version") != version:
            raise self.error("version", f"unsupported (this reader knows version {version})")

    def reject_unknown(self) -> None:
        """Raise on keys nobody read: a misspelt key is an error, never silently ignored."""
        unknown = sorted(set(map(str, self.data)) - self._used)
        if unknown:
            raise ConfigError(f"{self.where}: unknown key(s) {', '.join(self.key(k) for k in unknown)}")
