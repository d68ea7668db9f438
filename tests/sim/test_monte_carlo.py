import numpy as np

from companion.northfinding.circular import wrap_180
from companion.northfinding.earth_rate import horizontal_earth_rate_dps
from companion.northfinding.phase_fit import lap_initial_azimuth
from companion.procedure.schedule import paper_schedule
from sim.monte_carlo import MonteCarloSpec, monte_carlo_paper
from sim.scenario import SimScenario


def test_ideal_runs_give_exactly_the_fit_bias_at_every_k():
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=101.25, profile="ideal", seed=0, sample_rate_hz=20.0)
    errors, lap_s = monte_carlo_paper(MonteCarloSpec(sc, laps=2, runs=2, schedule=paper_schedule(2.0)), processes=1)
    a = horizontal_earth_rate_dps(35.26)
    yaw = np.arange(17) * 22.5
    bias = wrap_180(lap_initial_azimuth(np.arange(17), yaw, 0.6 * a * np.cos(np.radians(yaw + 101.25)), a).azimuth_deg - 101.25)
    np.testing.assert_allclose(errors, bias, atol=0.05)
    assert errors.shape == (2, 2) and lap_s > 17 * 2.0


def test_a_run_without_any_estimate_counts_as_no_estimate_not_a_crash():
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=30.0, profile="paper-mpu9250", seed=0, sample_rate_hz=20.0)
    errors, _ = monte_carlo_paper(MonteCarloSpec(sc, laps=1, runs=2, schedule=paper_schedule(1.0)), processes=1)
    assert errors.shape == (2, 1)


def test_runs_are_independent_and_reproducible():
    sc = SimScenario(latitude_deg=35.26, true_heading_deg=30.0, profile="tactical-mems", seed=0, sample_rate_hz=20.0)
    spec = MonteCarloSpec(sc, laps=1, runs=3, schedule=paper_schedule(5.0))
    e1, _ = monte_carlo_paper(spec, processes=1)
    e2, _ = monte_carlo_paper(spec, processes=2)
    np.testing.assert_allclose(e1, e2)
    assert len(set(np.round(e1[:, 0], 6))) == 3
