"""The live status page: an aiohttp server on its own thread and event loop beside the service's loop.

Routes (every URL the page uses is relative, so it works at / and behind BlueOS's proxy at
/extensionv2/northfinder/):

    GET  /                  the page (static/index.html; its <title> is what BlueOS's scanner reads)
    GET  /static/...        its script, style sheet and icon, all served from here (no CDN: a vehicle at sea
                            has no internet)
    GET  /api/status        a snapshot of the service now (status_snapshot.py) as JSON
    GET  /api/events        the snapshots as server-sent events (`data: {json}`), one per change, at most
                            every SSE_MIN_INTERVAL_S; a comment line every KEEPALIVE_S keeps proxies open and
                            tells the page the server is there while the service is busy. Slots: at most
                            MAX_EVENT_CLIENTS anonymous streams, MAX_STREAMS_PER_ADDRESS of them per client
                            address (503 beyond); a stream presenting the control token (Authorization: Bearer)
                            is never refused: it takes one of MAX_CONTROL_STREAMS reserved slots, closing the
                            oldest token stream when they are all taken, so nobody can lock the operator out
    GET  /api/runs/NAME/archive  a finished run (journal state done, failed or abandoned, one of the listed
                            runs) as NAME.tar.gz: its recording directory and summary.json (the page's row
                            of the run and the version), streamed; needs the control token like a POST
    POST /api/start         {"laps", "target_sigma_deg", "method", "time_limit_s"}: MAV_CMD_NORTH_FINDER_START's
                            param1..4 (0 or absent: the configured value; method also "kalman" / "paper")
    POST /api/cancel        {}
    GET  /register_service  the metadata BlueOS's helper reads (blueos.py)

Safety (docs/service.md "The status page"): the GETs are read-only. A POST needs control enabled
(`service.web.control_token`), the token in `Authorization: Bearer TOKEN`, `Content-Type: application/json`,
and must not be cross-site: `Sec-Fetch-Site` (sent by every current browser) same-origin or none, and an
`Origin`, when present, equal to the page's own (the Host header) or one of `service.web.allowed_origins`.
BlueOS's nginx (core/services/helper/main.py `Helper.setup_nginx_route`) passes `Host $host`, which drops
the port, plus X-Real-IP, X-Forwarded-For and X-Forwarded-Proto (no X-Forwarded-Host or -Port); so when the
Host header has no port and the browser itself attests `Sec-Fetch-Site: same-origin` (a header no page can
set), an Origin with the same scheme and host name on any port is the page's own. Never without that
attestation, never with a different host name. The service then checks the request exactly as it checks the MAVLink
command (command_handler.py); its refusal comes back with the reason.
"""

import asyncio
import hmac
import io
import ipaddress
import json
import logging
import math
import tarfile
import threading
from importlib import resources
from pathlib import Path
from typing import Callable
from urllib.parse import urlsplit

from aiohttp import web

from companion.domain.enums import Method
from companion.domain.exceptions import ConfigError
from companion.domain.version import package_version
from companion.mavlink.commands import METHOD_CODE
from companion.service.status_view import StatusView
from companion.service.web.blueos import register_service
from companion.service.web.bridge import CommandInbox, SnapshotBoard, WebBridge
from companion.service.web.settings import WebSettings

SSE_MIN_INTERVAL_S = 0.25
KEEPALIVE_S = 2.0
MAX_EVENT_CLIENTS = 8
"""anonymous event streams at once (each holds a connection and a task)"""
MAX_STREAMS_PER_ADDRESS = 4
"""anonymous event streams from one client address (X-Real-IP when the peer is this computer's proxy)"""
MAX_CONTROL_STREAMS = 4
"""reserved streams for clients with the control token; a fifth closes the oldest of them"""
FINISHED_STATES = ("done", "failed", "abandoned")
ARCHIVE_BLOCK = 64 * 1024
SUMMARY_FORMAT = "north-finder-run-summary"
STATUS_WAIT_S = 2.0
START_FIELDS = ("laps", "target_sigma_deg", "method", "time_limit_s")
STATIC_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".svg": "image/svg+xml"}
log = logging.getLogger(__name__)


def _static(name: str) -> bytes:
    return resources.files("companion.service.web").joinpath("static", name).read_bytes()


class _Stream:
    """One open event stream: its client address, whether it holds a reserved (token) slot, and the event
    that closes it early (its slot was given to a newer token holder)."""

    def __init__(self, address: str, control: bool):
        self.address, self.control = address, control
        self.closed = asyncio.Event()


