"""The heading we hand to the autopilot: carried forward from the turntable's gyro, streamed, checked.

Carry (companion/northfinding/heading_carry.py): after an alignment the stages sit level at home and
the service reads the turntable's gyro between polls; its z rate, less the offset measured during the
alignment, is integrated into the heading. Nothing derived from the autopilot's EKF enters what we
inject (EKF3's yaw rate absorbs the yaw we inject: issue 18). During a new alignment the turntable
turns, so the heading is held (sigma still grows); if the vehicle moves meanwhile it is dropped and
injection stops, saying so.

Re-alignment on ArduPilot: EKF3 snaps its yaw to external nav only on the first sample after tilt
alignment or after the active source set's yaw *source type* changed (AP_NavEKF3_Control.cpp
setYawSource; AP_NavEKF3_MagFusion.cpp SelectMagFusion). With EK3_SRC2_YAW = 0 (None, setup-autopilot
sets it) the service switches to source set 2, waits `SOURCE_SWITCH_HOLD_S` so that EKF updates see
set 2, then back to set 1: the next sample snaps. Otherwise EKF3 slews to a changed yaw at about
3.5 deg/s with overshoot (measured on SITL).

Re-alignment on PX4: EKF2 resets its yaw to a sample with a new reset_counter while its EV yaw fusion
runs; a new heading goes with a new counter, and the counter changes once more
`autopilot.yaw_reset_again_s` later (autopilots.py YAW_RESET_AGAIN_S), which resets EKF2 to it also
when the stream had stopped (a dropped heading) and EKF2 had to start EV fusion again first. Between
the two the stream runs: the heading held during a run goes on at its carried value and sigma.

Acceptance: ATTITUDE.yaw within confirm_tolerance_deg of ours within confirm_timeout_s; afterwards the
difference is watched and reported (NAMED_VALUE_FLOAT NF_EKF_ERR).
"""

import logging
import math
from dataclasses import dataclass, replace

from companion.northfinding.circular import wrap_180
from companion.northfinding.heading_carry import CarriedHeading, VerticalRateOffset
from companion.service.autopilots import Autopilot
from companion.mavlink.enums import MAV_CMD_SET_EKF_SOURCE_SET, MAV_SEVERITY_ERROR, MAV_SEVERITY_INFO, MAV_SEVERITY_NOTICE

log = logging.getLogger(__name__)

SOURCE_SWITCH_HOLD_S = 0.5


@dataclass
class _Confirm:
    since_s: float


