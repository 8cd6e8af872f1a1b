"""The bi-objective label-setting kernel (BOA* with A*pex merging and weighted-sum cuts) in numba.
"""

from __future__ import annotations

import numba
import numpy as np

from skyrisk.routing._heap import heap_pop, heap_push

__all__ = []


STATUS_DONE = 0


_BUDGET = 1


STATUS_GROW = 2


_STAIR = 3


STATUS_MET = 4
"""The queue's least primary key reached ``stop_at``: the other search of a meeting pair covers the rest."""


A1, A2, R1, R2 = 0, 1, 2, 3
"""Columns of ``lab_c``, a label's costs: its apex (primary, secondary: length and people, or
people and length in a search by people first) and its representative's."""


V, PARENT, NEXT = 0, 1, 2
"""Columns of ``lab_l``, a label's links: its vertex, its parent label and its vertex's chain."""


@numba.njit(cache=True, inline="always")
def _first_above(xs, x):
    """First index i with xs[i] > x in an increasing array (len(xs) if none)."""
    lo, hi = 0, xs.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if xs[mid] > x:
            hi = mid
        else:
            lo = mid + 1
    return lo


@numba.njit(cache=True, inline="always")
def _count_above(xs, x):
    """How many entries of a decreasing array are > x."""
    lo, hi = 0, xs.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if xs[mid] > x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def _cut_off(f1, f2, g1, g2, v, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng, cover):
    """Whether every completion of a label is weakly dominated by the known hull routes.

    The non-dominated region of the hull routes p_0 … p_{n−1} (increasing length) is the union
    of the open boxes below their nadirs u_i = (l_{i+1}, w_i). A completion (l, w) of the label
    has l ≥ f1, w ≥ f2, and for every cut k, a_k·l + b_k·w ≥ a_k·g1 + b_k·g2 + C_k(v) with C_k
    the exact weighted-sum distance to the goal. A box cannot hold a completion if it lies
    beyond (f1, f2), or if the supremum of a_k·l + b_k·w over it is at most the cut; each box
    is judged by the cut along its nearest hull edge (``edge_k``; cut k's boxes are the
    contiguous range ``cut_rng[k]``, and ``rmq[k]`` is a sparse table of a_k·l_i + b_k·w_i).

    ``cover`` [persons] (inf: none) caps the boxes from above: a completion with at least that
    many people is already covered by a route found (see :func:`boa_search`), so a box whose nadir
    lies higher is judged at w = ``cover`` instead — the staircase of the routes found so far
    closes in on the hull line as the search advances along it.
    """
    m = nad_l.shape[0]
    if m == 0:
        return False
    lo = _first_above(nad_l, f1 - 1e-9 * abs(f1))
    hi = _count_above(nad_w, f2 - 1e-9 * abs(f2)) - 1
    if lo > hi:
        return True
    capped = _count_above(nad_w, cover) - 1  # boxes lo … capped reach above the cover
    for k in range(edge_k[lo], edge_k[hi] + 1):
        a = max(lo, cut_rng[k, 0])
        b = min(hi, cut_rng[k, 1])
        if a > b:
            continue
        c = cut_a[k] * g1 + cut_b[k] * g2 + cut_c[k, v]
        top = -np.inf
        if capped >= a:
            top = cut_a[k] * nad_l[min(b, capped)] + cut_b[k] * cover
            a = capped + 1
        if a <= b:
            span = b - a + 1
            j = 0
            while (2 << j) <= span:
                j += 1
            top = max(top, rmq[k, j, a], rmq[k, j, b - (1 << j) + 1])
        if top > c - 1e-9 * abs(c):
            return False
    return True


@numba.njit(cache=True, inline="always")
def _cut_off_in_order(people_first, f1, f2, g1, g2, v, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng,
                      cover):
    """:func:`_cut_off` of a label whose keys ``f`` and costs ``g`` are in the search's order
    (primary first): given (length, people) back, and by people first without the cap ``cover``,
    which is then a length and the cut test caps people."""
    if people_first:
        return _cut_off(f2, f1, g2, g1, v, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng, np.inf)
    return _cut_off(f1, f2, g1, g2, v, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng, cover)


@numba.njit(cache=True, inline="always")
def _within(r1, r2, a1, a2, e1, d1, e2, d2):
    """Whether a representative (r1, r2) stands for the apex (a1, a2) within the tolerance:
    ``r_i ≤ (1 + e_i)·a_i + d_i``."""
    lim1 = (1.0 + e1) * a1 + d1
    lim2 = (1.0 + e2) * a2 + d2
    return r1 <= lim1 + 1e-9 * lim1 and r2 <= lim2 + 1e-9 * lim2


