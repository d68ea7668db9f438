"""The carousel estimator (carousel.py, carousel_method.py) on known-truth legs (carousel_synth.py)."""

import warnings
from dataclasses import replace

import numpy as np
import pytest

from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import IDENTITY_ACCEL_MODEL
from companion.northfinding.carousel import summarise_leg
from companion.northfinding.circular import wrap_180
from companion.northfinding.dwell_stats import summarise_dwells
from companion.northfinding.methods import estimate_heading
from carousel_synth import CarouselTruth, carousel_legs

QUIET = CarouselTruth(white_dps_rthz=2e-5, floor_dps=0.0, laps=3, legs_per_lap=8, tempco_dps_per_c=0.0)


def _estimate(legs, tr: CarouselTruth, method="kalman", g=None):
    sensors = {"gyro_g_sensitivity_dps_per_g": tr.g_sensitivity_dps_per_g if g is None else g}
    stats = summarise_dwells(legs, IDENTITY_ACCEL_MODEL) if legs and not hasattr(legs[0], "carousel") else legs
    return estimate_heading(method, stats, tr.latitude_deg, IDENTITY_ACCEL_MODEL, sensors=sensors)


@pytest.mark.parametrize("heading", [0.5, 101.25, 230.0, 359.5])
def test_near_noise_free_legs_give_the_truth_with_tilt_g_sensitivity_and_direction_bias(heading):
    tr = replace(QUIET, heading_deg=heading)
    r = _estimate(carousel_legs(tr), tr)
    assert abs(wrap_180(r.heading_deg - heading)) < 0.1
    assert r.quality == "ok" and r.sigma_deg < 0.1
    assert len(r.heading_after_lap_deg) == 3


def test_the_vertical_earth_rate_leak_of_the_tilt_is_removed():
    """At 60 deg N a 3 deg tilt leaks V sin(tilt), 0.1 A, turning with the yaw like the signal."""
    tr = replace(QUIET, latitude_deg=60.0, g_sensitivity_dps_per_g=0.0, lap_tilts_deg=((3.0, 0.0), (0.0, 3.0), (-3.0, 0.0)))
    r = _estimate(carousel_legs(tr), tr)
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 0.05


def test_the_paper_method_refuses_a_carousel_recording_naming_why():
    with pytest.raises(MethodInputError, match="while the yaw stage turned"):
        _estimate(carousel_legs(replace(QUIET, laps=1)), QUIET, method="paper")


def test_a_leg_is_kept_as_chunk_statistics_whose_size_does_not_grow_with_its_samples():
    short = carousel_legs(replace(QUIET, laps=1, legs_per_lap=1, turns_per_leg=3.0))[0]
    dense = carousel_legs(replace(QUIET, laps=1, legs_per_lap=1, turns_per_leg=3.0, sample_rate_hz=200.0))[0]
    a, b = summarise_leg(short, IDENTITY_ACCEL_MODEL), summarise_leg(dense, IDENTITY_ACCEL_MODEL)
    assert len(a.chunks) == len(b.chunks) == 3
    assert a.chunks[0].cross.shape == b.chunks[0].cross.shape
    assert summarise_dwells([short], IDENTITY_ACCEL_MODEL)[0].carousel is not None


def test_a_still_dwell_is_not_a_leg():
    d = carousel_legs(replace(QUIET, laps=1, legs_per_lap=1))[0]
    with pytest.raises(MethodInputError, match="still dwell"):
        summarise_leg(replace(d, yaw_track_deg=None), IDENTITY_ACCEL_MODEL)


def test_flicker_at_the_rotation_frequency_is_measured_and_widens_the_sigma():
    """At 2 rpm the ICM-42688-P-like flicker (5 deg/h floor) is well above its white noise at the
    rotation frequency: the chunks' scatter says so and the sigma carries it."""
    tr = CarouselTruth(rate_rpm=2.0, laps=2, legs_per_lap=12, floor_dps=5.0 / 3600.0, g_sensitivity_dps_per_g=0.0, seed=4)
    def factor(r):
        return float(r.notes[0].split("rotation frequency ")[1].split("x")[0])

    r = _estimate(carousel_legs(tr), tr)
    white = _estimate(carousel_legs(replace(tr, floor_dps=0.0)), tr)
    assert factor(r) > 1.25 * factor(white)
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 3.0 * r.sigma_deg


