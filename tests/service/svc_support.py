"""A fast simulated service for end-to-end tests: 20 Hz, 3 s dwells, the paper's 17 positions."""

import yaml

from companion.app.config import load_config
from companion.app.runner import build_service
from companion.domain.shipped import shipped_config_dir


def fast_config_file(tmp_path, base="sim.yaml", service=None, autopilot=None, procedure=None, simulation=None, auto_align=False,
                     edit=None, name="svc.yaml"):
    """A shipped config made fast (20 Hz, 3 s dwells, the paper's 17 positions, one lap) with the given
    sections merged in, recordings under tmp_path/runs; auto_align: start when still for 5 s.
    edit(d): a last change to the YAML mapping."""
    d = yaml.safe_load((shipped_config_dir() / base).read_text())
    d["procedure"] = {"method": "kalman", "schedule": "paper", "dwell_s": 3.0, "laps": 1, "settle_s": 0.2, **(procedure or {})}
    d["simulation"].update({"sample_rate_hz": 20.0, **(simulation or {})})
    d["service"]["auto_align"] = {"enabled": True, "stationary_s": 5.0} if auto_align else {**d["service"]["auto_align"], "enabled": False}
    d["service"].update(service or {})
    d["simulated_autopilot"].update(autopilot or {})
    d["recordings_dir"] = str(tmp_path / "runs")
    if edit is not None:
        edit(d)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(d))
    return path


def service_config(tmp_path, **kw):
    return load_config(fast_config_file(tmp_path, **kw))


def bundle(tmp_path, **kw):
    events = []
    b = build_service(service_config(tmp_path, **kw), on_event=events.append)
    b.events = events
    return b


def finished(s):
    """One alignment done and its acceptance check over."""
    return s.alignment_done()


def serve_until(b, cond, max_s=3600.0):
    b.service.serve(until=cond, max_s=max_s)


def after(b, t_s, action):
    """A poller that runs action(now) once at service time t_s."""
    s = b.service
    t0 = s.clock.monotonic_s()
    done = {"x": False}
    original = s.pollers

    def poll(now):
        if not done["x"] and now - t0 >= t_s:
            done["x"] = True
            action(now)

    s.pollers = tuple(original) + (poll,)


class SimulatedCrash(BaseException):
    """The service's process dies (SIGKILL, power cut): nothing in it gets to run, no handler, no finally
    that the service wrote; what it wrote to disk stays, and so do the simulated world and the autopilot."""


def crash_at(b, t_s):
    """Make the simulated clock kill the service at service time t_s (inside a dwell chunk, a stepper chunk's
    steps or a settle: wherever the clock is slept when the time comes)."""
    clock = b.rig.clock
    plain = type(clock).sleep_s

    def sleep_s(duration_s):
        if clock.monotonic_s() + duration_s >= t_s:
            plain(clock, max(0.0, t_s - clock.monotonic_s()))
            del clock.sleep_s
            raise SimulatedCrash(f"killed at t = {t_s:.3f} s")
        plain(clock, duration_s)

    clock.sleep_s = sleep_s


def restart(b, events=None):
    """A new service on the same rig, link, autopilot and recordings directory, as after a crash."""
    from companion.app.runner import params_from_config, start_service

    old = b.service
    old.link.stop_tlog()
    b.service = start_service(old.config, params_from_config(old.config), b.link, b.rig, old.pollers,
                              (events.append if events is not None else old.on_event))
    return b.service
