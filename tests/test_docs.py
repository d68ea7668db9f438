"""The figures and examples in README.md and docs/*.md that code can check, checked against the code: a
stale one fails here. Each test names the page and the sentence it reads; the doctests of the pure
modules (DOCTEST_MODULES) run here too, so the README's test line runs them."""

import argparse
import doctest
import importlib
import math
import re
from pathlib import Path

import pytest

from companion.app.cli import EXIT_REJECTED, _parser
from companion.app.config import CONFIG_VERSION
from companion.domain.units import MAX_ABS_LATITUDE_DEG
from companion.northfinding.cramer_rao import white_noise_bound_deg
from companion.northfinding.earth_rate import EARTH_RATE_DPS, SIDEREAL_DAY_S, horizontal_earth_rate_dps
from companion.storage.recording import schema
from companion.storage.recording.reader import read_recording
from sim.scenario import MAX_SAMPLE_RATE_HZ, MAX_SAMPLES_PER_POSITION

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DOCTEST_MODULES = ["companion.northfinding.earth_rate", "companion.northfinding.circular", "companion.domain.units",
                   "companion.northfinding.allan_model"]


def text(name: str) -> str:
    return (ROOT / name).read_text()


def one_line(s: str) -> str:
    """The page with its line breaks as spaces: a sentence may wrap anywhere."""
    return re.sub(r"\s+", " ", s)


def found(pattern: str, page: str) -> re.Match:
    m = re.search(pattern, one_line(text(page)))
    assert m is not None, f"{page}: no sentence matching {pattern!r} (reworded? then update this test)"
    return m


# --- doctests of the pure modules ------------------------------------------------------------------