class _LoopWriter:
    """A file for tarfile on a worker thread: each write is handed to the server's loop and waited for, so
    the archive goes out as it is made (one compressed block in memory at a time) and a slow client slows
    the packing instead of filling memory."""

    def __init__(self, loop: asyncio.AbstractEventLoop, resp: web.StreamResponse):
        self.loop, self.resp = loop, resp

    def write(self, data) -> int:
        asyncio.run_coroutine_threadsafe(self.resp.write(bytes(data)), self.loop).result(timeout=60.0)
        return len(data)


def write_run_archive(fileobj, directory: Path, summary: dict) -> None:
    """directory (its regular files and folders, no links) as `NAME/...` and summary.json beside it, as a
    gzip'd tar streamed to fileobj.write (mode w|gz: nothing is seeked, nothing held but one block)."""
    def regular(info: tarfile.TarInfo) -> tarfile.TarInfo | None:
        return info if info.isfile() or info.isdir() else None

    with tarfile.open(fileobj=fileobj, mode="w|gz", bufsize=ARCHIVE_BLOCK) as tar:
        tar.add(directory, arcname=directory.name, filter=regular)
        data = json.dumps(summary, indent=1, allow_nan=False).encode()
        info = tarfile.TarInfo("summary.json")
        info.size, info.mode = len(data), 0o644
        tar.addfile(info, io.BytesIO(data))


