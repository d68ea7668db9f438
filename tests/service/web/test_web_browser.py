"""The status page in a real headless browser (Debian's chromium driven by selenium through Debian's
chromium-driver): it loads with no console error, follows a running simulated alignment, starts and
cancels it, and shows a refused start's reason. Skipped, saying why, where /usr/bin/chromium or
/usr/bin/chromedriver is absent (`apt-get install -y chromium chromium-driver`).

The service runs in virtual time on the test's thread, slowed to about 25x real time by a poller that
sleeps, so the page has a run to watch. NF_SCREENSHOTS_DIR=docs/figures also saves the screenshots there
(docs/service.md shows them)."""

import os
import shutil
import time
from pathlib import Path

import pytest
from web_support import TOKEN, LoopbackApp, serve_for, web_bundle, while_serving

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")

pytestmark = pytest.mark.skipif(not (CHROMIUM.exists() and CHROMEDRIVER.exists()),
                                reason="needs Debian's chromium and chromium-driver (/usr/bin/chromium, /usr/bin/chromedriver)")


def _driver(profile: Path):
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}", "--window-size=1180,1330",
                 "--disable-dev-shm-usage"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=options, service=Service(executable_path=str(CHROMEDRIVER)))


def _wait(driver, check, what: str, timeout_s: float = 120.0):
    """Poll the page (wall time) until check() gives a true value; that value."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = check()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"the page never showed {what}; it shows: {driver.find_element('tag name', 'main').text[:1500]}")


def _text(driver, element_id: str) -> str:
    return driver.find_element("id", element_id).text


def _save(driver, tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    driver.save_screenshot(str(path))
    target = os.environ.get("NF_SCREENSHOTS_DIR")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(target) / name)
    return path


def _at_width(driver, width: int, tmp_path: Path, shot: str) -> dict:
    """The page in a viewport `width` CSS px wide (a phone at 390, as Chromium's device emulation draws it):
    how wide it is, what sticks out past the right edge, the first run's "why it ended"; a screenshot."""
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {"width": width, "height": 2400 if width < 600 else 1400,
                                                                  "deviceScaleFactor": 1, "mobile": width < 600})
    time.sleep(0.6)  # two snapshots: the plots drawn at the new width
    seen = driver.execute_script("""
        const w = window.innerWidth;
        const over = [...document.querySelectorAll("body *")].filter((e) => e.getBoundingClientRect().right > w + 0.5)
          .map((e) => `${e.tagName}#${e.id}.${e.className}`);
        const why = document.querySelector("#runs tbody tr td:nth-child(7)");
        return { width: w, scroll_width: document.documentElement.scrollWidth, overflowing: over,
                 why: why ? why.textContent : "", why_right: why ? why.getBoundingClientRect().right : 0,
                 legend: document.querySelector(".legend").textContent.replace(/\\s+/g, " ").trim() };""")
    _save(driver, tmp_path, shot)
    driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    return seen


