"""Skeleton: joint names, parents and rest offsets (metres)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Skeleton:
    """A joint hierarchy in metres, Y up.

    Attributes
    ----------
    names
        Joint names, length J, parents before children.
    parents
        (J,) int array, index of each joint's parent, -1 for the root.
    offsets_m
        (J, 3) rest offset of each joint from its parent, metres.
    end_sites_m
        End-site offsets (metres) of the joints that have one, by joint index.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets_m: np.ndarray
    end_sites_m: dict[int, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.int64)
        offsets = np.asarray(self.offsets_m, dtype=np.float64)
        n = len(self.names)
        if parents.shape != (n,) or offsets.shape != (n, 3):
            raise ValueError(
                f"skeleton shapes disagree: {n} names, parents {parents.shape}, "
                f"offsets {offsets.shape}"
            )
        if n and parents[0] != -1:  # before the loop, which would say only "does not come before it"
            raise ValueError(f"the first joint {self.names[0]!r} must be the root (parent -1), got {parents[0]}")
        for j, p in enumerate(parents):
            if not -1 <= p < j:
                raise ValueError(f"joint {self.names[j]!r}: parent {p} does not come before it")
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets_m", offsets)

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint ``name``; KeyError if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def children(self, j: int) -> list[int]:
        """Indices of joint ``j``'s children, in order."""
        return [int(c) for c in np.flatnonzero(self.parents == j)]

    def is_ancestor(self, a: int, b: int) -> bool:
        """True when joint ``a`` is ``b`` or one of ``b``'s ancestors."""
        while b >= 0:
            if b == a:
                return True
            b = int(self.parents[b])
        return False

    def chain_length_m(self, start: int, end: int) -> float:
        """Sum of rest offset lengths from ``start`` down to ``end`` (metres)."""
        if not self.is_ancestor(start, end):
            raise ValueError(f"{self.names[end]} is not below {self.names[start]}")
        total = 0.0
        j = end
        while j != start:
            total += float(np.linalg.norm(self.offsets_m[j]))
            j = int(self.parents[j])
        return total
