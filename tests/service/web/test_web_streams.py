"""The status page's server beyond one page: event-stream slots (nobody locks the token holder out), POSTs
through a proxy that drops the port as BlueOS's nginx does, the run archive (streamed, replayable), plain
404s and the version (companion/service/web/server.py)."""

import http.client
import io
import json
import subprocess
import sys
import tarfile
import tracemalloc

import pytest
from web_support import TOKEN, LoopbackApp, request, serve_for, served, while_serving

from companion.domain.version import package_version
from companion.service.web.server import MAX_CONTROL_STREAMS, MAX_EVENT_CLIENTS, MAX_STREAMS_PER_ADDRESS, write_run_archive


def _open_stream(b, headers=None) -> tuple[int, http.client.HTTPConnection, http.client.HTTPResponse]:
    conn = http.client.HTTPConnection("127.0.0.1", b.web.port, timeout=30)
    conn.request("GET", "/api/events", headers={"Accept": "text/event-stream", **(headers or {})})
    r = conn.getresponse()
    return r.status, conn, r


def _first_event(r) -> dict:
    while True:
        line = r.fp.readline()
        if not line:
            raise EOFError("the event stream ended")
        if line.startswith(b"data: "):
            return json.loads(line[6:])


def test_a_token_holder_always_gets_a_stream_and_anonymous_ones_are_limited_per_address(tmp_path):
    with served(tmp_path) as b:
        serve_for(b, 2.0)

        def clients():
            opened, out, held = [], {}, []
            try:
                # one address: MAX_STREAMS_PER_ADDRESS, then 503 naming the limit
                for _ in range(MAX_STREAMS_PER_ADDRESS):
                    status, conn, r = _open_stream(b, {"X-Real-IP": "192.168.2.10"})
                    opened.append(conn)
                    assert status == 200 and _first_event(r)["state"] == "idle"
                status, conn, r = _open_stream(b, {"X-Real-IP": "192.168.2.10"})
                out["same_address"] = (status, r.read().decode(), r.getheader("Retry-After"))
                conn.close()
                # other addresses fill the anonymous slots; then nobody anonymous gets one
                for i in range(MAX_EVENT_CLIENTS - MAX_STREAMS_PER_ADDRESS):
                    status, conn, r = _open_stream(b, {"X-Real-IP": f"192.168.2.{20 + i}"})
                    opened.append(conn)
                    assert status == 200
                status, conn, r = _open_stream(b, {"X-Real-IP": "192.168.2.99"})
                out["full"] = (status, r.read().decode())
                conn.close()
                # the token holder: always a stream, even with every anonymous slot taken
                for _ in range(MAX_CONTROL_STREAMS + 1):
                    status, conn, r = _open_stream(b, {"Authorization": f"Bearer {TOKEN}"})
                    assert status == 200 and _first_event(r)["control"] == {"enabled": True}
                    held.append((conn, r))
                    opened.append(conn)
                # the fifth took the oldest token stream's slot: that one ends
                oldest = held[0][1]
                while oldest.fp.readline():
                    pass
                out["oldest_closed"] = True
                status, conn, r = _open_stream(b, {"Authorization": "Bearer not-the-token-0123456789"})
                out["wrong_token"] = (status, r.read().decode())
                conn.close()
            finally:
                for c in opened:
                    c.close()
                for _, r in held:
                    r.close()
            return out

        out = while_serving(b, clients)
    assert out["same_address"] == (503, f"at most {MAX_STREAMS_PER_ADDRESS} event streams per client address", "2")
    assert out["full"] == (503, f"all {MAX_EVENT_CLIENTS} event-stream slots are taken; the control token gets a reserved one")
    assert out["oldest_closed"]
    assert out["wrong_token"] == (401, "wrong control token")


def test_x_real_ip_counts_only_from_this_computer(tmp_path):
    """From the loopback (BlueOS's nginx) X-Real-IP names the client; the server's own rule, checked directly."""
    with served(tmp_path) as b:
        web = b.web

        class Fake:
            def __init__(self, remote, real):
                self.remote, self.headers = remote, {"X-Real-IP": real}

        assert web._address(Fake("127.0.0.1", "192.168.2.10")) == "192.168.2.10"
        assert web._address(Fake("192.168.2.50", "192.168.2.10")) == "192.168.2.50"
        assert web._address(Fake("127.0.0.1", "not an address")) == "127.0.0.1"