class StatusServer:
    """start() binds and serves on a daemon thread (raises ConfigError naming service.web.port or .bind when
    it cannot bind); stop() closes it. port: the one bound (the configured one, or the system's pick for 0).
    recordings_dir: where the runs listed in the snapshot are (their archives); None: no downloads."""

    def __init__(self, settings: WebSettings, board: SnapshotBoard, inbox: CommandInbox, source: str = "config",
                 recordings_dir: Path | None = None):
        self.settings, self.board, self.inbox, self.source = settings, board, inbox, source
        self.recordings_dir = recordings_dir
        self.port: int | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._runner: web.AppRunner | None = None
        self._changed: asyncio.Event | None = None
        self._streams: list[_Stream] = []
        self.max_anonymous, self.max_per_address, self.max_control = MAX_EVENT_CLIENTS, MAX_STREAMS_PER_ADDRESS, MAX_CONTROL_STREAMS
        self._stopping: asyncio.Event | None = None
        self._assets = {name: _static(name) for name in ("index.html", "app.js", "style.css", "icon.svg")}

    # ---- lifecycle -----------------------------------------------------------------------------
    def start(self) -> None:
        ready = threading.Event()
        failure: list[BaseException] = []

        def main() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            asyncio.set_event_loop(loop)
            try:
                loop.run_until_complete(self._serve(ready))
            except OSError as exc:
                failure.append(exc)
                ready.set()
            finally:
                loop.close()

        self._thread = threading.Thread(target=main, name="north-finder-web", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            self._thread.join()
            exc = failure[0]
            s = self.settings
            raise ConfigError(f"{self.source}: service.web.port: cannot serve the status page on {s.bind}:{s.port}: "
                              f"{getattr(exc, 'strerror', None) or exc} (service.web.bind / .port)")
        log.info("status page on http://%s:%d/ (%s)", self.settings.bind, self.port,
                 "control with the token" if self.settings.control_token else "read-only")

    def stop(self) -> None:
        if self._loop is None or self._thread is None:
            return
        if self._stopping is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(timeout=10.0)

    async def _serve(self, ready: threading.Event) -> None:
        self._changed = asyncio.Event()
        self._stopping = asyncio.Event()
        loop = asyncio.get_running_loop()

        def tell() -> None:
            """On the service's thread: hand the news to this loop; once the loop has closed, nobody listens."""
            try:
                loop.call_soon_threadsafe(self._wake)
            except RuntimeError:
                pass

        self.board.listen(tell)
        self._runner = web.AppRunner(self.app(), access_log=None, handle_signals=False, shutdown_timeout=1.0)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.settings.bind, self.settings.port, reuse_address=True)
        try:
            await site.start()
        except OSError:
            await self._runner.cleanup()
            raise
        self.port = self._runner.addresses[0][1]
        ready.set()
        await self._stopping.wait()
        self._wake()
        await self._runner.cleanup()

    def _wake(self) -> None:
        """On the server's loop: a new snapshot is on the board; every waiting event stream sends it."""
        if self._changed is not None:
            changed, self._changed = self._changed, asyncio.Event()
            changed.set()

    # ---- the application -----------------------------------------------------------------------
    def app(self) -> web.Application:
        app = web.Application(client_max_size=4096, middlewares=[self._plain_errors])
        app.on_response_prepare.append(self._every_answer)
        app.add_routes([
            web.get("/", self._index),
            web.get("/static/{name}", self._asset),
            web.get("/api/status", self._status),
            web.get("/api/events", self._events),
            web.post("/api/start", self._start),
            web.post("/api/cancel", self._cancel),
            web.get("/api/runs/{name}/archive", self._archive),
            web.get("/register_service", self._register),
        ])
        return app

    @web.middleware
    async def _plain_errors(self, request: web.Request, handler):
        """An unknown URL or method: a short plain-text answer that never repeats what was asked (nothing of
        the request is reflected into a page)."""
        try:
            return await handler(request)
        except web.HTTPNotFound:
            return web.Response(status=404, text="not found", headers=self._headers())
        except web.HTTPMethodNotAllowed as exc:
            return web.Response(status=405, text="method not allowed", headers={**self._headers(), "Allow": ",".join(sorted(exc.allowed_methods))})

    async def _every_answer(self, request: web.Request, response: web.StreamResponse) -> None:
        response.headers.setdefault("X-Content-Type-Options", "nosniff")

    def _headers(self) -> dict:
        return {"Cache-Control": "no-store", "X-Content-Type-Options": "nosniff", "X-Frame-Options": "SAMEORIGIN",
                "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; frame-ancestors 'self'"}

    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=self._assets["index.html"], content_type="text/html", charset="utf-8", headers=self._headers())

    async def _asset(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in self._assets or name == "index.html":
            raise web.HTTPNotFound()
        kind = STATIC_TYPES[name[name.rindex("."):]]
        return web.Response(body=self._assets[name], content_type=kind, charset="utf-8" if kind.startswith("text") else None,
                            headers=self._headers())

    def _snapshot(self) -> dict:
        version, snap = self.board.latest()
        snap = dict(snap) if snap is not None else {"seq": 0, "state": "starting"}
        snap["control"] = {"enabled": self.settings.control_token is not None}
        snap["version"] = package_version()
        return snap

    async def _status(self, request: web.Request) -> web.Response:
        """A snapshot of the service now (asked of its loop); the latest one when the service is busy (an
        estimate in progress) for more than STATUS_WAIT_S, said by "fresh": false."""
        future = self.inbox.submit("snapshot", (), "status", timeout_s=STATUS_WAIT_S)
        try:
            await asyncio.wait_for(asyncio.wrap_future(future), timeout=STATUS_WAIT_S)
            fresh = True
        except asyncio.TimeoutError:
            fresh = False
        return web.json_response({**self._snapshot(), "fresh": fresh}, headers=self._headers())

    async def _register(self, request: web.Request) -> web.Response:
        return web.json_response(register_service())

    def _address(self, request: web.Request) -> str:
        """The client's address: the peer's, or X-Real-IP when the peer is this computer (BlueOS's nginx sets
        it to the browser's address; from elsewhere the header is anyone's word and is ignored)."""
        peer = request.remote or "?"
        real = request.headers.get("X-Real-IP", "").strip()
        try:
            if real and ipaddress.ip_address(peer).is_loopback:
                return str(ipaddress.ip_address(real))
        except ValueError:
            pass
        return peer

    def _token_given(self, request: web.Request) -> str:
        auth = request.headers.get("Authorization", "")
        return auth[7:] if auth.startswith("Bearer ") else ""

    def _token_ok(self, given: str) -> bool:
        token = self.settings.control_token
        return bool(given) and token is not None and hmac.compare_digest(given.encode(), token.encode())

    def _admit(self, request: web.Request) -> _Stream:
        """A slot for this event stream, or the HTTP error that says why not (module docstring: slots)."""
        given = self._token_given(request)
        address = self._address(request)
        if given:
            if not self._token_ok(given):
                raise web.HTTPUnauthorized(text="wrong control token" if self.settings.control_token else
                                           "control is disabled: the status page is read-only (service.web.control_token)")
            held = [c for c in self._streams if c.control]
            for old in held[:max(0, len(held) - self.max_control + 1)]:
                old.closed.set()
                self._streams.remove(old)
            stream = _Stream(address, True)
        else:
            anonymous = [c for c in self._streams if not c.control]
            if len(anonymous) >= self.max_anonymous:
                raise web.HTTPServiceUnavailable(text=f"all {self.max_anonymous} event-stream slots are taken; "
                                                      "the control token gets a reserved one", headers={"Retry-After": "2"})
            if sum(c.address == address for c in anonymous) >= self.max_per_address:
                raise web.HTTPServiceUnavailable(text=f"at most {self.max_per_address} event streams per client address",
                                                 headers={"Retry-After": "2"})
            stream = _Stream(address, False)
        self._streams.append(stream)
        return stream

    async def _events(self, request: web.Request) -> web.StreamResponse:
        try:
            stream = self._admit(request)
        except web.HTTPException as exc:
            return web.Response(status=exc.status, text=exc.text, headers={**self._headers(), **{k: v for k, v in exc.headers.items()
                                                                                                 if k == "Retry-After"}})
        try:
            resp = web.StreamResponse(headers={**self._headers(), "Content-Type": "text/event-stream", "X-Accel-Buffering": "no"})
            resp.force_close()  # a stream that ends (its slot given to a newer token holder) closes its connection
            await resp.prepare(request)
            sent = -1
            assert self._stopping is not None and self._changed is not None  # set when the loop started
            while not self._stopping.is_set() and not stream.closed.is_set():
                version, _ = self.board.latest()
                if version != sent:
                    sent = version
                    await resp.write(f"data: {json.dumps(self._snapshot(), allow_nan=False)}\n\n".encode())
                    await asyncio.sleep(SSE_MIN_INTERVAL_S)
                    continue
                changed = asyncio.ensure_future(self._changed.wait())
                closed = asyncio.ensure_future(stream.closed.wait())
                try:
                    done, _ = await asyncio.wait((changed, closed), timeout=KEEPALIVE_S, return_when=asyncio.FIRST_COMPLETED)
                finally:
                    changed.cancel()
                    closed.cancel()
                if not done:
                    await resp.write(b": keepalive\n\n")
            return resp
        except (ConnectionResetError, asyncio.CancelledError):
            return resp
        finally:
            if stream in self._streams:
                self._streams.remove(stream)

    # ---- run download --------------------------------------------------------------------------
    async def _archive(self, request: web.Request) -> web.StreamResponse:
        """A finished run as NAME.tar.gz (write_run_archive), packed on a worker thread as it is sent."""
        if self.settings.control_token is None:
            return self._refuse(403, "control is disabled: the status page is read-only (service.web.control_token)")
        given = self._token_given(request)
        if not self._token_ok(given):
            return self._refuse(401, "wrong control token" if given else "a control token is needed (Authorization: Bearer TOKEN)")
        name = request.match_info["name"]
        _, snap = self.board.latest()
        rows = [r for r in (snap or {}).get("runs", []) if r.get("name") == name and r.get("state") in FINISHED_STATES]
        directory = None if self.recordings_dir is None or not rows else Path(self.recordings_dir) / rows[0]["name"]
        if directory is None or directory.is_symlink() or not directory.is_dir():
            return web.Response(status=404, text="no finished run of that name among the listed runs", headers=self._headers())
        summary = {"format": SUMMARY_FORMAT, "version": package_version(), "run": rows[0]}
        resp = web.StreamResponse(headers={**self._headers(), "Content-Type": "application/gzip",
                                           "Content-Disposition": f'attachment; filename="{directory.name}.tar.gz"'})
        await resp.prepare(request)
        loop = asyncio.get_running_loop()
        try:
            await loop.run_in_executor(None, write_run_archive, _LoopWriter(loop, resp), directory, summary)
        except (ConnectionResetError, OSError) as exc:
            log.warning("the archive of %s was not sent whole: %s", directory.name, exc)
            return resp
        await resp.write_eof()
        return resp

    # ---- control -------------------------------------------------------------------------------
    def _refuse(self, status: int, reason: str, result: str = "refused") -> web.Response:
        return web.json_response({"taken": False, "result": result, "reason": reason}, status=status, headers=self._headers())

    def _control_refusal(self, request: web.Request) -> web.Response | None:
        """Why this POST may not control the service (None when it may)."""
        site = request.headers.get("Sec-Fetch-Site")
        if site is not None and site not in ("same-origin", "none"):
            return self._refuse(403, f"cross-site request refused (Sec-Fetch-Site: {site})")
        origin = request.headers.get("Origin")
        if origin is not None and not self._same_origin(origin, request):
            return self._refuse(403, f"cross-site request refused (Origin {origin} is not this page's)")
        if self.settings.control_token is None:
            return self._refuse(403, "control is disabled: the status page is read-only (service.web.control_token)")
        given = self._token_given(request)
        if not self._token_ok(given):
            return self._refuse(401, "a control token is needed (Authorization: Bearer TOKEN)" if not given else "wrong control token")
        if request.content_type != "application/json":
            return self._refuse(415, "the body must be JSON (Content-Type: application/json)")
        return None

    def _same_origin(self, origin: str, request: web.Request) -> bool:
        if origin.rstrip("/") in self.settings.allowed_origins:
            return True
        o = urlsplit(origin)
        host = request.headers.get("Host", "")
        scheme = request.headers.get("X-Forwarded-Proto", request.scheme)
        h = urlsplit(f"{scheme}://{host}")
        default = {"http": 80, "https": 443}
        try:
            if (o.scheme, o.hostname, o.port or default.get(o.scheme)) == (h.scheme, h.hostname, h.port or default.get(h.scheme)):
                return True
            # a proxy passing `Host $host` (BlueOS's nginx) dropped the port: the browser's own word decides
            return (h.port is None and request.headers.get("Sec-Fetch-Site") == "same-origin"
                    and o.hostname is not None and (o.scheme, o.hostname) == (h.scheme, h.hostname))
        except ValueError:
            return False

    async def _body(self, request: web.Request) -> dict:
        try:
            body = await request.json()
        except (ValueError, UnicodeDecodeError):
            raise web.HTTPBadRequest(text="the body is not JSON") from None  # the client's body, not our fault: no traceback for the log
        if not isinstance(body, dict):
            raise web.HTTPBadRequest(text="the body must be a JSON object")
        return body

    async def _start(self, request: web.Request) -> web.Response:
        refusal = self._control_refusal(request)
        if refusal is not None:
            return refusal
        body = await self._body(request)
        unknown = sorted(set(body) - set(START_FIELDS))
        if unknown:
            return self._refuse(400, f"unknown field(s) {', '.join(unknown)}; a start takes {', '.join(START_FIELDS)}")
        params = []
        for name in START_FIELDS:
            value = body.get(name, 0)
            if name == "method" and isinstance(value, str):
                if value not in (*METHOD_CODE, "configured"):
                    return self._refuse(400, f"method must be configured, {', '.join(METHOD_CODE)} or its code, got {value!r}")
                value = 0 if value == "configured" else METHOD_CODE[Method(value)]
            if value is None:
                value = 0
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                return self._refuse(400, f"{name} must be a finite number (0: the configured value), got {value!r}")
            params.append(float(value))
        peer = request.remote or "?"
        return await self._ask("start", tuple(params) + (0.0, 0.0, 0.0), f"status page ({peer})")

    async def _cancel(self, request: web.Request) -> web.Response:
        refusal = self._control_refusal(request)
        if refusal is not None:
            return refusal
        await self._body(request)
        return await self._ask("cancel", (), f"status page ({request.remote or '?'})")

    async def _ask(self, kind: str, params: tuple[float, ...], source: str) -> web.Response:
        future = self.inbox.submit(kind, params, source)
        try:
            reply = await asyncio.wait_for(asyncio.wrap_future(future), timeout=10.0)
        except asyncio.TimeoutError:
            return self._refuse(504, "the service did not answer", "timeout")
        if reply.taken:
            return web.json_response({"taken": True, "result": reply.result, "reason": ""}, status=202 if kind == "start" else 200,
                                     headers=self._headers())
        return self._refuse(504 if reply.result == "expired" else 409, reply.reason, reply.result)


def attach_status_page(view: StatusView, command: Callable[[str, tuple[float, ...], str], tuple[int, str]],
                       add_poller: Callable[[Callable[[float], None]], None], now_s: float, settings: WebSettings,
                       source: str = "config") -> StatusServer:
    """Serve the service's status page: its bridge reads `view` (status_view.py), hands starts and cancels to
    `command` (the loop decides and carries them out) and becomes one of the loop's pollers (`add_poller`:
    the snapshots are built and the commands answered on the service's thread); the server runs on its own
    thread. now_s: the service's clock now (the first snapshot's time)."""
    board, inbox = SnapshotBoard(), CommandInbox()
    bridge = WebBridge(view, command, board, inbox)
    add_poller(bridge.poll)
    bridge.poll(now_s)
    server = StatusServer(settings, board, inbox, source, recordings_dir=Path(view.recordings_dir))
    server.start()
    return server