@pytest.mark.slow
def test_errors_stay_within_their_sigma_on_a_consumer_gyro():
    z = []
    for seed in range(1, 9):
        tr = CarouselTruth(seed=seed, laps=3, legs_per_lap=30)
        r = _estimate(carousel_legs(tr), tr)
        assert r.usable
        z.append(wrap_180(r.heading_deg - tr.heading_deg) / r.sigma_deg)
    assert np.max(np.abs(z)) < 4.0
    assert 0.4 < np.std(z) < 1.6


def test_a_speed_ripple_through_the_cross_axis_coupling_is_removed_on_the_z_gyro():
    """The ripple's rate reaches x and y through the coupling as c x gz: the chunk's regressor on the chip's
    own z gyro takes it (before it: 0.83 deg off, degraded with sigma 78 deg)."""
    tr = replace(QUIET, speed_ripple=0.01, cross_axis=0.05, legs_per_lap=16, g_sensitivity_dps_per_g=0.0)
    r = _estimate(carousel_legs(tr), tr)
    assert r.quality == "ok"
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 0.05 and r.sigma_deg < 0.05


def test_an_error_that_flips_with_the_direction_is_found_and_degrades(monkeypatch):
    """The direction check, on an error the model does not take: the same ripple with the z-gyro regressor off."""
    monkeypatch.setattr("companion.northfinding.carousel.TABLE_RATE_REGRESSOR", False)
    tr = replace(QUIET, speed_ripple=0.01, cross_axis=0.05, legs_per_lap=16, g_sensitivity_dps_per_g=0.0)
    r = _estimate(carousel_legs(tr), tr)
    assert r.quality == "degraded"
    assert any("clockwise and counter-clockwise legs disagree" in s for s in r.quality_reasons)
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 2.0 * r.sigma_deg


def test_a_disturbed_leg_is_left_out_and_named():
    tr = replace(QUIET, white_dps_rthz=2.8e-3, legs_per_lap=8)
    legs = carousel_legs(tr)
    bumped = legs[5]
    rng = np.random.default_rng(0)
    legs[5] = bumped.with_samples(gyro_dps=bumped.gyro_dps + rng.normal(0.0, 1.0, bumped.gyro_dps.shape))
    r = _estimate(legs, tr)
    missing = r.positions_missing
    assert [(p.lap, p.position) for p in missing] == [(legs[5].lap, legs[5].position)]
    assert "disturbed" in missing[0].missing_reason


def test_a_g_sensitivity_the_prior_does_not_cover_makes_the_laps_disagree_and_is_not_ok():
    """A prior of 0 (the figure wrong) while the unit has 0.05 deg/s/g: the tilt changes between laps move
    each lap's estimate, and the lap-consistency test refuses an ok."""
    tr = replace(QUIET, white_dps_rthz=1e-3, legs_per_lap=12)
    r = _estimate(carousel_legs(tr), tr, g=0.0)
    assert r.quality != "ok"
    assert any("residuals" in s for s in r.quality_reasons)


def _array(legs, chips, seed, sd_dps, broken=None):
    """Each leg with `chips` chips: the leg's (quiet) signal plus each chip's own white noise; chip
    `broken` reads out of range."""
    rng = np.random.default_rng(seed)
    out = []
    for d in legs:
        arr = d.gyro_dps[:, None, :] + rng.normal(0.0, sd_dps, (d.n_samples, chips, 3))
        if broken is not None:
            arr[:, broken, :2] = 5000.0
        block = replace(d.block, gyro_dps=arr[:, 0, :].copy(), array_gyro_dps=arr, array_temp_c=np.repeat(d.temp_c[:, None], chips, axis=1))
        out.append(replace(d, block=block))
    return out


def test_an_array_of_independent_chips_divides_the_sigma_and_a_broken_chip_is_left_out_and_named():
    tr = replace(QUIET, legs_per_lap=12, g_sensitivity_dps_per_g=0.01)
    legs = carousel_legs(tr)
    one = _estimate(_array(legs, 1, 3, 0.02), tr)
    four = _estimate(_array(legs, 4, 3, 0.02), tr)
    assert 0.4 < four.sigma_deg / one.sigma_deg < 0.65
    assert abs(wrap_180(four.heading_deg - tr.heading_deg)) < 4.0 * four.sigma_deg
    broken = _estimate(_array(legs, 4, 3, 0.02, broken=2), tr)
    assert any("chip 2" in n and "left out" in n for n in broken.notes)
    assert broken.sigma_deg > four.sigma_deg


