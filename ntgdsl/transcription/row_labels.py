"""What each linear row of a transcription means in mission terms: :class:`RowLabel`, kept compactly as
:class:`RowLabels`."""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import SupportsIndex, overload

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class RowLabel:
    """What a constraint row means in mission terms."""

    kind: str
    robots: tuple[str, ...]
    segment: str = ""
    tau: float | None = None
    time: float | None = None
    detail: str = ""


class RowLabels(Sequence[RowLabel]):
    """The :class:`RowLabel` of every linear row, stored as blocks and built on access.

    A mission has thousands of linear rows (most of them target-polygon facets); only a few
    labels are ever read (to describe a row or count kinds), so blocks are kept compact.
    """

    def __init__(self) -> None:
        self._starts: list[int] = []
        self._blocks: list[tuple[str, tuple[str, ...], str | list[str], np.ndarray | None, list[str] | None]] = []
        self._n = 0

    def add(
        self,
        kind: str,
        robots: tuple[str, ...],
        segment: str | list[str],
        taus: npt.ArrayLike | None = None,
        details: list[str] | None = None,
    ) -> None:
        """Append a block: one row per tau (a robot's rows), or one per detail (temporal rows). A list of segments
        repeats the taus segment by segment (one template block over a robot's segments)."""
        tau = None if taus is None else np.atleast_1d(np.asarray(taus, dtype=float))
        if details is not None:
            count = len(details)
        else:
            assert tau is not None, "a block of robot rows needs its taus"
            count = len(tau) * (len(segment) if isinstance(segment, list) else 1)
        if count:
            self._starts.append(self._n)
            self._blocks.append((kind, robots, segment, tau, details))
            self._n += count

    def __len__(self) -> int:
        return self._n

    @overload
    def __getitem__(self, i: SupportsIndex) -> RowLabel: ...

    @overload
    def __getitem__(self, i: slice) -> list[RowLabel]: ...

    def __getitem__(self, i: SupportsIndex | slice) -> RowLabel | list[RowLabel]:
        """The label of row ``i`` (an integer, numpy's too), or the labels of a slice of rows."""
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        n = int(i)
        if n < 0:
            n += self._n
        if not 0 <= n < self._n:
            raise IndexError(n)
        b = bisect_right(self._starts, n) - 1
        kind, robots, segment, taus, details = self._blocks[b]
        j = n - self._starts[b]
        if details is not None:
            assert isinstance(segment, str), "a block of detailed rows names its segments in one string"
            return RowLabel(kind, robots, segment, None, None, details[j])
        assert taus is not None  # a block without details has its taus (add)
        if isinstance(segment, list):
            s, j = divmod(j, len(taus))
            segment = segment[s]
        return RowLabel(kind, robots, segment, float(taus[j]))

    def kinds(self) -> np.ndarray:
        """The kind of every row."""
        out = np.empty(self._n, dtype=object)
        ends = self._starts[1:] + [self._n]
        for start, end, block in zip(self._starts, ends, self._blocks, strict=True):
            out[start:end] = block[0]
        return out
