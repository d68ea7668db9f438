"""The state table: every state is in the dialect's enum, docs/service.md draws exactly this table."""

import re
from pathlib import Path

import pytest

from companion.mavlink import dialect
from companion.service.states import TRANSITIONS, WHY, check_transition, mermaid

DOC = Path(__file__).resolve().parents[2] / "docs" / "service.md"


def test_every_state_is_a_dialect_enum_entry_and_every_transition_has_a_reason():
    d = dialect.load()
    enum = {k[len("NORTH_FINDER_STATE_"):].lower() for k in dir(d) if k.startswith("NORTH_FINDER_STATE_") and k != "NORTH_FINDER_STATE_ENUM_END"}
    assert set(TRANSITIONS) == enum
    assert set(WHY) == {(a, b) for a, bs in TRANSITIONS.items() for b in bs}


def test_the_docs_diagram_is_the_table():
    block = re.search(r"```mermaid\n(.*?)\n```", DOC.read_text(), re.S).group(1)
    assert block == mermaid()


def test_an_illegal_transition_raises():
    check_transition("acquiring", "injecting")
    with pytest.raises(RuntimeError, match="stage_unknown -> leveling"):
        check_transition("stage_unknown", "leveling")