def test_chips_that_share_their_noise_are_not_counted_as_independent():
    tr = replace(QUIET, legs_per_lap=12, white_dps_rthz=2.8e-3, g_sensitivity_dps_per_g=0.01)
    legs = carousel_legs(tr)
    one = _estimate(legs, tr)
    shared = _estimate(_array(legs, 4, 3, 1e-4), tr)
    assert shared.sigma_deg > 0.9 * one.sigma_deg
    assert any("correlate" in n for n in shared.notes)


def test_a_one_way_carousel_is_not_biased_by_the_rows_timing():
    """A slip ring (every leg one way): nothing cancels an error that flips with the direction, so the
    half-sample timing of a v2 row (0.6 deg at 10 rpm and 50 Hz) must be taken out, not averaged out."""
    tr = replace(QUIET, legs_per_direction=1000, g_sensitivity_dps_per_g=0.0)
    r = _estimate(carousel_legs(tr), tr)
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 0.05
    assert any("turned one way only" in n for n in r.notes)


def _frozen_from(legs, first: int, axis: int = 0):
    """The legs with gyro `axis` frozen at its first value of leg `first` from there on (issue 27: a gyro
    whose output stops part-way through a carousel recording)."""
    value = float(legs[first].gyro_dps[0, axis])
    out = list(legs[:first])
    for d in legs[first:]:
        g = d.gyro_dps.copy()
        g[:, axis] = value
        out.append(d.with_samples(gyro_dps=g))
    return out


def test_a_gyro_frozen_part_way_through_a_carousel_has_its_legs_left_out_and_named():
    tr = replace(QUIET, white_dps_rthz=2.8e-3, legs_per_lap=8)
    legs = carousel_legs(tr)
    first = len(legs) // 2
    r = _estimate(_frozen_from(legs, first), tr)
    missing = r.positions_missing
    assert [(p.lap, p.position) for p in missing] == [(d.lap, d.position) for d in legs[first:]]
    assert all("gyro x stuck" in p.missing_reason for p in missing)
    clean = _estimate(legs[:first], tr)
    assert r.heading_deg == pytest.approx(clean.heading_deg, abs=1e-9)


def test_an_array_chip_stuck_in_every_leg_is_left_out_and_named_and_the_others_give_the_heading():
    tr = replace(QUIET, legs_per_lap=12, g_sensitivity_dps_per_g=0.01)
    legs = _array(carousel_legs(tr), 2, 3, 0.02)
    stuck = []
    for d in legs:
        arr = d.block.array_gyro_dps.copy()
        arr[:, 1, 0] = 0.1
        stuck.append(replace(d, block=replace(d.block, array_gyro_dps=arr)))
    r = _estimate(stuck, tr)
    assert r.quality == "ok"
    assert f"gyro chip 1 left out of {len(legs)} of {len(legs)} legs" in " ".join(r.notes)
    assert "gyro x stuck" in " ".join(r.notes)
    assert abs(wrap_180(r.heading_deg - tr.heading_deg)) < 4.0 * r.sigma_deg


def test_an_array_chip_with_an_impossible_temperature_in_a_leg_is_left_out_of_it_and_named():
    tr = replace(QUIET, legs_per_lap=12, g_sensitivity_dps_per_g=0.01)
    legs = _array(carousel_legs(tr), 2, 3, 0.02)
    clean = _estimate(legs, tr)
    temp = legs[3].block.array_temp_c.copy()
    temp[5, 1] = 1e308
    legs[3] = replace(legs[3], block=replace(legs[3].block, array_temp_c=temp))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = _estimate(legs, tr)
    assert r.quality == "ok"
    assert f"gyro chip 1 left out of 1 of {len(legs)} legs (first lap {legs[3].lap} leg {legs[3].position}: temperature temp1_c" in " ".join(r.notes)
    assert abs(wrap_180(r.heading_deg - clean.heading_deg)) < clean.sigma_deg
