"""What the service shows outside its own thread (the status page, companion/service/web/): one plain,
JSON-ready dict built on the service's thread from the service's ServiceStatus and a read-only view
(status_view.py), so a reader on another thread never touches the service's objects.

`StatusSnapshots` is kept by the service's side (web/bridge.py calls it from the service loop) and holds
the little history the page draws, bounded: the heading and sigma after each lap of the current run (at
most HISTORY_POINTS, the oldest dropped), the per-position gyro rates averaged over the run's completed
laps (one entry per schedule position) plus the running lap's dwells, and the last RUNS_LISTED runs under
the recordings directory. Memory does not grow with run length.
"""

import math
from collections import deque
from pathlib import Path
from typing import Any

from companion.domain.exceptions import RecordingFormatError
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.service.status_view import StatusView
from companion.storage.recording.journal import JOURNAL_FILE, read_journal

HISTORY_POINTS = 500
RUNS_LISTED = 8


def laps_text(n: int) -> str:
    """"1 lap", "3 laps"."""
    return f"{n} lap" if n == 1 else f"{n} laps"


def _num(x) -> float | None:
    """A finite float, else None (the snapshot is strict JSON)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


class LapRates:
    """Per-position gyro means (x and y, deg/s) of one run, each lap's mean removed (the gyro bias drifts
    from lap to lap; within a lap the schedule's headings span the circle, so the lap mean is the bias),
    averaged per yaw position over the completed laps. Incremental: each dwell is read once."""

    def __init__(self):
        self.seen = 0
        self.lap: int | None = None
        self.lap_values: list[tuple[float, float, float]] = []
        self.sums: dict[float, list[float]] = {}
        self.laps_closed = 0

    def update(self, dwells) -> None:
        for d in dwells[self.seen:]:
            if d.lap != self.lap:
                self._close_lap()
                self.lap = d.lap
            gx, gy = d.gyro_mean_dps[0], d.gyro_mean_dps[1]
            if math.isfinite(gx) and math.isfinite(gy):
                self.lap_values.append((round(d.yaw_deg % 360.0, 6), gx, gy))
        self.seen = len(dwells)

    def _close_lap(self) -> None:
        values, self.lap_values = self.lap_values, []
        if len(values) < 2:
            return
        mx = sum(v[1] for v in values) / len(values)
        my = sum(v[2] for v in values) / len(values)
        for yaw, gx, gy in values:
            acc = self.sums.setdefault(yaw, [0.0, 0.0, 0])
            acc[0] += gx - mx
            acc[1] += gy - my
            acc[2] += 1
        self.laps_closed += 1

    def as_dict(self) -> dict:
        yaws = sorted(self.sums)
        current = []
        if len(self.lap_values) >= 2:
            mx = sum(v[1] for v in self.lap_values) / len(self.lap_values)
            my = sum(v[2] for v in self.lap_values) / len(self.lap_values)
            current = [[yaw, gx - mx, gy - my] for yaw, gx, gy in self.lap_values]
        return {
            "laps_averaged": self.laps_closed,
            "mean": [[yaw, self.sums[yaw][0] / self.sums[yaw][2], self.sums[yaw][1] / self.sums[yaw][2]] for yaw in yaws],
            "current_lap": current,
        }


class StatusSnapshots:
    """Builds the snapshot of one service (`build(now)`, on the service's thread only)."""

    def __init__(self, view: StatusView):
        self.s = view
        self._run_id: int | None = None
        self._rates = LapRates()
        self._history: deque = deque(maxlen=HISTORY_POINTS)
        self._last_decision: Any = None
        self._runs: list[dict] = []
        self._runs_key: tuple | None = None

    # ---- the parts -----------------------------------------------------------------------------
    def _follow_run(self) -> None:
        """Per-lap decisions and dwells of the run in progress (a new run starts a new history)."""
        run = self.s.current_run
        if run is None:
            return
        if id(run) != self._run_id:
            self._run_id = id(run)
            self._rates = LapRates()
            self._history.clear()
            self._last_decision = None
        self._rates.update(run.collector.dwells)
        d = run.stop.last if run.stop is not None else None
        if d is not None and d is not self._last_decision:
            self._last_decision = d
            self._history.append({"lap": d.laps_done, "t_s": _num(d.elapsed_s), "heading_deg": _num(d.heading_deg),
                                  "sigma_deg": _num(d.sigma_deg), "quality": d.quality})

    def _progress(self, now: float) -> dict | None:
        run = self.s.current_run
        if run is None or run.progress is None or run.stop is None:
            return None
        p = run.progress
        elapsed = now - run.stop.started_s
        dwells = len(run.collector.dwells)
        total = run.laps * run.schedule.positions_per_lap
        expected, basis = p.expected_s, p.expected_basis
        if expected is None and dwells > 0:
            expected, basis = elapsed * total / dwells, f"the lap limit ({laps_text(run.laps)}) at the present pace"
        remaining = None if expected is None else max(0.0, expected - elapsed)
        st = self.s.status
        return {"percent": int(st.progress), "laps_done": st.laps_done, "laps_max": run.laps, "dwells": dwells,
                "dwells_max": total, "elapsed_s": _num(elapsed), "expected_s": _num(expected), "remaining_s": _num(remaining),
                "basis": basis, "target_sigma_deg": _num(run.target), "time_limit_s": _num(run.limit), "method": str(run.method),
                "source": run.request.source}

    def _estimate(self) -> dict | None:
        """The run's latest per-lap estimate, else the last run's result."""
        run = self.s.current_run
        d = run.stop.last if run is not None and run.stop is not None else None
        if d is not None:
            return {"heading_deg": _num(d.heading_deg), "sigma_deg": _num(d.sigma_deg), "quality": d.quality,
                    "reasons": list(d.quality_reasons), "of": f"the run so far ({laps_text(d.laps_done)})"}
        if run is None and self.s.outcomes:
            o = self.s.outcomes[-1]
            r = o.result
            return {"heading_deg": _num(o.heading_deg if o.ok else getattr(r, "heading_deg", None)),
                    "sigma_deg": _num(o.sigma_deg if o.ok else getattr(r, "sigma_deg", None)),
                    "quality": getattr(r, "quality", "none"), "reasons": list(getattr(r, "quality_reasons", ()) or ([] if o.ok else [o.reason])),
                    "of": "the last run" + ("" if o.ok else f" (failed: {o.reason})")}
        return None

    def _rates_dict(self) -> dict | None:
        run = self.s.current_run
        if run is None and self._run_id is None:
            return None
        lat = self.s.latitude()
        heading = None
        if self._last_decision is not None:
            heading = self._last_decision.heading_deg
        elif run is None and self.s.outcomes and self.s.outcomes[-1].result is not None:
            heading = getattr(self.s.outcomes[-1].result, "heading_deg", None)
        out = self._rates.as_dict()
        out["amplitude_dps"] = _num(horizontal_earth_rate_dps(lat)) if lat is not None and not self.s.latitude_refusal() else None
        out["heading_deg"] = _num(heading)
        out["model"] = "x = A cos(H + yaw), y = -A sin(H + yaw), A = Earth rate x cos(latitude), each lap's mean removed"
        return out

    def _tilt(self):
        run = self.s.current_run
        if run is not None and run.collector.dwells:
            sm = run.collector.dwells[-1].summary
            return [_num(math.degrees(sm.roll_rad)), _num(math.degrees(sm.pitch_rad))], "last dwell"
        tilt = self.s.status.tilt_deg
        if tilt is not None:
            return [_num(tilt[0]), _num(tilt[1])], "after leveling"
        return None, ""

    def _injection(self, now: float) -> dict:
        s = self.s
        inj = s.injector
        carried = inj.carried
        last = s.outcomes[-1] if s.outcomes else None
        return {"heading_deg": _num(carried.heading_deg()) if carried is not None else None,
                "sigma_deg": _num(inj.sigma_deg(now)) if carried is not None else None,
                "enabled": bool(s.params.inject), "confirming": inj.confirm is not None,
                "accepted": None if last is None else last.accepted, "detail": "" if last is None else last.acceptance_detail,
                "run": None if last is None or last.recording is None else Path(last.recording).name,
                "ekf_error_deg": _num(inj.ekf_error_deg()), "lost_reason": inj.lost_reason,
                "heading_kind": inj.kind}  # "final", "provisional" (a run still refining it: anytime injection) or "none"

    def _runs_list(self) -> list[dict]:
        """The newest RUNS_LISTED runs under the recordings directory (their journals, read again only when a
        run starts or ends or the state changes), with this session's results as they are now (whether the
        autopilot took a heading is learnt after the run ended: the same value as the injection's)."""
        s = self.s
        results = {str(o.recording): o for o in s.outcomes if o.recording is not None}
        rows = []
        for row in self._journal_rows():
            o = results.get(row["dir"])
            row = {k: v for k, v in row.items() if k != "dir"}
            if o is not None:
                row.update(ok=o.ok, heading_deg=_num(o.heading_deg), sigma_deg=_num(o.sigma_deg), accepted=o.accepted,
                           quality=getattr(o.result, "quality", None), outcome=o.reason)
            rows.append(row)
        return rows

    def _journal_rows(self) -> list[dict]:
        s = self.s
        run = s.current_run
        st = s.status
        key = (len(s.outcomes), st.running, st.state, None if run is None else run.out)
        if key == self._runs_key:
            return self._runs
        self._runs_key = key
        root = Path(s.recordings_dir)
        dirs = sorted((d for d in root.glob("run-*") if (d / JOURNAL_FILE).is_file()), key=lambda d: d.name, reverse=True) if root.is_dir() else []
        runs = []
        for d in dirs[:RUNS_LISTED]:
            row: dict[str, Any] = {"name": d.name, "dir": str(d)}
            try:
                e = read_journal(d)
                row.update(state=e.state, reason=e.reason, method=e.method, source=e.source, positions=e.positions_done,
                           updated_wall_s=_num(e.updated_wall_s))
            except RecordingFormatError as exc:
                row.update(state="unreadable", reason=str(exc))
            runs.append(row)
        self._runs = runs
        return runs

    # ---- the snapshot --------------------------------------------------------------------------
    def build(self, now: float) -> dict:
        s = self.s
        self._follow_run()
        v = s.vehicle
        tilt, tilt_of = self._tilt()
        st = s.status
        refusal = "a run is in progress" if s.busy else s.start_refusal()
        return {
            "service_time_s": _num(now - s.started_s),
            "state": str(st.state),
            "running": bool(st.running),
            "start_refusal": refusal,
            "auto_align": bool(s.params.auto_align),
            "stage": {"known": bool(s.stage.known), "reason": s.stage.refusal() if not s.stage.known else "",
                      "has_switch": bool(s.has_switch)},
            "progress": self._progress(now),
            "estimate": self._estimate(),
            "history": list(self._history) if self._run_id is not None else [],
            "rates": self._rates_dict(),
            "tilt_deg": tilt, "tilt_of": tilt_of,
            "temp_c": _num(st.temp_c),
            "link": {"heard": v.sysid is not None, "alive": bool(v.link_alive(now)), "armed": bool(v.armed),
                     "still_for_s": _num(v.still_for_s(now)), "autopilot_system": v.sysid},
            "injection": self._injection(now),
            "runs": self._runs_list(),
        }
