"""Expected fatality rate of a flight along a path (Sedov, Polishchuk and Bulusu, Eq. 1–2).

A drone that fails at a uniformly random point of a path of length L hits the part of the
impact strip (half-width r) around the failure point: a 2r-long piece of the strip, so it
exposes on average ``N_exp = 2·N_tot·r / L`` of the ``N_tot`` people under the strip (Eq. 1).
With a probability of fatality P for a person hit and a mean time between failures MTBF, the
expected number of fatalities per flight hour is ``EFR = N_exp·P / MTBF`` (Eq. 2).

Defaults: ``P = 1`` (every person hit dies: the upper bound the paper's comparison needs, and
the value to refine with :mod:`skyrisk.models.fatality` once an impact energy is known), and
``MTBF = 1000 h``, the reciprocal of the crash rate 1e-3 per flight hour of small personal
vehicles in Su, Xu and Inalhan (2022), Section III-C-1.

References
----------
.. [1] Sedov, L., Polishchuk, V., Bulusu, V. "Ground risk vs. efficiency in urban drone
   operations", Eq. 1–2.
.. [2] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
"""

from __future__ import annotations

import numpy as np

from skyrisk.validate import finite_scalar, positive_scalar

__all__ = ["DEFAULT_FATALITY_PROBABILITY", "DEFAULT_MTBF_HOURS", "exposed_per_crash", "expected_fatality_rate"]

DEFAULT_FATALITY_PROBABILITY = 1.0
"""Probability that a person hit by the falling drone dies [-] (upper bound)."""

DEFAULT_MTBF_HOURS = 1000.0
"""Mean time between failures [h]: 1 / (1e-3 crashes per flight hour), Su et al. 2022 III-C-1."""


def exposed_per_crash(people: float, impact_radius: float, path_length: float) -> float:
    """Expected people exposed by one crash at a uniform random point, ``2·N·r / L`` (Eq. 1 in [1]).

    Parameters
    ----------
    people : float
        People under the impact strip of the path, N_tot [persons], ≥ 0.
    impact_radius : float
        Impact half-width r [m], > 0.
    path_length : float
        Path length L [m], > 0.

    Returns
    -------
    float
        N_exp [persons]: ``2·N·r / L``, and N for a path shorter than 2r (the piece of strip a
        crash exposes is then the whole strip; Eq. 1 would expose more people than there are).
    """
    people = finite_scalar("people", people)
    if people < 0:
        raise ValueError(f"people must be ≥ 0, got {people!r}")
    r = positive_scalar("impact_radius", impact_radius, "m")
    length = positive_scalar("path_length", path_length, "m")
    # The 2r-long piece of strip a crash exposes cannot be longer than the path's own strip:
    # below L = 2r all of it is exposed (Eq. 1 alone gave a 1 mm path 1.3e5 per flight hour).
    return people * min(1.0, 2.0 * r / length)


def expected_fatality_rate(
    people: float,
    impact_radius: float,
    path_length: float,
    fatality_probability: float = DEFAULT_FATALITY_PROBABILITY,
    mtbf_hours: float = DEFAULT_MTBF_HOURS,
) -> float:
    """Expected fatalities per flight hour, ``EFR = N_exp·P / MTBF`` (Eq. 2 in [1]).

    Parameters
    ----------
    people : float
        People under the impact strip, N_tot [persons].
    impact_radius : float
        Impact half-width r [m].
    path_length : float
        Path length L [m].
    fatality_probability : float, default 1.0
        P, probability that a person hit dies [-], in [0, 1].
    mtbf_hours : float, default 1000
        Mean time between failures [h], > 0.

    Returns
    -------
    float
        EFR [fatalities per flight hour].
    """
    p = finite_scalar("fatality_probability", fatality_probability)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"fatality_probability must lie in [0, 1], got {fatality_probability!r}")
    mtbf = positive_scalar("mtbf_hours", mtbf_hours, "h")
    return float(np.float64(exposed_per_crash(people, impact_radius, path_length)) * p / mtbf)
