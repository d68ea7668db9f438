"""One alignment run of the service: home the yaw stage if it must (and can), level, record laps under
the stop rule, estimate, and hand the vehicle heading with its sigma to the injector.

One object per run, made by the service's loop for each start (command, automatic or resumed), given a
RunContext (run_context.py), never the service. It drives the same procedure as everywhere
(procedure/north_finding_run.py) through the service's guarded turntable and chunked IMU, keeps the run's
journal (run_journal.py) and progress (stop_rule.RunProgress), reports what happens as events
(service_status.py: state changed, progress, lap decided, heading ready, failed) that the loop applies,
and ends in exactly one AlignmentOutcome. A failure closes the journal with its reason; a service stop
(SIGTERM) closes it `stopped` so the next start resumes it.
"""

import math
import time
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20.common import MAV_SEVERITY_INFO, MAV_SEVERITY_NOTICE, MAV_SEVERITY_WARNING

from companion.domain.dwell import Dwell
from companion.domain.enums import Method
from companion.domain.exceptions import MethodInputError, NorthFinderError, RunAborted, ServiceStopping, StageSlipped
from companion.northfinding.methods import estimate_heading
from companion.northfinding.circular import wrap_360
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.heading_carry import vertical_rate_offset
from companion.northfinding.stage_uncertainty import StageUncertainty, sigma_parts_deg
from companion.procedure.acquisition import SummaryCollector
from companion.procedure.leveling import tilt_deg
from companion.service.recorded_run import record_acquisition
from companion.procedure.stop_rule import RunProgress, StopRule
from companion.service.responsive import run_responsive
from companion.storage.recording.journal import JournalEntry
from companion.storage.recording.reader import open_recording
from companion.storage.recording.summaries import summarise_recording
from companion.storage.recording.writer import as_recorded
from companion.mavlink import commands as cmd
from companion.service.run_context import RunContext
from companion.service.run_journal import RunJournal
from companion.service.service_status import (DwellMeasured, EstimateJudged, HeadingReady, LapDecided, Leveled, ProgressChanged,
                                              ProvisionalHeading, RunFailed, StageLost, StateChanged)
from companion.service.stage_homing import StageHoming
from companion.service.states import ServiceState

TLOG_FILE = "telemetry.tlog"


@dataclass(frozen=True)
class AlignmentOutcome:
    """How one alignment ended: ok, heading of the vehicle x axis (deg) and sigma, the result, whether the
    autopilot took the heading (None while unknown), and why."""

    ok: bool
    heading_deg: float | None
    sigma_deg: float | None
    result: object | None
    reason: str
    recording: Path | None
    accepted: bool | None = None
    acceptance_detail: str = ""
    truth_heading_deg: float | None = None
    sigma_parts_deg: dict | None = None


