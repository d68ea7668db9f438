"""A fast simulated service with its status page on a free loopback port, and plain HTTP to it.

The service runs in virtual time on the test's thread (`while_serving`); the HTTP client runs on a worker
thread, as a browser would beside it, so a request is answered by the service's own loop."""

import http.client
import json
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

from svc_support import service_config

from companion.app.runner import build_service

TOKEN = "test-token-0123456789"


def web_bundle(tmp_path, token: str | None = TOKEN, web=None, **kw):
    cfg = service_config(tmp_path, service={"web": {"enabled": True, "port": 0, "control_token": token, **(web or {})}}, **kw)
    return build_service(cfg, with_web=True)


@contextmanager
def served(tmp_path, token: str | None = TOKEN, web=None, **kw):
    """web_bundle(...), closed (page, link, rig) when the block ends."""
    b = web_bundle(tmp_path, token, web, **kw)
    try:
        yield b
    finally:
        b.close()


def request(b, method: str, path: str, body=None, headers=None, token: str | None = None) -> tuple[int, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", b.web.port, timeout=30)
    try:
        h = dict(headers or {})
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        if token is not None:
            h["Authorization"] = f"Bearer {token}"
        conn.request(method, path, body=data, headers=h)
        r = conn.getresponse()
        raw = r.read()
        return r.status, json.loads(raw) if r.getheader("Content-Type", "").startswith("application/json") else {"text": raw.decode()}
    finally:
        conn.close()


def while_serving(b, fn, max_s: float = 3600.0):
    """fn() on a worker thread while the service serves, until fn returns (or max_s of service time); its result."""
    with ThreadPoolExecutor(1) as pool:
        future = pool.submit(fn)
        b.service.serve(until=lambda s: future.done(), max_s=max_s)
        return future.result(timeout=60)


def serve_for(b, seconds: float) -> None:
    b.service.serve(max_s=seconds)


class EventStream:
    """The page's server-sent events, read one `data:` line at a time."""

    def __init__(self, b):
        self.conn = http.client.HTTPConnection("127.0.0.1", b.web.port, timeout=60)
        self.conn.request("GET", "/api/events", headers={"Accept": "text/event-stream"})
        self.response = self.conn.getresponse()

    def next(self) -> dict:
        while True:
            line = self.response.fp.readline()
            if not line:
                raise EOFError("the event stream ended")
            if line.startswith(b"data: "):
                return json.loads(line[6:])

    def close(self) -> None:
        """The response holds the socket too (the server says Connection: close, so http.client let go of it)."""
        self.response.close()
        self.conn.close()


class LoopbackApp:
    """An aiohttp handler served on a loopback port from a thread of its own (the tests' small proxies):
    `port` once it listens, `close()` to stop it."""

    def __init__(self, handler):
        import asyncio
        import threading

        from aiohttp import web

        self.port = None
        ready = threading.Event()

        async def main():
            app = web.Application()
            app.router.add_route("*", "/{tail:.*}", handler)
            runner = web.AppRunner(app, handle_signals=False)
            await runner.setup()
            site = web.TCPSite(runner, "127.0.0.1", 0)
            await site.start()
            self.port = runner.addresses[0][1]
            self._stop = asyncio.Event()
            ready.set()
            await self._stop.wait()
            await runner.cleanup()

        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_until_complete, args=(main(),), daemon=True)
        self._thread.start()
        ready.wait(30)

    def close(self) -> None:
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)
