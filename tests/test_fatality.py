"""Probability of fatality, Su et al. (2022) Eq. 3 / Dalamagkidis et al. (2008), by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.models import DALAMAGKIDIS_2008, FATALITY_MODELS, fatality_probability

ALPHA, BETA = 1e6, 100.0


def test_coefficients():
    assert DALAMAGKIDIS_2008 == {"alpha": ALPHA, "beta": BETA}
    assert FATALITY_MODELS == ("dalamagkidis", "su2022_printed")


@pytest.mark.parametrize("e", [1.0, 50.0, 100.0, 597.0, 1e4, 1e6, 3e7])
@pytest.mark.parametrize("c", [0.1, 0.25, 0.5, 0.75, 1.0])
def test_both_forms_by_hand(e, c):
    cited = 1 / (1 + math.sqrt(ALPHA / BETA) * (BETA / e) ** (1 / (4 * c)))
    printed = 1 / (1 + math.sqrt((ALPHA / BETA) * (BETA / e) ** (1 / (4 * c))))
    assert fatality_probability(e, c) == pytest.approx(cited, rel=1e-12)
    assert fatality_probability(e, c, model="su2022_printed") == pytest.approx(printed, rel=1e-12)


def test_fifty_percent_at_alpha_only_in_the_cited_form():
    # α is defined as the energy of 50 % fatality at c = 0.5: true of the cited form only
    assert fatality_probability(ALPHA, 0.5) == pytest.approx(0.5, abs=1e-12)
    printed = fatality_probability(ALPHA, 0.5, model="su2022_printed")
    assert printed == pytest.approx(1 / (1 + (ALPHA / BETA) ** 0.25), rel=1e-12)  # = 1/11
    assert printed == pytest.approx(1 / 11, rel=1e-12)
    assert abs(printed - 0.5) > 0.4
    # other α, β: the cited form still puts 50 % at α
    assert fatality_probability(34e3, 0.5, alpha=34e3, beta=34.0) == pytest.approx(0.5, abs=1e-12)


def test_paper_drone_at_50m():
    # E = 597.0 J from skyrisk.models.impact for Table III's drone at 50 m (tests/test_descent.py)
    assert fatality_probability(597.0136, 0.5) == pytest.approx(0.02385, abs=1e-5)


@pytest.mark.parametrize("model", FATALITY_MODELS)
def test_limits_and_monotone_in_energy(model):
    assert fatality_probability(0.0, 0.5, model) == 0.0
    assert fatality_probability(1e-12, 0.5, model) < 1e-5  # the printed form decays as E^(1/(8c))
    assert fatality_probability(1e30, 0.5, model) == pytest.approx(1.0, abs=1e-4)
    assert fatality_probability(1e300, 0.5, model) == pytest.approx(1.0, abs=1e-12)
    e = np.logspace(-3, 12, 400)
    for c in (0.05, 0.5, 1.0):
        p = fatality_probability(e, c, model)
        assert np.all(np.diff(p) >= 0) and np.all((p >= 0) & (p <= 1))
        assert np.all(np.diff(p)[(p[1:] > 1e-12) & (p[1:] < 1 - 1e-12)] > 0)  # strictly where not saturated


def test_shelter_effect_and_crossing_at_beta():
    c = np.linspace(0.05, 1.0, 20)
    above = fatality_probability(1e4, c)
    assert np.all(np.diff(above) < 0)  # above β more shelter (larger c) means a lower P
    below = fatality_probability(30.0, c)
    assert np.all(np.diff(below) > 0)  # below β the curves cross: the artefact the docstring names
    at_beta = fatality_probability(BETA, c)
    np.testing.assert_allclose(at_beta, 1 / (1 + math.sqrt(ALPHA / BETA)), rtol=1e-12)
    # c → 0: a step at β
    assert fatality_probability(BETA * 2, 0.01) > 0.99999
    assert fatality_probability(BETA / 2, 0.01) < 1e-9


def test_zero_below_beta():
    e = np.array([0.0, 50.0, 100.0, 100.0001, 1e4])
    p = fatality_probability(e, 0.5, zero_below_beta=True)
    np.testing.assert_array_equal(p[:3], 0.0)
    np.testing.assert_allclose(p[3:], fatality_probability(e[3:], 0.5))
    assert fatality_probability(50.0, 0.5) > 0.0  # the default keeps the formula below β


def test_vectorised_and_broadcast():
    e = np.array([10.0, 1e3, 1e5, 1e7])
    c = np.array([[0.2], [0.5], [1.0]])
    p = fatality_probability(e, c)
    assert p.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert p[i, j] == pytest.approx(fatality_probability(float(e[j]), float(c[i, 0])), rel=1e-14)
    assert isinstance(fatality_probability(1e3, 0.5), float)
    assert fatality_probability([1e3], 0.5).shape == (1,)
    # small c with small or large E: (β/E)^(1/(4c)) is formed in logs, no overflow or warning
    with np.errstate(all="raise"):
        assert 0.0 < fatality_probability(1e-3, 0.01) < 1e-100
        assert fatality_probability(1e9, 0.001) == 1.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"impact_energy": -1.0, "shelter_factor": 0.5}, "impact_energy must be finite and ≥ 0 J; got -1.0"),
        ({"impact_energy": float("nan"), "shelter_factor": 0.5}, "impact_energy"),
        ({"impact_energy": float("inf"), "shelter_factor": 0.5}, "impact_energy"),
        ({"impact_energy": [1.0, -2.0], "shelter_factor": 0.5}, r"impact_energy .*first bad value -2.0"),
        ({"impact_energy": 10.0, "shelter_factor": 0.0}, r"shelter_factor must be in \(0, 1\]; got 0.0"),
        ({"impact_energy": 10.0, "shelter_factor": 1.5}, "shelter_factor"),
        ({"impact_energy": 10.0, "shelter_factor": "high"}, "shelter_factor must be a finite number"),
        ({"impact_energy": 10.0, "shelter_factor": 0.5, "model": "cited"}, "model must be one of 'dalamagkidis', 'su2022_printed'"),
        ({"impact_energy": 10.0, "shelter_factor": 0.5, "alpha": 0.0}, "alpha"),
        ({"impact_energy": 10.0, "shelter_factor": 0.5, "beta": -1.0}, "beta"),
    ],
)
def test_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fatality_probability(**kwargs)
