"""Whether the exact frontier fits the panel: an estimate made early in the search itself.

The exact search (:func:`skyrisk.routing.exact.exact_frontier`) reports, every million labels or
so, how many labels it holds and how much of the length range between the shortest route and
the least-exposed one its front has done (by people first, the default, from the least-exposed
end: the hull's length at the front's people). :class:`ExactGate` watches those reports: once the
search holds at least :data:`ESTIMATE_AFTER` labels, ``labels / fraction`` estimates what the
whole would need; beyond :data:`ESTIMATE_MARGIN` × the panel's guard it stops the search
(:class:`ExactOutOfReach`) within seconds instead of letting it run for a minute into the guard,
and the panel shows the lower hull with what to do instead ("exact around the selected route",
or the certified cover).

The estimate is coarse, and the margin is set from measurements (labels at the first report,
the fraction then, the labels of the whole; this machine, the panel's guard of 6 M labels,
2026-12-22):

======================  ======  ========================  ==================  =======================
instance                order   first report              labels / fraction   whole search
======================  ======  ========================  ==================  =======================
synthetic city (demo)   people  1.67 M labels at 9.8 %    17.1 M              > 12 M (43 M estimated
                                                                              at 11 M labels)
synthetic city (demo)   length  1.91 M labels at 1.7 %    112 M               > 70 M (never ends)
norrkoping, r 300 m     people  1.06 M labels at 49.8 %   2.1 M               2.27 M (done, 3.1 s)
norrkoping, r 300 m     length  0.66 M labels at 15.2 %   4.4 M               9.13 M (the guard)
Norrköping B2, r 300 m  people  1.08 M labels at 89.3 %   1.2 M               1.32 M (done, 2.3 s)
Norrköping B2, r 300 m  length  1.30 M labels at 13.1 %   9.9 M               4.94 M (done, 5.4 s)
norrkoping, r 120 m     people  —                         —                   0.30 M (done)
norrkoping, r 120 m     length  0.45 M labels at 45.3 %   1.0 M               0.59 M (done)
small ones              both    —                         —                   done before a report
======================  ======  ========================  ==================  =======================

(B2 is benchmarks/pareto.py's instance: start and goal 6 km west and east of Norrköping's densest
cell, σ 500 m; the norrkoping scenario has the paper's start and goal.) An early estimate may be
low (the front slows down as the search goes on: by people first the demo's estimate grows from
17 M to 43 M) or high (by length first B2's is twice its need). The margin is 2: a search
estimated under two guards runs on, and may still stop at the guard with the message it always
had; one estimated beyond stops early (the demo, at its first report, in about 2.5 s). No search
that fits the guard in these measurements is stopped, by either order.
"""

from __future__ import annotations

import math
import re

__all__ = ["ESTIMATE_AFTER", "ESTIMATE_MARGIN", "ExactGate", "ExactOutOfReach", "labels_in_progress"]

ESTIMATE_AFTER = 400_000
"""Labels the search must hold before its estimate is trusted."""

ESTIMATE_MARGIN = 2.0
"""The estimate may exceed the guard by this factor before the search is stopped."""

_LABELS = re.compile(r"([\d,]+) labels")


def labels_in_progress(text: str) -> int | None:
    """The label count in an exact search's progress text ("… 1,234,567 labels …"), or None."""
    found = _LABELS.search(str(text))
    return int(found.group(1).replace(",", "")) if found else None


class ExactOutOfReach(Exception):
    """The exact search was stopped early: its estimate exceeds :data:`ESTIMATE_MARGIN` guards.

    Attributes: ``labels`` (held when stopped), ``fraction`` (of the length range covered),
    ``estimate`` (labels the whole would need, ``labels / fraction``), ``limit`` (the guard).
    """

    def __init__(self, labels: int, fraction: float, estimate: float, limit: int):
        self.labels, self.fraction, self.estimate, self.limit = labels, fraction, estimate, limit
        super().__init__(f"the exact search would need about {estimate / 1e6:,.0f} M labels, more than the "
                         f"{limit / 1e6:,.0f} M allowed (after {labels:,} labels it had covered "
                         f"{100 * fraction:.1f} % of the lengths)")

    @property
    def words(self) -> str:
        """The same in plain words for the panel's message."""
        times = self.estimate / self.limit
        return (f"the exact set of routes is too large to compute here (it would need about {times:,.0f} times "
                "the memory the panel allows)")


class ExactGate:
    """A progress callback for the exact search that stops it when its estimate is out of reach.

    ``ExactGate(limit, progress)(fraction, text)`` passes the report on to ``progress`` (its
    answer, True to cancel, is returned) after checking it: it raises :class:`ExactOutOfReach`
    when the text holds ≥ :data:`ESTIMATE_AFTER` labels and ``labels / fraction`` exceeds
    :data:`ESTIMATE_MARGIN` × ``limit``.
    """

    def __init__(self, limit: int, progress=None):
        self.limit, self.progress = int(limit), progress

    def estimate(self, fraction, text) -> tuple[int, float] | None:
        """(labels, estimated labels of the whole) of a report, or None when it tells nothing yet."""
        labels = labels_in_progress(text)
        if labels is None or labels < ESTIMATE_AFTER or fraction is None or fraction >= 1.0:
            return None
        return labels, (labels / fraction if fraction > 0 else math.inf)

    def __call__(self, fraction, text) -> bool:
        found = self.estimate(fraction, text)
        if found is not None and found[1] > ESTIMATE_MARGIN * self.limit:
            raise ExactOutOfReach(found[0], float(fraction), found[1], self.limit)
        return bool(self.progress(fraction, text)) if self.progress is not None else False
