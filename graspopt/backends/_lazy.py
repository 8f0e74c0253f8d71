"""A sequence of Solutions built on first access: what ``solve_many`` returns.

A batch's answers are arrays after the kernel; turning each into a :class:`~graspopt.Solution`
(residuals, margins, status interpretation) costs more than the solve itself, and a sweep often
reads a few fields of a few rows. :class:`LazySolutions` holds, for every position, the function
that builds its Solution and builds it once, when it is first read (indexing, slicing,
iteration, ``len`` and ``==`` with a list behave as for a list).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, overload

from ..solution import Solution

__all__ = ["LazySolutions"]

Maker = Callable[[int], Solution]


class LazySolutions(Sequence[Solution]):
    """Solutions built on first access (see module docstring).

    Parameters
    ----------
    n : int
        Number of solutions.
    """

    __slots__ = ("_items", "_makers", "_rows")

    def __init__(self, n: int) -> None:
        self._items: list[Solution | None] = [None] * n
        self._makers: list[Maker | None] = [None] * n
        self._rows: list[int] = [0] * n

    def assign(self, positions: Sequence[int], maker: Maker) -> None:
        """Positions ``positions[j]`` are built by ``maker(j)``."""
        for j, k in enumerate(positions):
            self._makers[k] = maker
            self._rows[k] = j

    def put(self, k: int, sol: Solution) -> None:
        """Store an already built Solution at position ``k``."""
        self._items[k] = sol

    def __len__(self) -> int:
        return len(self._items)

    def _get(self, k: int) -> Solution:
        sol = self._items[k]
        if sol is None:
            maker = self._makers[k]
            assert maker is not None, "every position is assigned a maker or a solution"
            sol = self._items[k] = maker(self._rows[k])
            self._makers[k] = None
        return sol

    @overload
    def __getitem__(self, i: int) -> Solution: ...
    @overload
    def __getitem__(self, i: slice) -> list[Solution]: ...
    def __getitem__(self, i: int | slice) -> Solution | list[Solution]:
        if isinstance(i, slice):
            return [self._get(k) for k in range(*i.indices(len(self)))]
        n = len(self._items)
        k = i + n if i < 0 else i
        if not 0 <= k < n:
            raise IndexError("solution index out of range")
        return self._get(k)

    def __iter__(self) -> Iterator[Solution]:
        for k in range(len(self._items)):
            yield self._get(k)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (list, tuple, LazySolutions)):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other))
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        built = sum(s is not None for s in self._items)
        return f"LazySolutions({len(self)} solutions, {built} built)"

    def built(self) -> int:
        """How many Solutions have been built so far."""
        return sum(s is not None for s in self._items)

    def __reduce__(self) -> tuple[Any, ...]:
        return (list, (list(self),))  # pickles as the plain list of Solutions
