"""The BlueOS extension, as far as it can be checked without building the image: the Dockerfile's LABELs are
the JSON BlueOS's extension manager reads, /register_service answers what BlueOS's helper parses, the page
works under the helper's relative path, and the container's command is the documented one, naming a file
the wheel holds. Sources of each convention: docs/deploy.md "BlueOS extension"."""

import json
import re
import shlex
import subprocess
import sys
import zipfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import urljoin, urlsplit

import pytest
from web_support import request, serve_for, served, while_serving

from companion.app.config import load_config
from companion.service.web.blueos import REQUIRED, package_version

ROOT = Path(__file__).resolve().parents[3]
DOCKERFILE = ROOT / "deploy" / "blueos" / "Dockerfile"
SHIPPED_LINK = "/etc/north-finder"
"""The image links the installed wheel's companion/_shipped/config here (deploy/blueos/Dockerfile)."""
# BlueOS core/services/helper/main.py ServiceMetadata: required str fields, then the optional ones
BLUEOS_OPTIONAL = {"route", "new_page", "extra_query", "avoid_iframes", "sanitized_name", "works_in_relative_paths", "extras"}
# BlueOS-Extensions-Repository blueos_repository/extension/models.py ExtensionType
EXTENSION_TYPES = {"device-integration", "example", "theme", "other", "tool"}


def _dockerfile():
    """(labels, the CMD as a list, the final stage's FROM) as Docker reads them (a backslash-newline joins
    lines; ${ARG} is expanded with the ARG's default in a double-quoted value, never in a single-quoted one)."""
    text = DOCKERFILE.read_text().replace("\\\n", "")
    labels, cmd, base, args = {}, None, None, {}
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("ARG "):
            key, _, value = shlex.split(line[4:])[0].partition("=")
            args[key] = value
        elif line.startswith("LABEL "):
            assert not re.search(r"'[^']*\$\{", line), f"Docker does not expand a variable in single quotes: {line}"
            for part in shlex.split(line[6:]):
                key, _, value = part.partition("=")
                labels[key] = value if key == "readme" else re.sub(r"\$\{(\w+)\}", lambda m: args[m.group(1)], value)
        elif line.startswith("CMD "):
            cmd = json.loads(line[4:])
        elif line.startswith("FROM "):
            base = line.split()[1]
    return labels, cmd, base


def test_the_healthcheck_asks_the_pages_status_url_on_the_configs_port(tmp_path):
    """The HEALTHCHECK's URL is one the page serves (GET /api/status answers 200) on config/blueos.yaml's port."""
    text = DOCKERFILE.read_text().replace("\\\n", "")
    check = next(line for line in text.splitlines() if line.startswith("HEALTHCHECK "))
    url = re.search(r"http://127\.0\.0\.1:(\d+)(/[\w/]*)", check)
    assert url is not None, check
    port = int(url.group(1))
    import os
    os.environ.pop("NF_WEB_TOKEN", None)
    assert load_config(ROOT / "config" / "blueos.yaml").service.web.port == port
    with served(tmp_path) as b:
        serve_for(b, 1.0)
        status, _ = while_serving(b, lambda: request(b, "GET", url.group(2)))
    assert status == 200


def test_the_labels_are_the_json_blueos_reads():
    labels, _, _ = _dockerfile()
    assert labels["version"] == package_version()
    permissions = json.loads(labels["permissions"])
    host = permissions["HostConfig"]
    assert host["NetworkMode"] == "host"
    assert {d["PathOnHost"]: d["PathInContainer"] for d in host["Devices"]} == {
        "/dev/i2c-1": "/dev/i2c-1", "/dev/spidev0.0": "/dev/spidev0.0", "/dev/gpiochip0": "/dev/gpiochip0"}
    assert all(d["CgroupPermissions"] == "rwm" for d in host["Devices"])
    assert host["Binds"] == ["/usr/blueos/extensions/north-finder:/data"]
    authors = json.loads(labels["authors"])
    assert authors and all(set(a) == {"name", "email"} and re.fullmatch(r"[\w.+-]+@[\w-]+(\.[\w-]+)+", a["email"]) for a in authors)
    company = json.loads(labels["company"])
    assert set(company) == {"name", "about", "email"} and company["name"] and company["email"] == authors[0]["email"]
    links = json.loads(labels["links"])   # the extensions repository: website, support, docs; the rest extra links
    assert {"website", "support", "docs"} <= set(links) and all(v.startswith("https://") for v in links.values())
    assert labels["type"] in EXTENSION_TYPES
    tags = json.loads(labels["tags"])
    assert tags and all(t == t.lower() and t.replace("-", "").isalnum() for t in tags) and len(tags) <= 10
    assert re.fullmatch(r"core >= \d+\.\d+", labels["requirements"])
    assert labels["readme"] == "${README_URL}", "the publisher names the README's URL at build time"