@pytest.mark.slow  # 35 s alone, about 60 s on the shared machine: a run of 3 laps watched in real time
def test_the_page_follows_starts_cancels_and_shows_a_refusal_in_a_real_browser(tmp_path):
    b = web_bundle(tmp_path, procedure={"laps": 12, "target_sigma_deg": 1.5})
    b.service.pollers = tuple(b.service.pollers) + (lambda now: time.sleep(0.004),)
    driver = _driver(tmp_path / "chromium-profile")
    try:
        serve_for(b, 3.0)
        url = f"http://127.0.0.1:{b.web.port}/"

        def operator():
            driver.get(url)
            _wait(driver, lambda: _text(driver, "live") == "live", "the live event stream")
            _wait(driver, lambda: _text(driver, "state") == "IDLE", "the idle state")
            driver.find_element("id", "token").send_keys(TOKEN)
            laps = driver.find_element("id", "laps")
            laps.clear()
            laps.send_keys("12")
            driver.find_element("id", "start").click()
            _wait(driver, lambda: "start: taken" in _text(driver, "reply"), "the start taken")
            _wait(driver, lambda: _text(driver, "state") == "ACQUIRING", "a running alignment")
            first = _text(driver, "progress-detail")
            _wait(driver, lambda: _text(driver, "progress-detail") != first, "the progress updating")
            _wait(driver, lambda: "lap 3 of" in _text(driver, "progress-detail"), "three laps done", timeout_s=300.0)
            running = {"heading": _text(driver, "heading"), "eta": _text(driver, "eta"), "quality": _text(driver, "quality"),
                       "runs": _text(driver, "runs"), "shot": _save(driver, tmp_path, "status-page-running.png")}
            driver.find_element("id", "start").click()
            running["second start"] = _wait(driver, lambda: "refused" in _text(driver, "reply") and _text(driver, "reply"), "the refusal")
            driver.find_element("id", "cancel").click()
            _wait(driver, lambda: "cancel: taken" in _text(driver, "reply"), "the cancel taken")
            _wait(driver, lambda: _text(driver, "state") == "FAILED", "the run cancelled")
            b.autopilot.armed = True
            _wait(driver, lambda: _text(driver, "armed") == "yes", "the vehicle armed")
            driver.find_element("id", "start").click()
            refused = _wait(driver, lambda: "start refused" in _text(driver, "reply") and _text(driver, "reply"), "the refusal")
            hint = _text(driver, "start-hint")
            _save(driver, tmp_path, "status-page-refused.png")
            phone = _at_width(driver, 390, tmp_path, "status-page-phone.png")
            laptop = _at_width(driver, 1280, tmp_path, "status-page-laptop.png")
            logs = driver.get_log("browser")
            return running, refused, hint, logs, phone, laptop

        running, refused, hint, logs, phone, laptop = while_serving(b, operator, max_s=1e6)
    finally:
        driver.quit()
        b.close()
    # Chromium logs every non-2xx answer as a network error: the refused start's 409 is the one expected
    problems = [e for e in logs if e["level"] in ("SEVERE", "WARNING")]
    assert [e for e in problems if not (e["source"] == "network" and "api/start" in e["message"] and "409" in e["message"])] == [], \
        "no console error or warning"
    assert len(problems) <= 2, "the two refused starts' 409s"
    assert "±" in running["heading"] and "deg" in running["heading"]
    assert running["eta"].startswith("time to 1.5 deg: about")
    assert running["quality"] in ("OK", "DEGRADED", "REJECTED")
    assert running["runs"].split("\n")[1].split()[:2][1] == "running"
    assert "run-" in running["runs"]
    assert running["shot"].stat().st_size > 10_000
    assert running["second start"] == "start refused: a run is in progress", "the reason said once"
    assert refused == "start refused: vehicle armed: turntable must not move"
    for seen in (phone, laptop):
        assert seen["scroll_width"] <= seen["width"], f"no horizontal scroll at {seen['width']} px"
        assert seen["overflowing"] == [], f"nothing reaches past the right edge at {seen['width']} px"
        assert "aborted: cancelled" in seen["why"] and seen["why_right"] <= seen["width"]
    assert phone["legend"] == "● gyro x ● gyro y filled: mean of the completed laps, open: this lap"
    assert hint == "A start now would be refused: vehicle armed: turntable must not move"
    outcome = b.service.outcomes[-1]
    assert not outcome.ok and "cancelled" in outcome.reason


class _PrefixProxy(LoopbackApp):
    """What BlueOS's nginx does for an extension (core/services/helper/main.py setup_nginx_route): serve it
    at /extensionv2/northfinder/, passing the rest of the path, the Host header and the streamed answer on."""

    PREFIX = "/extensionv2/northfinder/"

    def __init__(self, upstream_port: int):
        from aiohttp import ClientSession, web

        async def forward(request):
            if not request.path.startswith(self.PREFIX):
                raise web.HTTPNotFound()
            url = f"http://127.0.0.1:{upstream_port}/{request.path_qs[len(self.PREFIX):]}"
            headers = {k: v for k, v in request.headers.items() if k.lower() not in ("content-length", "transfer-encoding", "connection")}
            async with ClientSession(auto_decompress=False) as session:
                async with session.request(request.method, url, headers=headers, data=await request.read()) as up:
                    resp = web.StreamResponse(status=up.status, headers={k: v for k, v in up.headers.items()
                                                                         if k.lower() not in ("content-length", "transfer-encoding", "connection")})
                    await resp.prepare(request)
                    try:
                        async for chunk in up.content.iter_any():
                            await resp.write(chunk)
                    except ConnectionResetError:
                        pass  # the browser left (the event stream when the page closes)
                    return resp

        super().__init__(forward)


