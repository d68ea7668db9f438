"""`north-finder check-config`: every problem of a config file, each naming its key, without starting
anything (no hardware, no link, no file written).

The loader (config.py) stops at the first problem, so that a service never starts on a half-valid
config. To report every problem, the check loads the file, records the problem, repairs the key it names
in a copy of the YAML mapping and loads again, until the copy loads: a bad or unknown key is removed (its
default then applies), and a key that has no default takes the value the shipped config of the same
hardware has (config/sim.yaml, emulated.yaml or pi.yaml), which is known to load. A problem whose key
cannot be repaired that way (one that names a section, or another file) ends the check there, and the
report says that more problems may hide behind it. The repaired copy is never written anywhere.
"""

import copy
import re
from dataclasses import dataclass, field
from pathlib import Path

from companion.app.config import ServiceConfig, config_from_mapping
from companion.domain.exceptions import ConfigError
from companion.domain.shipped import shipped_config_dir
from companion.domain.yaml_fields import load_yaml_mapping

MAX_PROBLEMS = 100
"""A file with more problems than this is reported up to here (each repair is one more load)."""
SHIPPED_FOR_HARDWARE = {"sim": "sim.yaml", "emulated": "emulated.yaml", "pi": "pi.yaml"}

_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


@dataclass(frozen=True)
class Problem:
    key: str | None
    """The dotted key it names (None: the file as a whole, or another file)."""
    message: str
    """The loader's message, as `run` would print it."""


@dataclass
class ConfigCheck:
    path: Path
    problems: list[Problem] = field(default_factory=list)
    complete: bool = True
    """False: the check stopped at a problem it could not repair past; more may follow it."""
    config: ServiceConfig | None = None
    """The loaded config when there was no problem."""

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        c = self.config
        return {
            "config": str(self.path),
            "ok": self.ok,
            "complete": self.complete,
            "problems": [{"key": p.key, "message": p.message} for p in self.problems],
            "summary": None if c is None else {
                "hardware": c.hardware, "link": c.service.link, "schedule": c.procedure.schedule.name,
                "laps": c.procedure.laps, "method": str(c.procedure.method), "latitude_deg": c.latitude_deg,
                "recordings_dir": str(c.recordings_dir),
            },
        }


def _split(key: str) -> list[str | int] | None:
    parts: list[str | int] = []
    pos = 0
    for m in _PART.finditer(key):
        if m.start() != pos and key[pos:m.start()] != ".":
            return None
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    return parts if parts and pos == len(key) else None


def _lookup(data, parts):
    """(the container holding the last part, the last part), or None when the path is not in `data`."""
    for p in parts[:-1]:
        if isinstance(p, int) and isinstance(data, list) and p < len(data):
            data = data[p]
        elif isinstance(p, str) and isinstance(data, dict) and p in data:
            data = data[p]
        else:
            return None
    last = parts[-1]
    ok = (isinstance(last, str) and isinstance(data, dict) and last in data) or (isinstance(last, int) and isinstance(data, list) and last < len(data))
    return (data, last) if ok else None


def _set(data: dict, parts, value) -> bool:
    for p in parts[:-1]:
        if isinstance(p, str) and isinstance(data, dict):
            data = data.setdefault(p, {})
            if data is None:
                return False
        else:
            return False
    if not isinstance(data, dict) or not isinstance(parts[-1], str):
        return False
    data[parts[-1]] = value
    return True


def _shipped_value(hardware, parts):
    name = SHIPPED_FOR_HARDWARE.get(hardware, "sim.yaml") if isinstance(hardware, str) else "sim.yaml"
    found = _lookup(load_yaml_mapping(shipped_config_dir() / name), parts)
    return None if found is None else copy.deepcopy(found[0][found[1]])


