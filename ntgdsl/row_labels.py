"""What each linear row of a transcription means in mission terms: :class:`RowLabel`, kept compactly as
:class:`RowLabels`."""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RowLabel:
    """What a constraint row means in mission terms."""

    kind: str
    robots: tuple[str, ...]
    segment: str = ""
    tau: float | None = None
    time: float | None = None
    detail: str = ""


class RowLabels(Sequence):
    """The :class:`RowLabel` of every linear row, stored as blocks and built on access.

    A mission has thousands of linear rows (most of them target-polygon facets); only a few
    labels are ever read (to describe a row or count kinds), so blocks are kept compact.
    """

    def __init__(self) -> None:
        self._starts: list[int] = []
        self._blocks: list[tuple[str, tuple[str, ...], str | list[str], np.ndarray | None, list[str] | None]] = []
        self._n = 0

    def add(self, kind: str, robots: tuple[str, ...], segment: str | list[str], taus=None,
            details: list[str] | None = None) -> None:
        """Append a block: one row per tau (a robot's rows), or one per detail (temporal rows). A list of segments
        repeats the taus segment by segment (one template block over a robot's segments)."""
        taus = None if taus is None else np.atleast_1d(np.asarray(taus, dtype=float))
        count = len(details) if details is not None else len(taus) * (len(segment) if isinstance(segment, list) else 1)
        if count:
            self._starts.append(self._n)
            self._blocks.append((kind, robots, segment, taus, details))
            self._n += count

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        i = int(i)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(i)
        b = bisect_right(self._starts, i) - 1
        kind, robots, segment, taus, details = self._blocks[b]
        j = i - self._starts[b]
        if details is not None:
            return RowLabel(kind, robots, segment, None, None, details[j])
        if isinstance(segment, list):
            s, j = divmod(j, len(taus))
            segment = segment[s]
        return RowLabel(kind, robots, segment, float(taus[j]))

    def kinds(self) -> np.ndarray:
        """The kind of every row."""
        out = np.empty(self._n, dtype=object)
        ends = self._starts[1:] + [self._n]
        for start, end, block in zip(self._starts, ends, self._blocks):
            out[start:end] = block[0]
        return out
