"""The status page's pure text functions (static/app.js) run in node: what the operator reads for each
kind of injected heading (anytime injection, issue 24: "the status page and STATUSTEXT say which it is").
Skipped where node is not installed (the browser test drives the whole page in Chromium)."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

APP_JS = Path(__file__).resolve().parents[3] / "companion" / "service" / "web" / "static" / "app.js"
NODE = shutil.which("node")


def _injected_text(inj: dict) -> str:
    script = f"const m = require({json.dumps(str(APP_JS))}); process.stdout.write(m.injectedText({json.dumps(inj)}));"
    return subprocess.run([NODE, "-e", script], capture_output=True, text=True, check=True, timeout=60).stdout  # type: ignore[list-item]


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_the_injected_heading_says_whether_it_is_provisional_or_final():
    base = {"heading_deg": 101.254, "sigma_deg": 0.81, "enabled": True, "lost_reason": ""}
    assert _injected_text({**base, "heading_kind": "provisional"}) == "101.25 ± 0.81 deg, provisional: a run is still refining it"
    assert _injected_text({**base, "heading_kind": "final"}) == "101.25 ± 0.81 deg (final)"
    assert _injected_text({**base, "heading_kind": "final", "enabled": False}) == "101.25 ± 0.81 deg (final) (injection off: NF_INJECT = 0)"
    assert _injected_text({**base, "heading_deg": None, "heading_kind": "none", "lost_reason": "the vehicle moved"}) == "none (the vehicle moved)"