def test_the_page_works_behind_blueos_proxy_path(tmp_path):
    """Loaded at /extensionv2/northfinder/ through a proxy like BlueOS's: the assets load, the event stream
    is live, and a start goes through (and is refused for the service's reason: the vehicle is armed)."""
    b = web_bundle(tmp_path)
    proxy = _PrefixProxy(b.web.port)
    driver = _driver(tmp_path / "chromium-profile")
    try:
        b.autopilot.armed = True
        serve_for(b, 3.0)

        def operator():
            driver.get(f"http://127.0.0.1:{proxy.port}{_PrefixProxy.PREFIX}")
            _wait(driver, lambda: _text(driver, "live") == "live", "the live event stream through the proxy")
            _wait(driver, lambda: _text(driver, "armed") == "yes", "the armed vehicle")
            driver.find_element("id", "token").send_keys(TOKEN)
            driver.find_element("id", "start").click()
            reply = _wait(driver, lambda: "refused" in _text(driver, "reply") and _text(driver, "reply"), "the start's answer")
            styled = driver.execute_script("return getComputedStyle(document.body).backgroundColor")
            return reply, styled, driver.get_log("browser")

        reply, styled, logs = while_serving(b, operator, max_s=1e6)
    finally:
        driver.quit()
        proxy.close()
        b.close()
    assert reply == "start refused: vehicle armed: turntable must not move"
    assert styled == "rgb(15, 23, 32)", "the style sheet loaded from the relative path"
    problems = [e for e in logs if e["level"] in ("SEVERE", "WARNING")]
    assert [e for e in problems if not (e["source"] == "network" and "api/start" in e["message"] and "409" in e["message"])] == []


def _stale_marks(driver) -> dict:
    return driver.execute_script("""
        const cards = [...document.querySelectorAll(".card.live")];
        return { stale: document.body.classList.contains("stale"), cards: cards.length,
                 marked: cards.filter((c) => getComputedStyle(c.querySelector("h2"), "::after").content.includes("stale")).length,
                 banner: document.getElementById("banner").classList.contains("hidden") ? "" : document.getElementById("banner").textContent };""")


def _slowed(b):
    """Real time for the page: the idle service's loop sleeps a little each poll (it would spin otherwise)."""
    b.service.pollers = tuple(b.service.pollers) + (lambda now: time.sleep(0.01),)
    return b