def _keys_of(message: str) -> list[str]:
    """The keys a loader message names (after the file's `path: `)."""
    if message.startswith("missing key "):
        return [message[len("missing key "):].strip()]
    if message.startswith("unknown key(s) "):
        return [k.strip() for k in message[len("unknown key(s) "):].split(",")]
    m = re.match(r"([A-Za-z0-9_.\[\]]+)(: | must be a mapping)", message)
    return [m.group(1)] if m else []


def check_config(path: str | Path) -> ConfigCheck:
    path = Path(path)
    report = ConfigCheck(path)
    try:
        data = load_yaml_mapping(path)
    except ConfigError as exc:
        report.problems.append(Problem(None, str(exc)))
        report.complete = False
        return report
    work = copy.deepcopy(data)
    head = f"{path}: "
    repaired: dict[str, int] = {}
    while len(report.problems) < MAX_PROBLEMS:
        try:
            config = config_from_mapping(work, path)
        except ConfigError as exc:
            text = str(exc)
            own = text.startswith(head)
            keys = _keys_of(text[len(head):]) if own else []
            missing = text[len(head):].startswith("missing key ")
            if len(keys) == 1 and missing and keys[0] in repaired:
                if _repair(work, keys[0], text[len(head):], repaired):
                    continue  # a required key the check removed: its problem is said; the shipped value now
                report.complete = False
                return report
            if len(keys) == 1 and not missing and _is_consequence(work, keys[0], repaired):
                continue
            report.problems.append(Problem(keys[0] if len(keys) == 1 else (", ".join(keys) or None), text))
            if not keys or not all(_repair(work, k, text[len(head):], repaired) for k in keys):
                report.complete = False
                return report
            continue
        if report.ok:
            report.config = config
        return report
    report.complete = False
    return report


def _parent(key: str) -> str:
    return key.rpartition(".")[0]


def _is_consequence(work: dict, key: str, repaired: dict[str, int]) -> bool:
    """A problem about an absent key of a section whose other key the check itself removed
    (service.nmea.serial "needs serial and/or udp" once the bad udp is gone) is that repair's consequence,
    not the file's: the whole section is then removed instead (or, required, taken from the shipped
    config), and nothing more is said."""
    section, parts = _parent(key), _split(key)
    if not section or parts is None or _lookup(work, parts) is not None or key in repaired or section in repaired:
        return False  # the key is there (its own problem), or it is the section's first repair
    if not any(_parent(k) == section for k in repaired):
        return False
    return _repair(work, section, "", repaired, whole_section=True)


def _repair(work: dict, key: str, message: str, repaired: dict[str, int], whole_section: bool = False) -> bool:
    """Change `key` in the working copy so that the next load gets past it: remove it (its default
    applies), and the second time (no default, or the default fails too) take the shipped value."""
    parts = _split(key)
    if parts is None:
        return False
    n = repaired.get(key, 0)
    repaired[key] = n + 1
    found = _lookup(work, parts)
    if n == 0 and found is not None and not message.startswith("missing key "):
        container, last = found
        if isinstance(container[last], dict) and not whole_section and not message.startswith("unknown key(s) ") and "must be a mapping" not in message:
            return False  # a problem of a whole section (a combination of its keys): no one key to repair
        del container[last]
        return True
    if n <= 1:
        value = _shipped_value(work.get("hardware"), parts)
        if value is not None:
            return _set(work, parts, value)
    return False


def format_check(report: ConfigCheck) -> str:
    lines = [p.message for p in report.problems]
    if report.ok and report.config is not None:
        c = report.config
        lines.append(f"{report.path}: ok (hardware {c.hardware}, link {c.service.link}, schedule {c.procedure.schedule.name}, "
                     f"up to {c.procedure.laps} laps, method {c.procedure.method})")
    else:
        n = len(report.problems)
        more = "" if report.complete else "; the check stopped there, more problems may follow it"
        lines.append(f"{report.path}: {n} problem{'s' if n != 1 else ''}{more}")
    return "\n".join(lines)