class Injector:
    def __init__(self, settings, link, vehicle, say, on_confirmed, autopilot: Autopilot):
        """say(severity, text): STATUSTEXT and event; on_confirmed(accepted, detail) ends an acceptance check;
        autopilot: how this autopilot takes a heading (autopilots.py)."""
        self.settings = settings
        self.autopilot = autopilot
        self.on_confirmed = on_confirmed
        self.link = link
        self.vehicle = vehicle
        self.say = say
        self.carried: CarriedHeading | None = None
        self.quality = "none"
        """The model check's verdict on the alignment the carried heading came from."""
        self.kind = "none"
        """What the carried heading is: "final" (a run's end), "provisional" (a run's estimate after a lap,
        while it goes on refining: service.inject_below_sigma_deg) or "none" (no heading)."""
        self.reset_counter = 0
        self.ekf_has_our_yaw = False
        self.px4_command_ok: bool | None = None
        self.confirm: _Confirm | None = None
        self.held_since_s: float | None = None
        self.lost_reason = ""
        self._next_inject_s = 0.0
        self._switch_back_at_s: float | None = None
        self._reset_again_at_s: float | None = None

    @property
    def mav(self):
        return self.link.mav

    # ---- the heading --------------------------------------------------------------------------
    def new_heading(self, heading_deg: float, sigma_deg: float, offset: VerticalRateOffset, now: float, quality: str,
                    kind: str = "final") -> None:
        """kind: "final" or "provisional" (a run still refining it; the run holds it, as the turntable turns)."""
        if kind not in ("final", "provisional"):
            raise ValueError(f"a heading is final or provisional, got {kind!r}")
        replacing = self.ekf_has_our_yaw
        self.carried = CarriedHeading(heading_deg, sigma_deg, now, offset, last_t_s=now)
        self.quality = quality
        self.kind = kind
        self.reset_counter += 1
        self.held_since_s = None
        self.lost_reason = ""
        self._next_inject_s = now
        self.confirm = _Confirm(now)
        if replacing and self.autopilot.snaps_yaw_by_source_switch:
            self._start_yaw_reset(now)
        again = self.autopilot.yaw_reset_again_s
        self._reset_again_at_s = None if again is None else now + again

    def carry(self, block) -> None:
        """A block of the turntable's IMU samples while the stages are held level at home."""
        if self.carried is not None and self.held_since_s is None:
            self.carried = self.carried.with_gyro(block.t_s, block.gyro_dps[:, 2])

    def hold(self, now: float) -> None:
        """A new alignment starts: the turntable turns, so our gyro cannot carry; hold the heading."""
        if self.carried is not None:
            self.held_since_s = now

    def release_hold(self, now: float) -> None:
        """The stages are back level at home: carry again from our gyro, from now."""
        if self.carried is not None and self.held_since_s is not None:
            self.carried = replace(self.carried, last_t_s=now)
            self.held_since_s = None

    def check_hold(self) -> None:
        if self.carried is not None and self.held_since_s is not None and self.vehicle.moved_since(self.held_since_s):
            self.drop("the vehicle moved while the turntable was turning")

    def drop(self, why: str) -> None:
        if self.carried is None:
            return
        self.carried = None
        self.kind = "none"
        self.confirm = None
        self.lost_reason = why
        self.say(MAV_SEVERITY_ERROR, f"NF: heading dropped: {why}; injection stopped")

    def sigma_deg(self, now: float) -> float | None:
        return None if self.carried is None else self.carried.sigma_deg(now, self.settings.carry)

    # ---- the stream ---------------------------------------------------------------------------
    def periodic(self, now: float, inject: bool) -> None:
        if self.carried is None:
            return
        self.check_hold()
        if self.carried is None:
            return
        if self._switch_back_at_s is not None and now >= self._switch_back_at_s:
            self._switch_back_at_s = None
            self._source_set(1)
            self.say(MAV_SEVERITY_INFO, "NF: EKF source set 1 again: yaw snaps to ours")
        if self._reset_again_at_s is not None and now >= self._reset_again_at_s:
            self._reset_again_at_s = None
            self.reset_counter += 1
        if inject:
            self._inject(now)
        self._confirm(now)

    def _inject(self, now: float) -> None:
        v = self.vehicle
        carried = self.carried
        assert carried is not None  # periodic() injects only a carried heading
        period = 1.0 / self.settings.injection_rate_hz
        sent = 0
        while now >= self._next_inject_s and sent < 50:
            t_send = self._next_inject_s
            self._next_inject_s += period
            sent += 1
            heading = carried.heading_deg()
            sigma = carried.sigma_deg(t_send, self.settings.carry)
            usec = int(t_send * 1e6)
            self.link.send(self.autopilot.heading_message(self.mav, usec, heading, sigma, self.reset_counter, v.sysid, v.compid,
                                                          self.px4_command_ok))
        if now - self._next_inject_s > 1.0:
            self._next_inject_s = now

    def ekf_error_deg(self) -> float | None:
        """ATTITUDE.yaw less our heading (deg), the autopilot's latest."""
        v = self.vehicle
        if self.carried is None or v.attitude_yaw_rad is None:
            return None
        return wrap_180(math.degrees(v.attitude_yaw_rad) - self.carried.heading_deg())

    def _confirm(self, now: float) -> None:
        pc = self.confirm
        if pc is None:
            return
        v = self.vehicle
        err = self.ekf_error_deg()
        if v.attitude_time_s is not None and v.attitude_time_s > pc.since_s and err is not None and abs(err) <= self.settings.confirm_tolerance_deg:
            texts = [s for t, _, s in v.statustexts if t >= pc.since_s and "yaw" in s.lower()]
            detail = f"autopilot yaw {math.degrees(v.attitude_yaw_rad) % 360:.2f} deg within {abs(err):.2f} deg of ours after {now - pc.since_s:.1f} s"
            detail += f" ({texts[-1]!r})" if texts else ""
            self._finish_confirm(True, detail)
            return
        if now - pc.since_s > self.settings.confirm_timeout_s:
            yaw = "no ATTITUDE" if v.attitude_yaw_rad is None else f"autopilot yaw {math.degrees(v.attitude_yaw_rad) % 360:.2f} deg"
            self._finish_confirm(False, f"not taken within {self.settings.confirm_timeout_s:g} s: {yaw}, ours {self._ours()}")

    def _ours(self) -> str:
        return "none" if self.carried is None else f"{self.carried.heading_deg():.2f} deg"

    def _finish_confirm(self, accepted: bool, detail: str) -> None:
        self.confirm = None
        self.ekf_has_our_yaw = self.ekf_has_our_yaw or accepted
        if accepted:
            self.say(MAV_SEVERITY_NOTICE, "NF: autopilot took the heading")
        else:
            self.say(MAV_SEVERITY_ERROR, "NF: autopilot did not take the heading")
        log.info("acceptance %s", detail)
        self.on_confirmed(accepted, detail)

    def autopilot_rebooted(self, now: float) -> None:
        self.ekf_has_our_yaw = False
        if self.carried is not None:
            self.confirm = _Confirm(now)

    # ---- EKF3 yaw reset -----------------------------------------------------------------------
    def _start_yaw_reset(self, now: float) -> None:
        self._source_set(2)
        self._switch_back_at_s = now + SOURCE_SWITCH_HOLD_S
        self.say(MAV_SEVERITY_INFO, "NF: EKF source set 2 (yaw None) to reset yaw")

    def _source_set(self, source_set: int) -> None:
        v = self.vehicle
        self.link.send(self.mav.command_long_encode(v.sysid, v.compid or 1, MAV_CMD_SET_EKF_SOURCE_SET, 0, source_set, 0, 0, 0, 0, 0, 0))