class AlignmentRun:
    def __init__(self, ctx: RunContext, homing: StageHoming, request: cmd.StartRequest, resume=None):
        """resume: (directory, ResumePoint, its recording's per-dwell statistics, its journal entry) of a run
        cut short. Only statistics stay in memory (SummaryCollector); the samples are on disk."""
        self.s = ctx
        self.homing = homing
        self.request = request
        self.resume = resume
        p = ctx.params()
        self.laps = request.laps or p.laps
        self.target = request.target_sigma_deg if request.target_sigma_deg is not None else (p.target_sigma_deg or None)
        self.limit = request.time_limit_s if request.time_limit_s is not None else (p.time_limit_s or None)
        self.method = Method(request.method or cmd.METHOD_BY_CODE[p.method])
        self.schedule = ctx.config.procedure.schedule
        self.pipeline = ctx.config.pipeline if self.method == Method.PAPER else None
        self.collector = (SummaryCollector if self.method == Method.PAPER else _RecordedCollector)(ctx.accel_model, self.pipeline)
        self.journal: RunJournal | None = None
        self.progress: RunProgress | None = None
        self.stop: StopRule | None = None
        self.out: Path | None = None
        self.provisional_sigma_deg: float | None = None
        """The sigma of the provisional heading this run injected last (anytime injection), None before one."""

    # ---- the run -------------------------------------------------------------------------------
    def run(self) -> AlignmentOutcome:
        s = self.s
        if self.method == Method.PAPER and self.schedule.name != "paper":
            return self.failed(f"method paper needs the paper schedule, config has {self.schedule.name}", cmd.MAV_RESULT_DENIED)
        latitude = s.latitude()
        if latitude is None:
            return self.failed("no latitude (config or autopilot origin)", cmd.MAV_RESULT_DENIED)
        if self.resume is not None:
            self.out, point, earlier, entry = self.resume
            s.start_tlog(self.out / TLOG_FILE)
            self.collector.dwells.extend(earlier.stats)
            epochs = earlier.restarts_after_s + (point.last_t_s,)
            s.say(MAV_SEVERITY_NOTICE, f"NF: run resumed at lap {point.lap} position {point.position}")
        else:
            self.out = new_run_dir(s.recordings_dir)
            self.out.mkdir(parents=True, exist_ok=True)
            s.start_tlog(self.out / TLOG_FILE)
            point, entry, epochs = None, None, ()
            s.say(MAV_SEVERITY_NOTICE, f"NF: alignment started ({self.method}, {self.request.source})")
        run_start_s = s.clock.monotonic_s()
        self.journal = RunJournal(self.out, self._first_journal_entry, entry)
        base_acquisition_s = self.journal.acquisition_s
        self.progress = RunProgress(self.target, self.limit, s.settings.carry.white_noise_deg_rts, horizontal_earth_rate_dps(latitude),
                                    self.laps * self.schedule.positions_per_lap)
        self.stop = StopRule(self.method, latitude, s.accel_model, self.collector, s.clock, self.laps, self.target, self.limit,
                             self._decided, sensors=s.rig.sensors, bias_epochs_s=epochs, pipeline=s.config.pipeline,
                             compute=lambda work: run_responsive(work, s.checkpoint.checkpoint, sleep=s.clock.sleep_s),
                             estimate_each_lap=s.settings.inject_below_sigma_deg is not None)
        self.stop.started_s -= base_acquisition_s

        def after_position(lap, position, block):
            self._after_position(lap, position, block, base_acquisition_s + s.clock.monotonic_s() - run_start_s)

        try:
            if point is None:
                self._home_and_level_start()
            else:
                s.report(StateChanged(ServiceState.ACQUIRING))
            run = record_acquisition(
                s.stages.turntable, _StateImu(s.imu, self, int(round(self.schedule.dwell_s * s.imu.sample_rate_hz))), s.clock,
                s.accel_model, self.schedule, self.laps, self.out,
                latitude_deg=latitude, sensors=s.rig.sensors, notes=f"north-finder service, {self.request.source}",
                truth_heading_deg=s.rig.truth_heading_deg, on_position=self._on_position, stop_after_lap=self.stop,
                collector=self.collector, resume=point, after_position=after_position, fail_on_slip=True,
            )
        except (NorthFinderError, OSError) as exc:
            s.stages.note_actual_position()
            s.stages.turntable.release_all()
            return self._ended_early(exc)
        self.close_journal("done", self.stop.last.reason if self.stop.last else "", moving=False)
        s.report(Leveled((run.leveling.roll_deg, run.leveling.pitch_deg)))
        return self._estimate(latitude)

    def _ended_early(self, exc: Exception) -> AlignmentOutcome:
        """The run stopped before its estimate (the stages already released where they stand): the journal
        says why, and a service stop leaves it resumable."""
        s = self.s
        if isinstance(exc, ServiceStopping):
            tt = s.stages.turntable
            self.close_journal("stopped", str(exc), moving=False, yaw_index=tt.yaw_index, roll_index=tt.roll_index, pitch_index=tt.pitch_index)
            s.say(MAV_SEVERITY_WARNING, "NF: service stopped during a run; it resumes")
            return self.failed(str(exc), cmd.MAV_RESULT_FAILED)
        if isinstance(exc, RunAborted):
            self.close_journal("failed", str(exc))
            return self.failed(f"aborted: {exc}", cmd.MAV_RESULT_CANCELLED if s.gate.cancel_requested else cmd.MAV_RESULT_FAILED)
        if isinstance(exc, OSError):
            why = f"cannot write the recording {self.out}: {exc.strerror or exc}"
            try:
                self.close_journal("failed", why)
            except OSError:
                s.note(f"the journal could not say so either ({why}); the next start finds the run cut short")
            return self.failed(why, cmd.MAV_RESULT_FAILED)
        self.close_journal("failed", str(exc))
        if isinstance(exc, StageSlipped):
            s.report(StageLost(f"a stage slipped: {exc}"))
        elif s.stage.state.moving_to is not None:
            s.report(StageLost(f"a yaw move failed on the way: {exc}"))
        return self.failed(str(exc), cmd.MAV_RESULT_FAILED)

    def _home_and_level_start(self) -> None:
        """A new run: home the yaw stage with its switch when its position is unknown, else bring it back to
        where the last run started (an aborted run may have left it elsewhere); then level."""
        s = self.s
        if not s.stage.known:
            self.homing.with_switch()
        s.report(StateChanged(ServiceState.LEVELING))
        s.stages.return_yaw_home()

    def _estimate(self, latitude: float) -> AlignmentOutcome:
        s = self.s
        p = s.params()

        def work():
            source = open_recording(self.out)
            if self.method == Method.PAPER:
                stats = summarise_recording(self.out, s.accel_model, self.pipeline).stats
            else:
                stats = tuple(self.collector.dwells)
            return source, stats, estimate_heading(self.method, stats, latitude, s.accel_model, s.config.pipeline,
                                                   sensors=source.meta.sensors, bias_epochs_s=source.restarts_after_s)

        try:
            recorded, dwells, result = run_responsive(work, s.checkpoint.checkpoint, sleep=s.clock.sleep_s)
        except MethodInputError as exc:
            return self.failed(f"no estimate: {exc}", cmd.MAV_RESULT_FAILED)
        s.report(EstimateJudged(result.quality))
        if not result.usable:
            why = "; ".join(result.quality_reasons) or "the method gave no heading with a sigma"
            return self.failed(f"heading rejected: {why}", cmd.MAV_RESULT_FAILED, result)
        if result.quality == "degraded" and not s.settings.inject_degraded:
            s.say(MAV_SEVERITY_WARNING, f"NF: degraded {result.heading_deg:.1f} +- {result.sigma_deg:.1f}, not injected")
            return self.failed(f"heading degraded, not injected (service.inject_degraded is false): {'; '.join(result.quality_reasons)}",
                               cmd.MAV_RESULT_FAILED, result)
        vehicle_heading = wrap_360(result.heading_deg - p.mount_yaw_deg)
        parts = self._sigma_parts(result.sigma_deg)
        sigma = parts["total"]
        s.injector.new_heading(vehicle_heading, sigma, self._carry_offset(dwells), s.clock.monotonic_s(), result.quality, kind="final")
        s.report(HeadingReady(vehicle_heading, sigma, result.quality, tuple(result.quality_reasons)))
        assert self.stop is not None
        reason = self.stop.last.reason if self.stop.last else ""
        s.note(f"stopped: {reason}")
        t = recorded.meta.truth_heading_deg
        truth = None if t is None else wrap_360(t - p.mount_yaw_deg)
        return AlignmentOutcome(True, vehicle_heading, sigma, result, reason, self.out, truth_heading_deg=truth, sigma_parts_deg=parts)

    def _sigma_parts(self, sigma_deg: float) -> dict:
        """The estimate's sigma with the stage's own parts (stage_uncertainty.py): what the autopilot gets."""
        su = self.s.settings.stage_uncertainty
        stage = StageUncertainty(su.backlash_residual_sd_deg, self.homing.repeatability_sd_deg, su.mount_offset_sd_deg)
        return sigma_parts_deg(sigma_deg, self.s.stages.turntable.yaw.steps_per_rev, stage)

    def _carry_offset(self, dwells):
        """The turntable gyro's vertical-rate offset for carrying the heading after the run (the level laps)."""
        level_laps = {d.lap for d in dwells if self.schedule.tilt_steps_for_lap(d.lap) == (0, 0)}
        return vertical_rate_offset(dwells, level_laps)

    def _provisional(self, d) -> None:
        """Anytime injection (service.inject_below_sigma_deg): a lap's decision that does not end the run,
        with an `ok` estimate whose sigma (the stage's parts with it) is below the setting and below the
        last provisional one's, goes to the injector as a provisional heading, held while the turntable
        turns (the vehicle must stay still: a move drops it). Never a degraded or rejected estimate, never
        the last lap's (the run's end makes the final one from the whole recording)."""
        s = self.s
        below = s.settings.inject_below_sigma_deg
        if below is None or d.stop or d.quality != "ok" or d.heading_deg is None or d.sigma_deg is None:
            return
        sigma = self._sigma_parts(d.sigma_deg)["total"]
        if not sigma < below or (self.provisional_sigma_deg is not None and not sigma < self.provisional_sigma_deg):
            return
        heading = wrap_360(d.heading_deg - s.params().mount_yaw_deg)
        now = s.clock.monotonic_s()
        s.injector.new_heading(heading, sigma, self._carry_offset(tuple(self.collector.dwells)), now, d.quality, kind="provisional")
        s.injector.hold(now)
        self.provisional_sigma_deg = sigma
        s.report(ProvisionalHeading(heading, sigma, d.laps_done))

    def failed(self, reason: str, result: int, estimate=None) -> AlignmentOutcome:
        """The run ends without a heading for the autopilot; `estimate`, when there was one, is kept for the
        report (its verdict says why it was not used). A provisional heading this run injected is dropped:
        the run did not confirm it."""
        if self.provisional_sigma_deg is not None and self.s.injector.kind == "provisional":
            self.s.injector.drop(f"the run that gave the provisional heading ended without a final one ({reason})")
        self.s.report(RunFailed(reason, result))
        return AlignmentOutcome(False, None, None, estimate, reason, self.out)

    # ---- journal and progress ------------------------------------------------------------------
    def _first_journal_entry(self) -> JournalEntry:
        tt = self.s.stages.turntable
        sched = self.schedule
        return JournalEntry(
            state="running", laps=self.laps, method=self.method, target_sigma_deg=self.target, time_limit_s=self.limit,
            source=self.request.source, schedule_name=sched.name, yaw_deg=sched.yaw_deg, dwell_s=sched.dwell_s, next_lap=0, next_position=0,
            positions_done=0, yaw_index=tt.yaw_index, roll_index=tt.roll_index, pitch_index=tt.pitch_index,
            level_roll_index=tt.roll_index, level_pitch_index=tt.pitch_index, last_tilt_deg=None, autopilot_yaw_deg=None,
            last_t_s=0.0, acquisition_s=0.0, updated_wall_s=time.time())

    def _after_position(self, lap: int, position: int, block, acquisition_s: float) -> None:
        s = self.s
        tt = s.stages.turntable
        off = self.schedule.tilt_steps_for_lap(lap)
        nxt = (lap, position + 1) if position + 1 < self.schedule.positions_per_lap else (lap + 1, 0)
        roll, pitch, _ = tilt_deg(block.accel_mps2, block.temp_c, s.accel_model)
        ap_yaw = None if s.vehicle.attitude_yaw_rad is None else math.degrees(s.vehicle.attitude_yaw_rad) % 360.0
        assert self.journal is not None
        self.journal.write(next_lap=nxt[0], next_position=nxt[1], positions_done=len(self.collector.dwells), yaw_index=tt.yaw_index,
                           roll_index=tt.roll_index, pitch_index=tt.pitch_index, level_roll_index=tt.roll_index - off[0],
                           level_pitch_index=tt.pitch_index - off[1], last_tilt_deg=(roll, pitch), autopilot_yaw_deg=ap_yaw,
                           last_t_s=self.collector.dwells[-1].t_last_s, acquisition_s=acquisition_s, moving=False,
                           tilt_indices=(tt.roll_index, tt.pitch_index, tt.yaw_index))

    def _on_position(self, prog) -> None:
        self.update_progress()
        if self.collector.dwells:
            self.s.report(DwellMeasured(self.collector.dwells[-1].temp_mean_c))

    def _decided(self, d) -> None:
        self.s.report(LapDecided(d.laps_done, d.quality))
        self.update_progress()
        if d.sigma_deg is not None:
            self.s.say(MAV_SEVERITY_INFO, f"NF: lap {d.laps_done}: {d.heading_deg:.1f} +- {d.sigma_deg:.2f} deg ({d.quality})")
        elif d.quality == "rejected" and d.quality_reasons:
            self.s.say(MAV_SEVERITY_WARNING, f"NF: lap {d.laps_done} rejected: {d.quality_reasons[0]}")
        self._provisional(d)

    def update_progress(self) -> None:
        """The run's progress from the stop rule's expected time (procedure/stop_rule.py RunProgress)."""
        if self.progress is None or self.stop is None:
            return
        elapsed = self.s.clock.monotonic_s() - self.stop.started_s
        sigma = self.stop.last.sigma_deg if self.stop.last is not None else None
        self.s.report(ProgressChanged(self.progress.update(elapsed, len(self.collector.dwells) * self.schedule.dwell_s,
                                                           len(self.collector.dwells), sigma)))

    def at_dwell_start(self) -> None:
        if self.journal is not None:
            self.journal.at_dwell_start(self.s.stages.turntable)

    def before_move(self) -> None:
        if self.journal is not None:
            self.journal.before_move()

    def close_journal(self, state: str, reason: str, **changes) -> None:
        if self.journal is not None:
            self.journal.close(state, reason, **changes)
            self.journal = None


