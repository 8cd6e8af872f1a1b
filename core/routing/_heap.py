"""Binary min-heaps on two keys (lexicographic), plain and indexed (decrease-key), for the numba
searches.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = []


@numba.njit(cache=True, inline="always")
def _less(a1, a2, b1, b2):
    return a1 < b1 or (a1 == b1 and a2 < b2)


QUEUE_ENTRY = np.dtype([("f1", np.float64), ("f2", np.float64), ("label", np.int32)])
"""One entry of :func:`heap_push`'s queue: its two keys and its item, packed in 20 bytes, so a
node's two children are 40 contiguous bytes (one cache line, mostly) and a level down the heap
costs one memory access instead of three."""


@numba.njit(cache=True, inline="always")
def heap_push(heap, size, a1, a2, item):
    """Insert ``item`` with key (a1, a2) into ``heap`` (an array of :data:`QUEUE_ENTRY`) of ``size``
    entries; returns the new size."""
    pos = size
    while pos > 0:
        parent = (pos - 1) >> 1
        up = heap[parent]
        if a1 < up["f1"] or (a1 == up["f1"] and a2 < up["f2"]):
            at = heap[pos]
            at["f1"] = up["f1"]
            at["f2"] = up["f2"]
            at["label"] = up["label"]
            pos = parent
        else:
            break
    at = heap[pos]
    at["f1"] = a1
    at["f2"] = a2
    at["label"] = item
    return size + 1


@numba.njit(cache=True, inline="always")
def heap_pop(heap, size):
    """Remove the top; returns (key1, key2, item, new size).

    The same comparisons and moves as a textbook binary heap (so the same order of equal keys);
    the lesser child is chosen without a branch, as that comparison is a coin toss."""
    top = heap[0]
    t1, t2, tit = top["f1"], top["f2"], top["label"]
    size -= 1
    if size > 0:
        last = heap[size]
        l1, l2, lit = last["f1"], last["f2"], last["label"]
        pos = 0
        while True:
            child = 2 * pos + 1
            if child >= size:
                break
            if child + 1 < size:
                x = heap[child]
                y = heap[child + 1]
                child += np.int64((y["f1"] < x["f1"]) | ((y["f1"] == x["f1"]) & (y["f2"] < x["f2"])))
            c = heap[child]
            c1, c2 = c["f1"], c["f2"]
            if c1 < l1 or (c1 == l1 and c2 < l2):
                at = heap[pos]
                at["f1"] = c1
                at["f2"] = c2
                at["label"] = c["label"]
                pos = child
            else:
                break
        at = heap[pos]
        at["f1"] = l1
        at["f2"] = l2
        at["label"] = lit
    return t1, t2, tit, size


def grown_array(a, n):
    """``a`` (labels along its first axis) in a new array of ``n`` rows, the first ones copied."""
    out = np.empty((n, *a.shape[1:]), a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, inline="always")
def sift_up(k1, k2, items, pos, p, a1, a2, v):
    while p > 0:
        parent = (p - 1) >> 1
        if _less(a1, a2, k1[parent], k2[parent]):
            k1[p] = k1[parent]
            k2[p] = k2[parent]
            items[p] = items[parent]
            pos[items[p]] = p
            p = parent
        else:
            break
    k1[p] = a1
    k2[p] = a2
    items[p] = v
    pos[v] = p


@numba.njit(cache=True, inline="always")
def pop_indexed(k1, k2, items, pos, size):
    top = items[0]
    pos[top] = -1
    size -= 1
    if size > 0:
        l1, l2, lv = k1[size], k2[size], items[size]
        p = 0
        while True:
            c = 2 * p + 1
            if c >= size:
                break
            if c + 1 < size and _less(k1[c + 1], k2[c + 1], k1[c], k2[c]):
                c += 1
            if _less(k1[c], k2[c], l1, l2):
                k1[p] = k1[c]
                k2[p] = k2[c]
                items[p] = items[c]
                pos[items[p]] = p
                p = c
            else:
                break
        k1[p] = l1
        k2[p] = l2
        items[p] = lv
        pos[lv] = p
    return top, size
