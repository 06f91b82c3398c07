"""The frozen thesis car against table 6-4's five-speed column, and the fit that produced it."""

from __future__ import annotations

import pytest

from cvpst_gym.calibration import calibrate, residuals
from cvpst_gym.reproduce import consistency_checks, thesis_car


def test_configured_car_reproduces_the_five_speed_column_within_0_15_s():
    res = residuals(thesis_car())
    assert len(res) == 6
    for kmh, r in res.items():
        assert abs(r) <= 0.15, f"0-{kmh} km/h off by {r:+.3f} s"


def test_calibration_finds_the_configured_values():
    """Re-running the fit lands on the values frozen in configs/ (so they are a fit, not a guess)."""
    pt = thesis_car()
    fit = calibrate(pt)
    assert fit.rolling_model == pt.vehicle.rolling_model
    assert fit.frontal_area == pytest.approx(pt.vehicle.frontal_area, abs=0.0125)
    eta = pt.vehicle.final_drive_efficiency * pt.gearbox.efficiencies[0]
    assert fit.driveline_efficiency == pytest.approx(eta, abs=0.0025)
    assert fit.worst <= 0.15


def test_appendix_b_needs_more_wheel_power_than_the_engine_has():
    """At 100 km/h the thesis prints 2.00 m/s²; with the road load its five-speed column implies,
    that needs more wheel power than the engine makes at the redline, even at 100 % efficiency
    and the least possible mass factor (wheels only, 1.04)."""
    c = consistency_checks()
    assert c["wheel_power_needed_at_100_kmh_kw"] > c["engine_power_at_redline_kw"]
    # The stage-II jump implies a mass factor between "wheels only" and Gillespie at that ratio.
    assert 1.04 < c["stage_ii_implied_mass_factor"] < c["stage_ii_gillespie_mass_factor"]
