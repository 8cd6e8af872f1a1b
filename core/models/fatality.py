"""Probability that a person hit by a falling vehicle dies, from the impact energy and shelter.

Su, Xu and Inalhan [1] Eq. 3 takes the model of Dalamagkidis et al. [2]:

    P(E, c) = 1 / (1 + sqrt(α/β) · (β/E)^(1/(4c)))                         ("dalamagkidis")

with the impact kinetic energy E [J] (from :mod:`skyrisk.models.impact`), the shelter factor
c ∈ (0, 1] and the coefficients of :data:`DALAMAGKIDIS_2008`: α = 1e6 J, the impact energy
that kills with probability 50 % when c = 0.5, and β = 100 J, the energy above which an
unsheltered person is killed (the curve tends to a step at β as c → 0).

The equation as printed in [1] puts the square root over both factors,

    P(E, c) = 1 / (1 + sqrt((α/β) · (β/E)^(1/(4c))))                      ("su2022_printed")

It is selectable, but the cited form is the default because it is the one consistent with α's
definition: at E = α and c = 0.5 the cited form gives ``sqrt(α/β)·(β/α)^(1/2) = 1``, P = ½
exactly, while the printed one gives ``(α/β)^(1/4) = 10``, P = 1/11 ≈ 9.1 %.

Behaviour of the cited form (checked in ``tests/test_fatality.py``):

* E → 0 gives P → 0 (E = 0 is exactly 0); E → ∞ gives P → 1; P increases with E.
* At E = β, P = 1 / (1 + sqrt(α/β)) ≈ 0.99 % whatever c is: every curve passes there.
* Above β, more shelter (larger c) lowers P; below β it raises it slightly (the curves cross
  at β), an artefact of the functional form, which is why β is read as a threshold.
* By default the formula is used for every E (continuous; conservative below β, where it gives
  less than 1 %). ``zero_below_beta=True`` takes the threshold reading instead: P = 0 for
  E ≤ β.

The shelter factors and population-density weights of the functional zones (Tables I–II of
[1]) are not here: they live with the zones model, which passes c to
:func:`fatality_probability`.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 3.
.. [2] Dalamagkidis, K., Valavanis, K. P., Piegl, L. A. "On unmanned aircraft systems issues,
   challenges and operational restrictions preventing integration into the National Airspace
   System", Progress in Aerospace Sciences 44 (2008), doi:10.1016/j.paerosci.2008.08.001.
"""

from __future__ import annotations

import numpy as np

from skyrisk.validate import choice, positive_scalar

__all__ = ["DALAMAGKIDIS_2008", "FATALITY_MODELS", "fatality_probability"]

DALAMAGKIDIS_2008 = {"alpha": 1e6, "beta": 100.0}
"""Coefficients of the fatality model of Dalamagkidis et al. (2008), used by [1] Eq. 3.

``alpha`` [J]: impact energy with a 50 % probability of fatality at shelter factor 0.5.
``beta`` [J]: impact energy needed to cause a fatality as the shelter factor goes to 0.
"""

FATALITY_MODELS = ("dalamagkidis", "su2022_printed")
"""Forms of [1] Eq. 3: the cited Dalamagkidis form (default) and the form as printed in [1]."""


def _array(name: str, value, *, low: float, low_open: bool, high: float | None = None, valid: str):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number or array of numbers, got {value!r}") from None
    bad = ~np.isfinite(arr) | ((arr <= low) if low_open else (arr < low))
    if high is not None:
        bad |= arr > high
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        where = "" if arr.ndim == 0 else f" ({int(bad.sum())} of {arr.size} values), first bad value"
        raise ValueError(f"{name} must be {valid}; got{where} {first!r}")
    return arr


def fatality_probability(
    impact_energy,
    shelter_factor,
    model: str = "dalamagkidis",
    *,
    alpha: float = DALAMAGKIDIS_2008["alpha"],
    beta: float = DALAMAGKIDIS_2008["beta"],
    zero_below_beta: bool = False,
):
    """Probability of fatality of a person hit with energy E under shelter c ([1], Eq. 3).

    ``"dalamagkidis"`` (default): ``1 / (1 + sqrt(α/β)·(β/E)^(1/(4c)))``, the form of [2]
    that [1] cites; ``"su2022_printed"``: ``1 / (1 + sqrt((α/β)·(β/E)^(1/(4c))))``, the form as
    printed in [1]. See the module docstring for why the first is the default.

    Parameters
    ----------
    impact_energy : float or array_like
        Impact kinetic energy E [J], finite and ≥ 0 (E = 0 gives P = 0).
    shelter_factor : float or array_like
        Shelter factor c [-], in (0, 1]; broadcast with ``impact_energy``.
    model : str, default "dalamagkidis"
        One of :data:`FATALITY_MODELS`.
    alpha : float, default 1e6
        α [J], > 0: energy of 50 % fatality at c = 0.5 (in the cited form).
    beta : float, default 100
        β [J], > 0: fatality threshold energy as c → 0.
    zero_below_beta : bool, default False
        If true, P = 0 wherever E ≤ β (the threshold reading of β); otherwise the formula is
        used for every E.

    Returns
    -------
    float or ndarray
        P [-], in [0, 1]: a float when both inputs are scalars.

    Raises
    ------
    ValueError
        On a negative or non-finite energy, a shelter factor outside (0, 1], an unknown model or
        a non-positive α or β.
    """
    choice("model", model, FATALITY_MODELS)
    e = _array("impact_energy", impact_energy, low=0.0, low_open=False, valid="finite and ≥ 0 J")
    c = _array("shelter_factor", shelter_factor, low=0.0, low_open=True, high=1.0, valid="in (0, 1]")
    alpha = positive_scalar("alpha", alpha, "J")
    beta = positive_scalar("beta", beta, "J")
    e, c = np.broadcast_arrays(e, c)
    positive = e > 0.0
    safe_e = np.where(positive, e, beta)  # placeholder where E = 0, overwritten below
    # log of (β/E)^(1/(4c)), so that large exponents (small c) do not overflow before the sum
    log_term = np.log(beta / safe_e) / (4.0 * c)
    if model == "dalamagkidis":
        log_k = 0.5 * np.log(alpha / beta) + log_term
    else:
        log_k = 0.5 * (np.log(alpha / beta) + log_term)
    from scipy.special import expit  # here: the model's names load without scipy

    p = np.where(positive, expit(-log_k), 0.0)  # 1 / (1 + e^log_k), finite for any log_k
    if zero_below_beta:
        p = np.where(e <= beta, 0.0, p)
    return float(p) if p.ndim == 0 else p
