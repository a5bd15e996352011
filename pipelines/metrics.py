"""Scores used by evaluation and benchmarks: marker precision/recall/F1, correlations.

Marker matching is one-to-one: a true marker and a found marker of the same kind and demo
match when they lie within the tolerance; pairs are matched closest first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MarkerScore:
    true_positives: int
    n_true: int
    n_found: int
    offsets: tuple[float, ...]  # found - true [s] of the matched pairs

    @property
    def precision(self) -> float:
        return self.true_positives / self.n_found if self.n_found else 0.0

    @property
    def recall(self) -> float:
        return self.true_positives / self.n_true if self.n_true else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def __add__(self, other: "MarkerScore") -> "MarkerScore":
        return MarkerScore(
            self.true_positives + other.true_positives,
            self.n_true + other.n_true,
            self.n_found + other.n_found,
            self.offsets + other.offsets,
        )


EMPTY = MarkerScore(0, 0, 0, ())


def match(truth: np.ndarray, found: np.ndarray, tolerance: float) -> MarkerScore:
    """One-to-one matching of found to true times [s] within `tolerance` [s], closest first."""
    truth, found = np.asarray(truth, float), np.asarray(found, float)
    if len(truth) == 0 or len(found) == 0:
        return MarkerScore(0, len(truth), len(found), ())
    distance = np.abs(found[None, :] - truth[:, None])
    pairs = sorted((distance[i, j], i, j) for i, j in zip(*np.nonzero(distance <= tolerance)))
    used_t, used_f, offsets = set(), set(), []
    for _, i, j in pairs:
        if i in used_t or j in used_f:
            continue
        used_t.add(i)
        used_f.add(j)
        offsets.append(float(found[j] - truth[i]))
    return MarkerScore(len(offsets), len(truth), len(found), tuple(offsets))


def score_markers(truth: dict, found: dict, tolerance: float = 0.05) -> MarkerScore:
    """Sum of `match` over (demo, kind) keys: truth and found map (demo, 'begin'|'end') -> times."""
    total = EMPTY
    for key in sorted(set(truth) | set(found)):
        total = total + match(truth.get(key, np.empty(0)), found.get(key, np.empty(0)), tolerance)
    return total


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two 1-D signals of equal length; 0 when either is constant."""
    a = np.asarray(a, float) - np.mean(a)
    b = np.asarray(b, float) - np.mean(b)
    denom = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / denom if denom > 0 else 0.0


def mean_pairwise_correlation(signals: list[np.ndarray]) -> float:
    """Mean over demo pairs of the mean over channels of the Pearson correlation.

    signals: (T, C) arrays on one common grid.
    """
    values = []
    for i in range(len(signals)):
        for j in range(i + 1, len(signals)):
            a, b = np.atleast_2d(signals[i].T).T, np.atleast_2d(signals[j].T).T
            values.append(np.mean([pearson(a[:, c], b[:, c]) for c in range(a.shape[1])]))
    return float(np.mean(values)) if values else float("nan")
