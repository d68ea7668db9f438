"""Fuzzing the config loader: any mutation of the shipped configs loads or raises ConfigError naming the
file; nothing else escapes. NF_FUZZ_EXAMPLES sets the number of inputs per test (default 150)."""

import copy
import math
import os

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.app.config import load_config
from companion.domain.exceptions import ConfigError
from companion.domain.shipped import shipped_config_dir

EXAMPLES = int(os.environ.get("NF_FUZZ_EXAMPLES", "150"))
BASES = {name: yaml.safe_load((shipped_config_dir() / name).read_text()) for name in ("sim.yaml", "emulated.yaml", "pi.yaml", "sim-sitl.yaml")}
VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=12), st.lists(st.integers(-5, 5), max_size=5), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
                   st.just(float("nan")), st.just("/dev/null"), st.just(-1), st.just(0))


def paths(d, prefix=()):
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += paths(v, prefix + (k,))
    return out


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(base=st.sampled_from(sorted(BASES)), edits=st.lists(st.tuples(st.sampled_from(["set", "delete", "add"]), st.integers(0, 10**6), VALUES),
                                                          min_size=1, max_size=3))
def test_mutated_configs_load_or_raise_a_config_error(tmp_path, base, edits):
    d = copy.deepcopy(BASES[base])
    for op, where, value in edits:
        ps = paths(d)
        if not ps:
            break
        path = ps[where % len(ps)]
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        if not isinstance(parent, dict):
            continue
        if op == "delete":
            parent.pop(path[-1], None)
        elif op == "set":
            parent[path[-1]] = value
        else:
            parent[f"unknown_{where % 7}"] = value
    p = tmp_path / "fuzz.yaml"
    try:
        p.write_text(yaml.safe_dump(d, allow_unicode=True))
    except (yaml.YAMLError, ValueError):
        return
    try:
        cfg = load_config(p)
    except ConfigError as exc:
        assert str(p) in str(exc)
        return
    assert cfg.latitude_deg is None or math.isfinite(cfg.latitude_deg)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=800))
def test_random_bytes_raise_a_config_error(tmp_path, data):
    p = tmp_path / "bytes.yaml"
    p.write_bytes(data)
    try:
        load_config(p)
    except ConfigError as exc:
        assert "bytes.yaml" in str(exc)