def test_the_page_says_not_answering_within_5_s_when_the_service_stops_and_goes_live_again(tmp_path):
    """The status page's server stopped (the service killed): within 5 s the page marks every live figure
    stale and says the service is not answering, with the wall-clock time of the last update; started again
    on the same port, the page reconnects by itself and is live."""
    from dataclasses import replace

    from companion.service.web.server import StatusServer

    b = _slowed(web_bundle(tmp_path))
    driver = _driver(tmp_path / "chromium-profile")
    try:
        serve_for(b, 2.0)
        url = f"http://127.0.0.1:{b.web.port}/"

        def operator():
            driver.get(url)
            _wait(driver, lambda: _text(driver, "live") == "live", "the live event stream")
            _wait(driver, lambda: _text(driver, "state") == "IDLE", "the idle state")
            live = _stale_marks(driver)
            live["hint"], live["version"] = _text(driver, "state-hint"), _text(driver, "version")
            old = b.web
            old.stop()
            t0 = time.monotonic()
            _wait(driver, lambda: _stale_marks(driver)["stale"] and "not answering" in _stale_marks(driver)["banner"], "not answering",
                  timeout_s=10.0)
            took_s = time.monotonic() - t0
            down = _stale_marks(driver)
            down["updated"] = _text(driver, "updated")
            down["pill"] = _text(driver, "live")
            _save(driver, tmp_path, "status-page-not-answering.png")
            b.web = StatusServer(replace(old.settings, port=old.port), old.board, old.inbox, recordings_dir=old.recordings_dir)
            b.web.start()
            t1 = time.monotonic()
            _wait(driver, lambda: _text(driver, "live") == "live" and not _stale_marks(driver)["stale"], "live again", timeout_s=15.0)
            return live, took_s, down, time.monotonic() - t1, _stale_marks(driver)

        live, took_s, down, back_s, again = while_serving(b, operator, max_s=1e6)
    finally:
        driver.quit()
        b.close()
    from companion.domain.version import package_version

    assert live == {"stale": False, "cards": 8, "marked": 0, "banner": "", "hint": "waiting for a start command (automatic alignment is off)",
                    "version": f"v{package_version()}"}
    assert took_s < 5.0
    assert down["cards"] == down["marked"] == 8, "every live figure marked stale"
    hhmmss = down["updated"].removeprefix("last update ")
    assert len(hhmmss) == 8 and hhmmss.count(":") == 2
    assert f"service not answering; the autopilot's yaw may be unaided since {hhmmss}" in down["banner"]
    assert "reconnecting" in down["banner"] and down["pill"].startswith("reconnecting")
    assert back_s < 10.0
    assert again == {"stale": False, "cards": 8, "marked": 0, "banner": ""}


def test_a_busy_server_503_recovers_once_a_slot_frees_and_a_token_holder_gets_a_stream(tmp_path):
    """Every anonymous event-stream slot taken: the page says HTTP 503 and retries by itself; a slot freed, it
    is live. A second page, slots full again, gets a reserved stream once the control token is typed in."""
    from web_support import EventStream

    b = _slowed(web_bundle(tmp_path))
    b.web.max_anonymous = b.web.max_per_address = 2
    driver = _driver(tmp_path / "chromium-profile")
    try:
        serve_for(b, 2.0)
        url = f"http://127.0.0.1:{b.web.port}/"

        def operator():
            others = [EventStream(b), EventStream(b)]
            try:
                for o in others:
                    o.next()
                driver.get(url)
                busy = _wait(driver, lambda: "HTTP 503" in _stale_marks(driver)["banner"] and _stale_marks(driver)["banner"], "the 503")
                token_field = driver.find_element("id", "token").is_displayed()
                read_only_said = driver.find_element("id", "control-off").is_displayed()
                _save(driver, tmp_path, "status-page-busy.png")
                others.pop().close()
                t0 = time.monotonic()
                _wait(driver, lambda: _text(driver, "live") == "live" and _text(driver, "state") == "IDLE", "live once a slot freed",
                      timeout_s=15.0)
                recovered_s = time.monotonic() - t0
                first = driver.current_window_handle
                driver.switch_to.new_window("tab")
                driver.get(url)
                _wait(driver, lambda: "HTTP 503" in _stale_marks(driver)["banner"], "the 503 in the second page")
                driver.find_element("id", "token").send_keys(TOKEN + "\t")
                _wait(driver, lambda: _text(driver, "live") == "live" and not _stale_marks(driver)["stale"], "the token holder's stream",
                      timeout_s=15.0)
                second = _stale_marks(driver)
                driver.switch_to.window(first)
                first_still = _text(driver, "live")
                return busy, token_field, read_only_said, recovered_s, second, first_still
            finally:
                for o in others:
                    o.close()

        busy, token_field, read_only_said, recovered_s, second, first_still = while_serving(b, operator, max_s=1e6)
    finally:
        driver.quit()
        b.close()
    assert "the page gets no updates (HTTP 503: all 2 event-stream slots are taken; the control token gets a reserved one)" in busy
    assert "No update received yet." in busy
    assert token_field, "the token field is offered (a reserved stream)"
    assert not read_only_said, "no read-only notice before the service has said it has no token"
    assert recovered_s < 10.0
    assert second["banner"] == "" and not second["stale"]
    assert first_still == "live", "the anonymous page kept its stream"
