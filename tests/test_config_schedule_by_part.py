"""The default schedule follows the gyro part (procedure/schedule_by_part.py, config.py _schedule_name):
`procedure.schedule` not set gives the benchmark's choice for the configured part; explicit config wins."""

import pytest
import yaml

from companion.app.config import load_config
from companion.domain.exceptions import ConfigError
from companion.domain.shipped import shipped_config_dir
from companion.procedure.carousel import PULL_IN_HALF_STEPS_PER_S, CarouselSchedule, max_stage_rpm


def _write(tmp_path, base="sim.yaml", schedule=None, keep_noise=False, **simulation):
    data = yaml.safe_load((shipped_config_dir() / base).read_text())
    pr = data["procedure"]
    pr.pop("schedule")
    if schedule is not None:
        pr["schedule"] = schedule
    if not keep_noise:
        pr.pop("schedule_noise", None)
    data["simulation"].update(simulation)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("profile, name", [("icm42688p", "carousel"), ("adis16470", "carousel"), ("tactical-mems", "carousel"),
                                           ("datasheet-mpu9250", "ordered"), ("paper-mpu9250", "ordered")])
def test_the_simulated_units_profile_picks_the_schedule(tmp_path, profile, name):
    assert load_config(_write(tmp_path, profile=profile)).procedure.schedule.name == name


def test_the_default_carousel_turns_at_a_rate_the_stepper_starts_without_a_ramp(tmp_path):
    s = load_config(_write(tmp_path, profile="icm42688p")).procedure.schedule
    assert isinstance(s, CarouselSchedule) and s.rate_rpm == 8.0 < max_stage_rpm(PULL_IN_HALF_STEPS_PER_S)


@pytest.mark.parametrize("base, name", [("emulated-icm42688p.yaml", "carousel"), ("emulated-icm42688p-x4.yaml", "carousel"),
                                        ("emulated-adis16470.yaml", "carousel")])
def test_a_rigs_gyro_part_picks_the_schedule(tmp_path, base, name):
    assert load_config(_write(tmp_path, base=base)).procedure.schedule.name == name


def test_explicit_config_wins(tmp_path):
    assert load_config(_write(tmp_path, schedule="ordered", keep_noise=True, profile="icm42688p")).procedure.schedule.name == "ordered"
    assert load_config(_write(tmp_path, schedule="carousel", profile="datasheet-mpu9250")).procedure.schedule.name == "carousel"
    assert load_config(shipped_config_dir() / "sim.yaml").procedure.schedule.name == "ordered"  # the shipped default run: unchanged


def test_a_profile_without_a_row_must_set_the_schedule(tmp_path):
    with pytest.raises(ConfigError, match=r"procedure\.schedule: not set, and simulation\.profile ideal has no default schedule"):
        load_config(_write(tmp_path, profile="ideal"))


def test_schedule_noise_without_a_schedule_on_a_carousel_part_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"procedure\.schedule: not set, so simulation\.profile tactical-mems gives the carousel schedule, "
                                          r"but schedule_noise is the ordered schedule's"):
        load_config(_write(tmp_path, keep_noise=True))