@numba.njit(cache=True, nogil=True, _nrt=False)
def boa_search(weights, offsets, lengths, h1, h2, target, delta, eps, eps_l, lab_c, lab_l, queue, g2min, open_at, sols,
         state, max_pops, probes, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng,
         comp_l, comp_w, known_l, known_w, cand_lab, cand_d, l_cap, theta, people_first, stop_at):
    """Run BOA* with apex merging until done, ``max_pops`` pops, or the label arrays are full.

    Described here by length first (see *People first* below). A label is an apex–route pair
    (A*pex, Zhang et al. 2022): a route to its vertex, its *representative* of length r₁ and
    people r₂, and an apex (a₁, a₂) ≤ (r₁, r₂) that bounds from below every route merged into
    it. Ordering and pruning use the apex; the representative is what is returned. A new label
    at u is merged with one of the ``probes`` labels last opened at u and still open (a chain per
    vertex, ``lab_l[·, NEXT]``) when one of the two representatives stands for the merged apex
    (the componentwise minimum) within the tolerance: ``r₁ ≤ (1 + ε_l)·a₁`` and
    ``r₂ ≤ (1 + ε)·a₂ + δ``. ``lab_l[l, NEXT]`` holds the next older label of l's vertex as
    ``next + 1`` while l is open (0: none) and as ``−(next + 2)`` once it is popped. With no
    tolerance a merge is exact dominance in the open list. A merge that lowers a₁ queues a new
    label and retires the old one; one that lowers only a₂ updates the open label (its queue key
    is then stale in f₂ only, and f₂ is recomputed from the apex when it is popped).

    **Completions** (after the early solution update of BOBA*, Ahmadi et al. 2021 [5]_, here along
    weighted-sum directions): ``comp_l[d, v]``, ``comp_w[d, v]`` are the length and people of the
    best route from v to the goal along direction d (:func:`suffix_costs`), so every expanded label
    also names real routes, its representative followed by each of those suffixes. One that no
    known route (``known_l``, ``known_w``: the bound set behind the cut arrays, by increasing
    length) covers within ``theta`` times the tolerance, and no longer than ``l_cap``, is queued
    in ``cand_lab``/``cand_d`` (label, direction); when that buffer is full the kernel returns
    _STAIR, so the wrapper can add them to the bound set and rebuild the cut arrays, and
    resumes. A popped label is cut again against the bound set of that moment (it only grows,
    so a cut stays valid). With ``comp_l`` of no rows there are no completions.

    The labels are rows, so that what a merge probe reads of one label lies in one or two cache
    lines (it was six arrays): ``lab_c[l] = (a₁, a₂, r₁, r₂)`` (columns A1 … R2) and ``lab_l[l] =
    (vertex, parent label, chain link)`` (V, PARENT, NEXT; a retired label's vertex is −1). The
    queue's entries are (f₁, f₂, label) records (:data:`QUEUE_ENTRY`). The kernel is compiled without
    numba's reference counting (``_nrt=False``; it allocates nothing), which otherwise counted
    every array of the inlined cut test in and out on each of its ~100 M calls.

    **People first** (``people_first``): the same search with the objectives' roles swapped, so
    that labels are popped in lexicographic (people, length) order: the primary cost (column A1,
    R1, key f₁, heuristic ``h1``) is then people and the secondary length, the tolerances swap
    with them, and the cut tests and completions are given (length, people) back. Then a route
    found bounds the length of every later label (the staircase of the routes found closes in
    in length), where the length heuristic is tight. The weighted-sum cuts' cap ``cover`` is
    applied in people only, so by people first it is not. ``stop_at``: stop (STATUS_MET) once
    the least primary key in the queue reaches it (inf: never), where the other search of a
    meeting pair covers the rest.

    ``state`` = [heap size, labels, solutions, pops so far, labels cut, labels merged, completions
    queued]; every array is updated in place so the wrapper can grow them and resume. Returns a
    status code (STATUS_DONE, _BUDGET, STATUS_GROW, _STAIR, STATUS_MET). With an empty ``nad_l`` no
    weighted-sum cuts are applied.
    """
    nrows, ncols, nk = weights.shape
    size, nlab, nsol, pops, ncut, nmerge = state[0], state[1], state[2], state[3], state[4], state[5]
    ncand = state[6]
    nd = comp_l.shape[0]
    cap = lab_c.shape[0]
    status = STATUS_DONE
    # The tolerance on the primary (1) and secondary (2) objective: length then people, or the reverse.
    e1, d1, e2, d2 = eps_l, 0.0, eps, delta
    if people_first:
        e1, d1, e2, d2 = eps, delta, eps_l, 0.0
    budget = pops + max_pops
    best_r2 = np.inf  # least secondary cost of a representative found at the goal
    for q in range(nsol):
        best_r2 = min(best_r2, lab_c[sols[q], R2])
    cover = np.inf
    while size > 0:
        if pops >= budget:
            status = _BUDGET
            break
        if nlab + nk > cap or nsol >= sols.shape[0]:
            status = STATUS_GROW
            break
        if ncand + nd > cand_lab.shape[0]:
            status = _STAIR
            break
        if queue[0]["f1"] >= stop_at:
            status = STATUS_MET
            break
        f1, f2, lab, size = heap_pop(queue, size)
        v = lab_l[lab, V]
        if v < 0:
            continue  # retired by a merge after it was queued
        pops += 1
        older = lab_l[lab, NEXT] - 1
        lab_l[lab, NEXT] = -(older + 2)  # closed: no longer a merge candidate
        if open_at[v] == lab:
            open_at[v] = older
        a2 = lab_c[lab, A2]
        best = g2min[v]
        if a2 >= best - 1e-9 * best:
            continue  # dominated at its vertex (inf − inf·tol is NaN: never pruned)
        f2 = a2 + h2[v]  # the key may predate a merge that lowered the apex
        if best_r2 != np.inf:
            # A goal representative (r₁, r₂) found so far has r₁ ≤ (1 + e₁)·f₁ + d₁; it covers
            # every completion of an apex whose f₂ is at least this.
            cover = (best_r2 - d2) / (1.0 + e2) - 1e-9 * best_r2
            if f2 >= cover:
                continue
        a1 = lab_c[lab, A1]
        if nd > 0 and v != target:
            if _cut_off_in_order(people_first, f1, f2, a1, a2, v, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k,
                                 cut_rng, cover):
                ncut += 1  # the bound set has grown since the label was queued
                continue
        g2min[v] = a2
        if v == target:
            sols[nsol] = lab
            nsol += 1
            best_r2 = min(best_r2, lab_c[lab, R2])
            continue
        r1 = lab_c[lab, R1]
        r2 = lab_c[lab, R2]
        rl, rw = (r2, r1) if people_first else (r1, r2)
        for d in range(nd):
            if comp_l[d, v] == np.inf:
                continue
            q1 = rl + comp_l[d, v]
            q2 = rw + comp_w[d, v]
            if q1 > l_cap:
                continue
            i = _first_above(known_l, q1 * (1.0 + theta * eps_l)) - 1
            if i >= 0 and known_w[i] <= q2 * (1.0 + theta * eps) + theta * delta:
                continue  # a known route already covers it
            cand_lab[ncand] = lab
            cand_d[ncand] = d
            ncand += 1
        vi = v // ncols
        vj = v - vi * ncols
        for k in range(nk):
            w = weights[vi, vj, k]
            if w == np.inf:
                continue
            c1, c2 = (w, lengths[k]) if people_first else (lengths[k], w)
            u = (vi + offsets[k, 0]) * ncols + vj + offsets[k, 1]
            n2 = a2 + c2
            f2u = n2 + h2[u]
            if f2u == np.inf:
                continue  # the goal is unreachable from u
            bu = g2min[u]
            if n2 >= bu - 1e-9 * bu:
                continue
            if f2u >= cover:
                continue
            n1 = a1 + c1
            f1u = n1 + h1[u]
            if _cut_off_in_order(people_first, f1u, f2u, n1, n2, u, nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k,
                                 cut_rng, cover):
                ncut += 1
                continue
            m1 = r1 + c1
            m2 = r2 + c2
            parent = lab
            head = open_at[u]
            o = head
            seen = 0
            steps = 0
            merged = False
            while o >= 0 and seen < probes and steps < 4 * probes:
                steps += 1
                link = lab_l[o, NEXT]
                if link < 0:  # popped since: the older ones follow
                    o = -link - 2
                    continue
                seen += 1
                if lab_l[o, V] < 0:  # retired by a merge
                    o = link - 1
                    continue
                o1, o2 = lab_c[o, A1], lab_c[o, A2]
                x1, x2 = min(o1, n1), min(o2, n2)
                keep_o = _within(lab_c[o, R1], lab_c[o, R2], x1, x2, e1, d1, e2, d2)
                if keep_o or _within(m1, m2, x1, x2, e1, d1, e2, d2):
                    nmerge += 1
                    if keep_o:
                        m1, m2, parent = lab_c[o, R1], lab_c[o, R2], lab_l[o, PARENT]
                    if n1 >= o1:
                        # o's apex keeps its length, so its queue position stays valid.
                        lab_c[o, A2] = x2
                        lab_c[o, R1] = m1
                        lab_c[o, R2] = m2
                        lab_l[o, PARENT] = parent
                        merged = True
                        break
                    lab_l[o, V] = -1
                    n2 = x2
                    f2u = n2 + h2[u]
                    break
                o = link - 1
            if merged:
                continue
            lab_c[nlab, A1] = n1
            lab_c[nlab, A2] = n2
            lab_c[nlab, R1] = m1
            lab_c[nlab, R2] = m2
            lab_l[nlab, V] = u
            lab_l[nlab, PARENT] = parent
            lab_l[nlab, NEXT] = head + 1
            open_at[u] = nlab
            size = heap_push(queue, size, f1u, f2u, nlab)
            nlab += 1
    state[0] = size
    state[1] = nlab
    state[2] = nsol
    state[3] = pops
    state[4] = ncut
    state[5] = nmerge
    state[6] = ncand
    return status