class _PortDroppingProxy(LoopbackApp):
    """A small reverse proxy doing what BlueOS's nginx location for an extension does
    (bluerobotics/BlueOS core/services/helper/main.py Helper.setup_nginx_route: `proxy_set_header Host $host`,
    X-Real-IP $remote_addr, X-Forwarded-For, X-Forwarded-Proto $scheme): the Host passed on is the browser's
    host name without its port."""

    def __init__(self, upstream_port: int):
        from aiohttp import ClientSession, web

        self.seen_hosts: list[str] = []

        async def forward(request):
            host = request.headers.get("Host", "")
            name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
            headers = {k: v for k, v in request.headers.items() if k.lower() not in ("host", "content-length", "transfer-encoding", "connection")}
            headers.update({"Host": name, "X-Real-IP": request.remote, "X-Forwarded-For": request.remote, "X-Forwarded-Proto": "http"})
            self.seen_hosts.append(name)
            async with ClientSession(auto_decompress=False) as session:
                async with session.request(request.method, f"http://127.0.0.1:{upstream_port}{request.path_qs}", headers=headers,
                                           data=await request.read()) as up:
                    return web.Response(status=up.status, body=await up.read(), headers={"Content-Type": up.headers.get("Content-Type", "")})

        super().__init__(forward)