class _RecordedCollector(SummaryCollector):
    """The run's statistics of each dwell as the recording holds it (storage's as_recorded: the text round
    trip), so the estimate at the run's end is made from them, bit for bit what re-reading the recording
    gave, without reading it again. The paper's pipeline filters dwells in batches across their neighbours
    (storage/recording/summaries.py), so a paper run's end still reads the recording."""

    def write_dwell(self, dwell: Dwell) -> None:
        super().write_dwell(as_recorded(dwell))


class _StateImu:
    """Waits for stillness before each block (and each carousel leg), and reports the run acquiring at its
    first dwell."""

    def __init__(self, imu, run: AlignmentRun, dwell_samples: int):
        self._imu = imu
        self._run = run
        self._dwell_samples = dwell_samples
        self.sample_rate_hz = imu.sample_rate_hz

    def acquire(self, n_samples: int):
        ctx = self._run.s
        ctx.gate.wait_still()
        if n_samples == self._dwell_samples:
            if ctx.status().state == ServiceState.LEVELING:
                ctx.report(StateChanged(ServiceState.ACQUIRING))
            self._run.at_dwell_start()
        return self._imu.acquire(n_samples)

    @property
    def gyro_count(self) -> int:
        return int(getattr(self._imu, "gyro_count", 1))

    def acquire_turning(self, n_samples: int, yaw, steps: int, step_period_s: float):
        """A carousel leg (procedure/carousel.py TurningImu) through the chunked IMU: stillness first, and
        each leg is the run's resumable point at its start, as a dwell. Steps the sampler issued late are
        said (an event)."""
        ctx = self._run.s
        ctx.gate.wait_still()
        if ctx.status().state == ServiceState.LEVELING:
            ctx.report(StateChanged(ServiceState.ACQUIRING))
        self._run.at_dwell_start()
        out = self._imu.acquire_turning(n_samples, yaw, steps, step_period_s)
        late, worst_s = getattr(self._imu, "last_turn_late_steps", (0, 0.0))
        if late:
            ctx.note(f"yaw stage: {late} step(s) of this leg issued more than a step period late (worst {worst_s * 1e3:.1f} ms): "
                     f"the stage turned slower than planned there (the samples' step tags say where it was)")
        return out


def new_run_dir(root: Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    for k in range(1000):
        candidate = root / (f"run-{stamp}" if k == 0 else f"run-{stamp}-{k}")
        if not candidate.exists():
            return candidate
    raise NorthFinderError(f"{root}: cannot find a free run directory name")
