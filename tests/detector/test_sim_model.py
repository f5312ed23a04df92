"""The sim preset: the paper's recipe of densities, fitted where a simulated entrapment lies."""

from __future__ import annotations

import pytest

from detector import AUTHORS_WEIGHT, PAPER_MODEL, SIM_MODEL, Gaussian, HalfGaussian, get_model, sim_model


def test_the_sim_preset_is_built_from_the_fitted_densities_and_the_authors_weight():
    assert SIM_MODEL.diverged is sim_model.DIVERGED
    assert SIM_MODEL.consistent is sim_model.CONSISTENT
    assert SIM_MODEL.moving is sim_model.MOVING
    assert SIM_MODEL.stopped is sim_model.STOPPED
    assert SIM_MODEL.weight == AUTHORS_WEIGHT
    assert get_model("sim") is SIM_MODEL


def test_the_densities_follow_the_papers_recipe():
    # Gaussians for the diverged Q and the moving speed, half-Gaussians for the other two.
    assert isinstance(sim_model.DIVERGED, Gaussian) and isinstance(sim_model.MOVING, Gaussian)
    assert isinstance(sim_model.CONSISTENT, HalfGaussian) and isinstance(sim_model.STOPPED, HalfGaussian)


def test_a_stuck_simulated_rover_is_diverged_for_the_sim_model_but_not_for_the_papers():
    # The simulated drive holds the commanded 0.25 m/s when the wheels lose their load, so a
    # stuck rover's Q is about its odometry's speed; the moving speed peaks at the command.
    assert sim_model.DIVERGED.mean == pytest.approx(0.25, abs=0.03)
    assert sim_model.MOVING.mean == pytest.approx(0.25, abs=0.03)
    q_sim, _ = SIM_MODEL.likelihood_crossovers()
    q_paper, _ = PAPER_MODEL.likelihood_crossovers()
    assert q_sim < 0.24 < q_paper
    for model, diverged in ((SIM_MODEL, True), (PAPER_MODEL, False)):
        log_ratio = model.diverged.logpdf(0.24) - model.consistent.logpdf(0.24)
        assert (log_ratio > 0) == diverged