def _post_via(port: int, headers: dict) -> tuple[int, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request("POST", "/api/start", body=b"{}", headers={"Content-Type": "application/json", "Authorization": f"Bearer {TOKEN}",
                                                                  **headers})
        r = conn.getresponse()
        return r.status, json.loads(r.read())
    finally:
        conn.close()


def test_a_same_origin_post_through_a_proxy_that_drops_the_port_is_taken_a_cross_site_one_never(tmp_path):
    """Through the proxy the Host is "127.0.0.1" (no port) and the browser's Origin http://127.0.0.1:PORT. With
    the browser's Sec-Fetch-Site: same-origin the POST reaches the service (refused only for the service's
    own reason: the vehicle is armed); cross-site, same-site (another port of the vehicle) or unattested, never."""
    with served(tmp_path) as b:
        b.autopilot.armed = True
        serve_for(b, 3.0)
        proxy = _PortDroppingProxy(b.web.port)
        try:
            own = f"http://127.0.0.1:{proxy.port}"
            cases = {
                "same-origin": {"Origin": own, "Sec-Fetch-Site": "same-origin"},
                "cross-site": {"Origin": "http://evil.example", "Sec-Fetch-Site": "cross-site"},
                "other host, claims same-origin": {"Origin": f"http://192.168.2.2:{proxy.port}", "Sec-Fetch-Site": "same-origin"},
                "other port of the vehicle": {"Origin": "http://127.0.0.1:7777", "Sec-Fetch-Site": "same-site"},
                "no Sec-Fetch-Site": {"Origin": own},
                "other scheme": {"Origin": f"https://127.0.0.1:{proxy.port}", "Sec-Fetch-Site": "same-origin"},
            }
            answers = while_serving(b, lambda: {name: _post_via(proxy.port, h) for name, h in cases.items()})
        finally:
            proxy.close()
        assert set(proxy.seen_hosts) == {"127.0.0.1"}, "the proxy passed the host without its port"
        assert answers["same-origin"] == (409, {"taken": False, "result": "denied", "reason": "vehicle armed: turntable must not move"})
        for name in cases.keys() - {"same-origin"}:
            status, body = answers[name]
            assert status == 403 and body["reason"].startswith("cross-site request refused"), name
        assert b.service.pending_start is None and not b.service.outcomes


def test_a_finished_run_downloads_as_one_archive_that_replay_reads(tmp_path):
    with served(tmp_path, procedure={"laps": 1}) as b:
        serve_for(b, 3.0)
        b.ground_station.start(laps=1)
        b.service.serve(until=lambda s: s.alignment_done(), max_s=3600.0)
        serve_for(b, 1.0)
        outcome = b.service.outcomes[-1]
        name = outcome.recording.name
        snap = while_serving(b, lambda: request(b, "GET", "/api/status"))[1]
        # one source for "autopilot took it": the run's row and the heading card say the same, once it is known
        assert outcome.accepted is True
        assert snap["injection"]["run"] == name and snap["injection"]["accepted"] is True
        assert snap["runs"][0]["name"] == name and snap["runs"][0]["accepted"] is True

        def fetch(path, token=None):
            conn = http.client.HTTPConnection("127.0.0.1", b.web.port, timeout=60)
            try:
                conn.request("GET", path, headers={"Authorization": f"Bearer {token}"} if token else {})
                r = conn.getresponse()
                return r.status, dict(r.getheaders()), r.read()
            finally:
                conn.close()

        got = while_serving(b, lambda: {"ok": fetch(f"/api/runs/{name}/archive", TOKEN), "anon": fetch(f"/api/runs/{name}/archive"),
                                        "wrong": fetch(f"/api/runs/{name}/archive", "not-the-token-0123456789"),
                                        "unknown": fetch("/api/runs/run-not-there/archive", TOKEN),
                                        "traversal": fetch("/api/runs/..%2F..%2Fetc/archive", TOKEN)})
    status, headers, body = got["ok"]
    assert status == 200 and headers["Content-Type"] == "application/gzip"
    assert headers["Content-Disposition"] == f'attachment; filename="{name}.tar.gz"'
    assert got["anon"][0] == 401 and got["wrong"][0] == 401
    assert got["unknown"][0] == 404 and b"run-not-there" not in got["unknown"][2]
    assert got["traversal"][0] == 404
    out = tmp_path / "unpacked"
    with tarfile.open(fileobj=io.BytesIO(body), mode="r:gz") as tar:
        names = tar.getnames()
        tar.extractall(out, filter="data")
    assert "summary.json" in names and f"{name}/recording.yaml" in names and f"{name}/journal.json" in names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["format"] == "north-finder-run-summary" and summary["version"] == package_version()
    assert summary["run"]["name"] == name and summary["run"]["state"] == "done"
    assert summary["run"]["heading_deg"] == pytest.approx(outcome.heading_deg, abs=1e-9)
    replay = subprocess.run([sys.executable, "-m", "companion", "replay", str(out / name), "--json"], capture_output=True, text=True,
                            timeout=300)
    assert replay.returncode == 0, replay.stderr
    result = json.loads(replay.stdout)
    assert result["heading_deg"] == pytest.approx(outcome.heading_deg, abs=1e-6)


def test_the_archive_is_packed_in_constant_memory(tmp_path):
    """A 24 MB recording goes out with less than 2 MB held (tarfile's stream mode, one block at a time)."""
    run = tmp_path / "run-big"
    run.mkdir()
    with open(run / "samples.csv", "wb") as f:
        block = b"1.000000,0.001,0.002,0.003\n" * 4096
        for _ in range(24 * 1024 * 1024 // len(block)):
            f.write(block)

    class Sink:
        size = 0

        def write(self, data):
            self.size += len(data)
            return len(data)

    sink = Sink()
    tracemalloc.start()
    try:
        write_run_archive(sink, run, {"run": {"name": "run-big"}})
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert sink.size > 10_000
    assert peak < 2 * 1024 * 1024


def test_a_404_is_plain_with_nosniff_and_never_repeats_the_path_and_the_version_is_in_the_status(tmp_path):
    with served(tmp_path) as b:
        serve_for(b, 1.0)

        def get(path):
            conn = http.client.HTTPConnection("127.0.0.1", b.web.port, timeout=30)
            try:
                conn.request("GET", path)
                r = conn.getresponse()
                return r.status, dict(r.getheaders()), r.read()
            finally:
                conn.close()

        got = while_serving(b, lambda: [get("/<script>alert(1)</script>"), get("/static/<b>x</b>.js"), get("/api/nothing")])
        status, snap = while_serving(b, lambda: request(b, "GET", "/api/status"))
        page = while_serving(b, lambda: request(b, "GET", "/"))[1]["text"]
    for status_code, headers, body in got:
        assert status_code == 404 and body == b"not found"
        assert headers["Content-Type"].startswith("text/plain") and headers["X-Content-Type-Options"] == "nosniff"
    assert status == 200 and snap["version"] == package_version()
    assert snap["auto_align"] is False, "the fast test config has automatic alignment off"
    assert 'id="version"' in page
