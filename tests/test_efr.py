"""Expected fatality rate, Sedov et al. Eq. 1–2, by hand."""

import pytest

from skyrisk.exposure import DEFAULT_MTBF_HOURS, expected_fatality_rate, exposed_per_crash


def test_eq1_by_hand():
    # 11,000 people under a 4,600 m strip of half-width 120 m: 2·11000·120/4600 = 573.9 per crash.
    assert exposed_per_crash(11_000, 120.0, 4_600.0) == pytest.approx(2 * 11_000 * 120 / 4_600)


def test_eq2_by_hand():
    n_exp = 2 * 500 * 50 / 1000
    assert expected_fatality_rate(500, 50, 1000, fatality_probability=0.3, mtbf_hours=200) == pytest.approx(n_exp * 0.3 / 200)
    assert expected_fatality_rate(500, 50, 1000) == pytest.approx(n_exp / DEFAULT_MTBF_HOURS)


@pytest.mark.parametrize(
    "args, message",
    [
        ((-1, 10, 100), "people must be ≥ 0"),
        ((1, 0, 100), "impact_radius"),
        ((1, 10, 0), "path_length"),
        ((1, 10, float("nan")), "path_length"),
    ],
)
def test_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        exposed_per_crash(*args)


def test_bad_probability_and_mtbf():
    with pytest.raises(ValueError, match="fatality_probability"):
        expected_fatality_rate(1, 1, 1, fatality_probability=1.5)
    with pytest.raises(ValueError, match="mtbf_hours"):
        expected_fatality_rate(1, 1, 1, mtbf_hours=0)


def test_a_path_shorter_than_the_exposed_piece_exposes_all_its_people():
    # Eq. 1 holds while the 2r piece fits in the path (L ≥ 2r); below, N_exp = N, so a 1 mm
    # path is no longer 1.3e5 fatalities per flight hour.
    assert exposed_per_crash(300.0, 50.0, 100.0) == pytest.approx(300.0)
    assert exposed_per_crash(300.0, 50.0, 99.0) == 300.0
    assert exposed_per_crash(300.0, 50.0, 1e-3) == 300.0
    assert exposed_per_crash(300.0, 50.0, 400.0) == pytest.approx(75.0)
    assert expected_fatality_rate(300.0, 50.0, 1e-3) == pytest.approx(300.0 / DEFAULT_MTBF_HOURS)