def test_register_service_answers_the_fields_blueos_parses(tmp_path):
    with served(tmp_path) as b:
        serve_for(b, 1.0)
        status, meta = while_serving(b, lambda: request(b, "GET", "/register_service"))
    assert status == 200
    assert all(isinstance(meta[k], str) for k in REQUIRED)
    assert set(meta) - set(REQUIRED) <= BLUEOS_OPTIONAL
    assert meta["works_in_relative_paths"] is True and meta["version"] == package_version()
    assert meta["icon"].startswith("mdi-")
    assert re.sub(r"[^a-z0-9]", "", meta["name"].lower()) == "northfinder", "BlueOS serves it at /extensionv2/northfinder/"


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.urls = []

    def handle_starttag(self, tag, attrs):
        self.urls += [v for k, v in attrs if k in ("src", "href") and v]


def test_the_page_works_under_blueos_relative_path(tmp_path):
    """Every URL the page and its script use is relative, and each, resolved under /extensionv2/northfinder/
    and passed on without that prefix (as BlueOS's nginx location does), is served."""
    with served(tmp_path) as b:
        serve_for(b, 1.0)
        page = while_serving(b, lambda: request(b, "GET", "/"))[1]["text"]
        script = while_serving(b, lambda: request(b, "GET", "/static/app.js"))[1]["text"]
        refs = _Refs()
        refs.feed(page)
        urls = refs.urls + re.findall(r'(?:fetch|send)\("([^"]+)"', script)
        assert {"static/app.js", "static/style.css", "static/icon.svg", "api/events", "api/start", "api/cancel"} <= set(urls)
        base = "http://blueos.local/extensionv2/northfinder/"
        for url in urls:
            assert not url.startswith(("/", "http:", "https:")), f"{url} is not relative"
            path = urlsplit(urljoin(base, url)).path
            assert path.startswith("/extensionv2/northfinder/")
            if url.startswith("static/"):
                upstream = "/" + path.removeprefix("/extensionv2/northfinder/")
                assert while_serving(b, lambda: request(b, "GET", upstream))[0] == 200  # noqa: B023 (called within this iteration)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
                   check=True, capture_output=True)
    return zipfile.ZipFile(next(out.glob("north_finder-*.whl")))


def test_the_containers_command_is_the_documented_one_and_names_files_in_the_wheel(wheel):
    _, cmd, base = _dockerfile()
    text = DOCKERFILE.read_text()
    assert base == "debian:trixie-slim" and "ln -s " in text and f" {SHIPPED_LINK}" in text, "the image links the shipped config folder"
    documented = (ROOT / "docs" / "deploy.md").read_text()
    assert f"`{shlex.join(cmd)}`" in documented
    names = set(wheel.namelist())
    paths = [a for a in cmd if a.startswith("/")]
    assert paths and all(p.startswith(SHIPPED_LINK + "/") and "companion/_shipped/config/" + p.removeprefix(SHIPPED_LINK + "/") in names for p in paths)
    assert {f"companion/service/web/static/{n}" for n in ("index.html", "app.js", "style.css", "icon.svg")} <= names
    assert "north-finder = companion.app.cli:main" in wheel.read([n for n in names if n.endswith("entry_points.txt")][0]).decode()


def test_config_blueos_connects_to_blueos_router_and_serves_the_page(monkeypatch):
    monkeypatch.setenv("NF_WEB_TOKEN", "a-token-for-the-test-0123")
    c = load_config(ROOT / "config" / "blueos.yaml")
    assert c.service.link == "tcp:127.0.0.1:5777"
    assert c.service.web.enabled and c.service.web.bind == "0.0.0.0" and c.service.web.control_token == "a-token-for-the-test-0123"
    assert str(c.recordings_dir).startswith("/data/") and str(c.service.params_file).startswith("/data/")
    monkeypatch.delenv("NF_WEB_TOKEN")
    assert load_config(ROOT / "config" / "blueos.yaml").service.web.control_token is None
