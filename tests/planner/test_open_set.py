"""A*'s open set against a plain bucket queue: the same nodes popped, batch by batch."""

from __future__ import annotations

import heapq

import numpy as np
import pytest

from planner.astar import _OpenSet


class PlainOpenSet:
    """Every entry in its bucket at once; the lowest buckets popped one by one."""

    def __init__(self, delta: float) -> None:
        self.delta = delta
        self.parts: dict[int, list[np.ndarray]] = {}
        self.heap: list[int] = []

    def __bool__(self) -> bool:
        return bool(self.heap)

    def push(self, nodes, g, f, tie) -> None:
        entries = np.stack([nodes.astype(float), g, f, tie.astype(float)])
        for e, b in zip(entries.T, np.floor(f / self.delta).astype(np.int64), strict=True):
            if int(b) not in self.parts:
                self.parts[int(b)] = []
                heapq.heappush(self.heap, int(b))
            self.parts[int(b)].append(e[:, None])

    def lowest_f(self) -> float:
        return float(np.concatenate(self.parts[self.heap[0]], axis=1)[2].min())

    def pop(self, min_batch: int, g_now: np.ndarray) -> np.ndarray:
        out, size = [], 0
        while self.heap and size < min_batch:
            b = self.heap[0]
            cat = np.concatenate(self.parts[b], axis=1)
            cat = cat[:, g_now[cat[0].astype(np.int64)] == cat[1]]
            want = min_batch - size
            if cat.shape[1] > want:
                sel = np.argpartition(cat[3], want - 1)[:want]
                rest = np.ones(cat.shape[1], bool)
                rest[sel] = False
                self.parts[b] = [cat[:, rest]]
                cat = cat[:, sel]
            else:
                heapq.heappop(self.heap)
                del self.parts[b]
            out.append(cat[0].astype(np.int64))
            size += cat.shape[1]
        return np.concatenate(out) if out else np.zeros(0, np.int64)


@pytest.mark.parametrize("span", [1, 3, 32, 1 << 40])
def test_open_set_pops_what_a_plain_bucket_queue_pops(span):
    """Entries pushed below, inside and far above the buckets reached, some made stale by a
    better g, with ties in the tie-break key: each batch is the same set of nodes."""
    rng = np.random.default_rng(11)
    delta, n_nodes = 1.0, 400
    g_now = np.full(n_nodes, np.inf)
    ours, plain = _OpenSet(delta, span=span), PlainOpenSet(delta)
    floor = 0.0
    for step in range(60):
        nodes = rng.choice(n_nodes, size=int(rng.integers(1, 40)), replace=False)
        g = np.round(rng.uniform(0, 50, nodes.size), 1)
        better = g < g_now[nodes]
        nodes, g = nodes[better], g[better]
        if nodes.size:
            g_now[nodes] = g
            f = floor + np.round(rng.exponential(20.0, nodes.size) - 2.0, 1)
            tie = rng.integers(0, 5, nodes.size)  # many ties: argpartition's choice counts
            ours.push(nodes, g, f, tie)
            plain.push(nodes, g, f, tie)
        if step % 3 == 2 and plain:
            assert ours.lowest_f() == plain.lowest_f()
            batch = int(rng.integers(1, 30))
            got, expect = ours.pop(batch, g_now), plain.pop(batch, g_now)
            assert np.array_equal(np.sort(got), np.sort(expect))
            floor += 3.0
    while plain:
        assert bool(ours)
        assert ours.lowest_f() == plain.lowest_f()
        assert np.array_equal(np.sort(ours.pop(7, g_now)), np.sort(plain.pop(7, g_now)))
    assert not ours or ours.pop(7, g_now).size == 0