@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_the_doctests_of_the_pure_modules_hold(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no doctest"
    assert result.failed == 0


# --- cited files ------------------------------------------------------------------------------------

_CITED_PATH = re.compile(r"(?<![\w/.-])((?:docs|config|companion|sim|benchmarks|tests|deploy|mavlink_defs|\.ci)/[\w./-]*\w\."
                         r"(?:md|py|yaml|json|xml|txt|csv))")
_CITED_PAGE = re.compile(r"(?<![\w/.-])([A-Z][A-Za-z_-]*\.md)\b")


def cited_paths() -> list[tuple[str, str]]:
    """(citing file, path) of every repository path (docs/x.md, companion/.../y.py, config/z.yaml, ...) and
    every bare page name (README.md, METHOD.md) cited in the pages, the package, the simulator, the
    configs, the benchmarks and the tests (but this file); a path with a placeholder (NAME) or written by `--out` is
    not a citation."""
    sources = [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]
    for folder, pattern in (("companion", "**/*.py"), ("sim", "**/*.py"), ("config", "**/*.yaml"), ("benchmarks", "*.py"), ("tests", "**/*.py")):
        sources += sorted((ROOT / folder).glob(pattern))
    sources.remove(Path(__file__).resolve())  # this file's examples are not citations
    out = []
    for source in sources:
        s = source.read_text(errors="replace")
        for m in [*_CITED_PATH.finditer(s), *_CITED_PAGE.finditer(s)]:
            path = m.group(1)
            if re.search(r"(?:^|/)[A-Z]+\.", path) and not path.endswith(".md") or s[max(0, m.start() - 6):m.start()].endswith("--out "):
                continue
            out.append((str(source.relative_to(ROOT)), path))
    return out


def test_the_citations_are_found():
    cited = {p for _, p in cited_paths()}
    assert len(cited) > 50 and "docs/method.md" in cited


def test_every_cited_file_exists():
    """A page, docstring or test that cites a file names one in the repository (issue 27 item 5: METHOD.md
    was cited in `replay --method paper`'s output and three docs, and was not here; docs/method.md is)."""
    missing = sorted({(src, p) for src, p in cited_paths()
                      if not (ROOT / p).exists() and not (ROOT / src).parent.joinpath(p).exists()})
    assert missing == [], "cited, not in the repository: " + "; ".join(f"{src} cites {p}" for src, p in missing)


def test_every_cited_test_exists():
    """A page that cites a test as `tests/x.py::test_name` (also `tests/x.py::a`, `::b` in a row) names a
    test that is defined in that file: a renamed test fails here, not in a reader's search."""
    cited, missing = 0, []
    for page in PAGES:
        for m in re.finditer(r"(tests/[\w/]+\.py)((?:(?:`?,\s*`)?::\w+(?:\[[^\]]*\])?)+)", page.read_text()):
            body = (ROOT / m.group(1)).read_text() if (ROOT / m.group(1)).exists() else ""
            for name in re.findall(r"::(\w+)", m.group(2)):
                cited += 1
                if not re.search(rf"def {name}\b", body):
                    missing.append(f"{page.name}: {m.group(1)}::{name}")
    assert cited > 30
    assert missing == []


# --- commands ---------------------------------------------------------------------------------------

def _subparsers() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def documented_invocations() -> list[tuple[str, str, list[str]]]:
    """(page, command, flags) of every `north-finder COMMAND ...` in a code span or a code block line, and
    of every code span that starts with a command and a flag (`replay --method paper`)."""
    commands = set(_subparsers())
    out = []
    for page in PAGES:
        s = page.read_text()
        spans = re.findall(r"`([^`\n]+)`", s)
        pieces = spans + [line for block in re.findall(r"```[a-z]*\n(.*?)```", s, re.S) for line in block.splitlines()]
        pieces += re.findall(r"^    (.*north-finder .*)$", s, re.M)
        for piece in pieces:
            for m in re.finditer(r"(?:^|[\s/])north-finder ([a-z][a-z-]*)((?: +[^ ;&]+)*)", piece):
                out.append((page.name, m.group(1), re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", m.group(2))))
        for span in spans:
            m = re.match(r"([a-z][a-z-]*) (--.*)", span)
            if m and m.group(1) in commands:
                out.append((page.name, m.group(1), re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", m.group(2))))
    return out


def test_the_pages_show_commands():
    assert len(documented_invocations()) > 40


@pytest.mark.parametrize("page, command, flags", sorted(set((p, c, tuple(f)) for p, c, f in documented_invocations())))
def test_every_documented_command_and_flag_exists(page, command, flags):
    subs = _subparsers()
    assert command in subs, f"{page}: `north-finder {command}` is not a command ({', '.join(subs)})"
    known = {o for a in subs[command]._actions for o in a.option_strings}
    unknown = [f for f in flags if f not in known]
    assert not unknown, f"{page}: `north-finder {command}` has no {', '.join(unknown)}"


def test_the_readme_synopsis_lists_every_command_with_its_flags_existing():
    block = found(r"## Commands ``` (north-finder .*?) ```", "README.md").group(1)
    listed = re.findall(r"north-finder ([a-z][a-z-]*)", block)
    assert sorted(listed) == sorted(_subparsers()), "README.md's command synopsis and the CLI's commands differ"


def readme_synopsis_flags() -> dict[str, set[str]]:
    """command -> the flags README.md's "## Commands" block lists for it (a command's lines run on until
    the next `north-finder COMMAND` line)."""
    block = re.search(r"## Commands\s+```\n(.*?)```", text("README.md"), re.S)
    assert block is not None, "README.md: no ## Commands block"
    flags: dict[str, set[str]] = {}
    command = None
    for line in block.group(1).splitlines():
        m = re.match(r"north-finder ([a-z][a-z-]*)", line)
        if line.startswith("north-finder ["):
            command = None
            continue
        if m:
            command = m.group(1)
            flags.setdefault(command, set())
        if command is not None:
            flags[command] |= set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", line))
    return flags


@pytest.mark.parametrize("command", sorted(_subparsers()))
def test_the_readme_synopsis_lists_every_flag_of_the_command(command):
    """README.md "## Commands": every flag each command takes is on its synopsis line(s), and no other."""
    listed = readme_synopsis_flags()[command]
    taken = {o for a in _subparsers()[command]._actions for o in a.option_strings if o.startswith("--")} - {"--help"}
    assert sorted(taken - listed) == [], f"README.md: `north-finder {command}` takes these flags, the synopsis lacks them"
    assert sorted(listed - taken) == [], f"README.md: the synopsis of `north-finder {command}` lists flags it does not take"


def documented_examples() -> list[tuple[str, str]]:
    """(page, arguments) of every complete example on the pages: `north-finder COMMAND --flag ...` in a code
    span or a code block line, without synopsis brackets or an ellipsis (a shell comment cut off)."""
    out = []
    for page in PAGES:
        s = page.read_text()
        pieces = re.findall(r"`([^`\n]+)`", s) + [line for block in re.findall(r"```[a-z]*\n(.*?)```", s, re.S)
                                                  for line in block.splitlines()]
        for piece in pieces:
            for m in re.finditer(r"(?:^|[\s/])north-finder ([a-z][a-z-]*(?: +[^ ;&|#]+)*)", piece.split(" #")[0]):
                args = m.group(1)
                if "--" in args and "[" not in args and "..." not in args and not args.endswith("--help)"):
                    out.append((page.name, args))
    return out


def test_the_pages_show_complete_examples():
    assert len(documented_examples()) >= 10


@pytest.mark.parametrize("page, args", sorted(set(documented_examples())))
def test_every_documented_example_parses(page, args):
    """An example a reader can paste parses: its command exists, its flags exist and every required one is
    there. A span without `north-finder` (`replay --method paper`) names a flag and is not checked here."""
    import shlex

    from companion.app.cli_args import UsageError

    try:
        _parser().parse_args(shlex.split(args))
    except UsageError as exc:
        pytest.fail(f"{page}: `north-finder {args}` does not parse: {exc}")


def test_readme_exit_statuses_and_flag_limits():
    found(r"Exit status 3 for a rejected estimate, 2 with a message", "README.md")
    assert EXIT_REJECTED == 3
    m = found(r"`--latitude` within \+-(\d+) deg, `--sample-rate` at most (\d+) Hz and at most ([\d ]+) samples per simulated position", "README.md")
    assert float(m.group(1)) == MAX_ABS_LATITUDE_DEG
    assert float(m.group(2)) == MAX_SAMPLE_RATE_HZ
    assert int(m.group(3).replace(" ", "")) == MAX_SAMPLES_PER_POSITION
    assert int(found(r"the main config's `version` \(now (\d+)\)", "README.md").group(1)) == CONFIG_VERSION


def test_readme_lists_the_shipped_noise_profiles():
    m = found(r"Profiles: ((?:`[a-z0-9-]+`(?:, )?)+)", "README.md")
    listed = re.findall(r"`([a-z0-9-]+)`", m.group(1))
    shipped = sorted(p.stem for p in (ROOT / "config" / "noise-profiles").glob("*.yaml"))
    assert sorted(listed) == shipped


def readme_json_keys() -> tuple[set[str], set[str], set[str]]:
    """README "`replay --json` and `run --json` print one object: ...": (the keys of every estimate, plus
    `recording`), the keys for `replay`, the keys for `run` (with `truth_heading_deg` of simulations)."""
    m = found(r"`replay --json` and `run --json` print one object: (.*?), plus `recording` \(its directory\), "
              r"for `replay` (.*?), for `run` (.*?)\. A failed `run`", "README.md")
    every, replay, run = (set(re.findall(r"`([a-z_]+)`", g)) for g in m.groups())
    return every | {"recording"}, replay, run


@pytest.mark.parametrize("method", ["kalman", "paper"])
def test_readme_json_keys_of_replay_are_the_ones_it_prints(method, capsys):
    """replay of the golden (simulated) recording prints exactly the keys README lists for every estimate
    and for `replay`, and `truth_heading_deg`."""
    import json

    from companion.app.cli import main

    every, replay, _ = readme_json_keys()
    assert main(["replay", str(ROOT / "tests" / "data" / "golden-recording"), "--json", "--method", method]) == 0
    printed = set(json.loads(capsys.readouterr().out))
    assert sorted((every | replay | {"truth_heading_deg"}) - printed) == [], "documented for replay, not printed"
    assert sorted(printed - every - replay - {"truth_heading_deg"}) == [], "printed by replay, not documented for it"


@pytest.mark.slow  # a one-lap run: 30-35 s on the loaded 2-core machine (tests/test_cli.py::test_run_json the same)
def test_readme_json_keys_of_run_are_the_ones_it_prints(tmp_path, capsys):
    """A one-lap `run --json` on the simulator prints exactly the keys README lists for every estimate and
    for `run` (issue 27: `warnings` was listed for every output; `run` has none)."""
    import json

    from companion.app.cli import main

    every, replay, run = readme_json_keys()
    assert "warnings" in replay and "warnings" not in every | run
    assert main(["run", "--laps", "1", "--json", "--out", str(tmp_path / "r")]) == 0
    printed = set(json.loads(capsys.readouterr().out))
    assert sorted((every | run) - printed) == [], "documented for run, not printed"
    assert sorted(printed - every - run) == [], "printed by run, not documented for it"


def test_the_wall_time_and_memory_figures_come_with_their_command():
    """Wall times and RSS are measured ranges on a stated machine with the command (issue 27 items 1, 2):
    the test checks they are there, not a timing."""
    found(r"measured with `/usr/bin/time -v north-finder run` on a 2-core x86-64 machine: in a fresh venv after "
          r"`pip install .` \(\d+ s\), the very first run, which also generates the MAVLink dialect once, \d+ s of CPU, "
          r"\d+ s of wall time and a \d+ MB peak RSS, the runs after it \d+ s of CPU, \d+ s of wall time and \d+ MB "
          r"\(\d{4}-\d\d-\d\d, load about \d+; at a load of [\d-]+ the same took [\d-]+ s of CPU and [\d.-]+ min\)", "README.md")
    found(r"service RSS with the simulator in-process \| \d+ MB peak \(`north-finder run`, sim.yaml: [\d.-]+ MB over 3 runs, "
          r"[\d-]+, `/usr/bin/time -v north-finder run`", "docs/reliability.md")
    found(r"dialect generation \(once, in a child process\) \| \d+ MB for a moment, about \d+ s \(`XDG_CACHE_HOME=", "docs/reliability.md")


@pytest.mark.slow  # the default run (30-80 s on the loaded 2-core machine) and the paper's (about 5 min)
@pytest.mark.parametrize("config", ["sim.yaml", "sim-paper.yaml"])
def test_the_shipped_runs_give_the_documented_headings(config, tmp_path, capsys):
    """docs/benchmarks.md's "now" rows: `run --config config/C` gives the heading and sigma printed there
    (the simulator is seeded, so they are exact to the printed digits); for sim.yaml also the disk use
    per hour of docs/reliability.md "Resource use" (samples.csv and telemetry.tlog)."""
    import json

    from companion.app.cli import main

    m = found(rf"\| {re.escape(config)} (?:\(the default `north-finder run`\) )?\| now \([0-9a-f]+, [\d-]+\) \| \d+ \| [\d-]+ \| "
              r"([\d.]+) \+- ([\d.]+) \|", "docs/benchmarks.md")
    assert main(["run", "--config", str(ROOT / "config" / config), "--out", str(tmp_path / "r"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (f"{d['heading_deg']:.2f}", f"{d['sigma_deg']:.2f}") == m.groups()
    if config == "sim.yaml":
        disk = found(r"disk per hour of acquisition \| ([\d.]+) MB/h `samples.csv` .*?, ([\d.]+) MB/h `telemetry.tlog`", "docs/reliability.md")
        rec = Path(d["recording"])
        per_h = [(rec / f).stat().st_size / 1e6 / d["service_time_h"] for f in ("samples.csv", "telemetry.tlog")]
        assert [f"{per_h[0]:.1f}", f"{per_h[1]:.1f}"] == list(disk.groups())


def _readme_paper_method_sentence() -> re.Match:
    return found(r"on `paper-mpu9250` \(the noise the paper printed\) errors of ([+-]\d+), ([+-]\d+) and ([+-]\d+) deg .*? "
                 r"Our `kalman` method on the same recordings: errors ([+-][\d.]+), .*?RMS (\d+) and (\d+) deg for the paper's method\)",
                 "README.md")


def test_readme_paper_method_rms_is_the_evaluations():
    """README "A word on the paper's accuracy claim": its Monte-Carlo RMS figures are docs/evaluation.md's."""
    m = _readme_paper_method_sentence()
    rms = dict(re.findall(r"^\| ([a-z0-9-]+) \(N = [\d.]+\) \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|", text("docs/evaluation.md"), re.M))
    assert (m.group(5), m.group(6)) == (f"{float(rms['paper-mpu9250']):.0f}", f"{float(rms['datasheet-mpu9250']):.0f}")


@pytest.mark.slow  # a 17-lap simulation and two replays: about 60 s on the loaded 2-core machine
def test_readme_paper_method_on_an_mpu9250_seed_1(tmp_path, capsys):
    """README: seed 1 of `simulate --profile paper-mpu9250 --laps 17 --heading 101.25` gives the first error
    listed for `replay --method paper` (-174 deg) and for `kalman`."""
    import json

    from companion.app.cli import main

    m = _readme_paper_method_sentence()
    rec = tmp_path / "rec"
    assert main(["simulate", "--profile", "paper-mpu9250", "--laps", "17", "--heading", "101.25", "--seed", "1", "--out", str(rec)]) == 0
    capsys.readouterr()
    errors = []
    for method in ("paper", "kalman"):
        assert main(["replay", str(rec), "--method", method, "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["quality"] == "ok"
        errors.append((d["heading_deg"] - d["truth_heading_deg"] + 180.0) % 360.0 - 180.0)
    assert f"{errors[0]:+.0f}" == m.group(1)
    assert f"{errors[1]:+.0f}" == f"{float(m.group(4)):+.0f}"


# --- the Earth rate and what follows from it --------------------------------------------------------

def test_architecture_earth_rate_figures():
    m = found(r"Earth rate Omega = 360 deg per sidereal day \(([\d.]+) s\): ([\d.]+) deg/h\. A = Omega cos L "
              r"\(([\d.e-]+) deg/s at ([\d.]+) N; the paper's ([\d.e-]+) uses the 86400 s day\)", "docs/architecture.md")
    day, per_hour, a, lat, paper_a = m.groups()
    assert float(day) == round(SIDEREAL_DAY_S, 2)
    assert per_hour == f"{EARTH_RATE_DPS * 3600:.3f}"
    assert float(a) == float(f"{horizontal_earth_rate_dps(float(lat)):.2e}")
    assert float(paper_a) == float(f"{360.0 / 86400.0 * math.cos(math.radians(float(lat))):.2e}")


def test_every_expected_horizontal_earth_rate_in_the_docs():
    seen = 0
    for page in PAGES:
        for rate, lat in re.findall(r"([\d.]+) deg/h expected at latitude ([\d.]+) deg", one_line(page.read_text())):
            assert rate == f"{horizontal_earth_rate_dps(float(lat)) * 3600:.2f}", f"{page.name}: {rate} deg/h at {lat} deg"
            seen += 1
    assert seen >= 5


@pytest.mark.parametrize("page", ["docs/recording-format.md", "companion/domain/units.py"])
def test_sigma_grows_as_sec_latitude_as_the_pages_say(page):
    m = found(r"1\.22x the equator's at (?:the paper's )?35\.26 deg, 2x at 60, 5\.8x at 80, 57x at 89\)?[.;] [Bb]eyond 89 deg A is below ([\d.]+) deg/h", page)
    for factor, lat in ((1.22, 35.26), (2.0, 60.0), (5.8, 80.0), (57.0, 89.0)):
        digits = 2 if factor < 2 else (0 if factor > 10 else 1)
        assert round(1.0 / math.cos(math.radians(lat)), digits) == factor
    assert horizontal_earth_rate_dps(89.0) * 3600 < float(m.group(1))


def test_evaluation_cramer_rao_figures():
    m = found(r"Figures at ([\d.]+) N \(A = ([\d.e-]+) deg/s\) for 1 deg \(1 sigma\): MPU9250 datasheet \(N = ([\d.]+)\) ([\d.]+) h of dwell "
              r"on one axis, ([\d.]+) h on two; the paper's printed Allan figure \(N = ([\d.]+)\) about (\d+) h; a tactical MEMS gyro "
              r"\(N = ([\d.]+)\) about (\d+) h", "docs/evaluation.md")
    lat, a, n_ds, h1, h2, n_paper, h_paper, n_tac, h_tac = m.groups()
    amplitude = horizontal_earth_rate_dps(float(lat))
    assert float(a) == float(f"{amplitude:.2e}")

    def hours_for_1_deg(n, axes):
        t_s = 2.0 * n ** 2 / (amplitude ** 2 * math.radians(1.0) ** 2 * axes)
        assert float(white_noise_bound_deg(n, amplitude, t_s, axes)) == pytest.approx(1.0)
        return t_s / 3600.0

    assert h1 == f"{hours_for_1_deg(float(n_ds), 1):.1f}" and h2 == f"{hours_for_1_deg(float(n_ds), 2):.1f}"
    assert h_paper == f"{hours_for_1_deg(float(n_paper), 1):.0f}" and h_tac == f"{hours_for_1_deg(float(n_tac), 1):.0f}"


def test_evaluation_what_the_bound_means_for_the_papers_claim():
    m = found(r"white noise the paper printed for its own gyro x \(([\d.]+) deg/s at tau = 1 s\), the Cramér-Rao bound after (\d+) laps "
              r"of (\d+) x (\d+) s is ([\d.]+) deg \(1 sigma\) on that axis; 1 deg needs about (\d+) h of dwell\. Even the datasheet's "
              r"([\d.]+) deg/s/sqrt\(Hz\) needs ([\d.]+) h on one axis", "docs/evaluation.md")
    n_paper, laps, positions, dwell_s, bound, h_paper, n_ds, h_ds = m.groups()
    amplitude = horizontal_earth_rate_dps(35.26)
    t_s = int(laps) * int(positions) * float(dwell_s)
    assert bound == f"{float(white_noise_bound_deg(float(n_paper), amplitude, t_s)):.1f}"
    hours = [2.0 * float(n) ** 2 / (amplitude * math.radians(1.0)) ** 2 / 3600.0 for n in (n_paper, n_ds)]
    assert h_paper == f"{hours[0]:.0f}" and h_ds == f"{hours[1]:.1f}"


# --- the recording format ---------------------------------------------------------------------------

def test_recording_format_header_units_keys_and_limits():
    page = one_line(text("docs/recording-format.md"))
    assert f"exactly: {','.join(schema.COLUMNS)} then" in page
    assert "exactly `{" + ", ".join(f"{k}: {v}" for k, v in schema.UNITS.items()) + "}`" in page
    keys = re.findall(r"^\| `([a-z_]+)` \|", text("docs/recording-format.md").split("## samples.csv")[0], re.M)
    assert sorted(keys) == sorted(schema._REQUIRED + schema._OPTIONAL)
    assert f"0..{schema.MAX_INDEX} (2^31 - 1" in page
    m = found(r"`sample_rate_hz` <= ([\d ]+) Hz, `dwell_s` <= ([\d ]+) s, their product \(samples per dwell\) <= ([\d ]+), "
              r"a samples line <= ([\d ]+) bytes, one dwell <= ([\d ]+) rows, <= ([\d ]+) positions, `recording.yaml` and "
              r"`restarts.jsonl` <= 1 MiB", "docs/recording-format.md")
    figures = [float(g.replace(" ", "")) for g in m.groups()]
    assert figures == [schema.MAX_SAMPLE_RATE_HZ, schema.MAX_DWELL_S, schema.MAX_DWELL_SAMPLES, schema.MAX_LINE_BYTES,
                       schema.MAX_DWELL_SAMPLES, schema.MAX_POSITIONS]
    assert schema.MAX_METADATA_BYTES == 1 << 20


def test_the_recording_format_example_reads_as_the_page_says(tmp_path):
    example = text("docs/recording-format.md").split("## Example", 1)[1]
    meta, samples = re.findall(r"```[a-z]*\n(.*?)```", example, re.S)[:2]
    (tmp_path / schema.META_FILE).write_text(meta)
    (tmp_path / schema.SAMPLES_FILE).write_text(samples)
    rec = read_recording(tmp_path)
    said = one_line(example)
    m = re.search(r"reads as (\d+) samples in (\d+) dwells \(lap 0, positions 0 and 1, at yaw ([\d.]+) and ([\d.]+) deg\), "
                  r"with the warning `([^`]+)`", said)
    assert m is not None, "docs/recording-format.md: the example's sentence saying what it reads as"
    assert rec.n_samples == int(m.group(1))
    dwells = rec.dwells()
    assert len(dwells) == int(m.group(2)) and [(d.lap, d.position) for d in dwells] == [(0, 0), (0, 1)]
    assert [d.yaw_deg for d in dwells] == [float(m.group(3)), float(m.group(4))]
    assert list(rec.warnings) == [m.group(5)]
