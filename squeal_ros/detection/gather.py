"""Consecutive short blocks of samples joined into longer ones before a costly transform.

Filters and FFTs cost a fixed amount per call besides their cost per sample: a stream of 100 ms
blocks pays that amount ten times a second. The owner adds every block (a copy is kept: the
caller may reuse its buffer) and processes the joined samples once :attr:`BlockGatherer.n`
reaches its limit, and what is left before every query.

No ROS imports.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['BlockGatherer']


class BlockGatherer:
    """Blocks of samples kept in order until taken as one array.

    Args:
        limit: samples from which :attr:`full` is True.
        dtype: the dtype of the kept copies.
    """

    def __init__(self, limit: int, dtype: type = np.float64) -> None:
        self.limit = int(limit)
        self.dtype = dtype
        self._parts: list[NDArray] = []
        #: samples kept
        self.n = 0

    def add(self, samples: ArrayLike) -> None:
        """Keep a copy of ``samples`` (1-D)."""
        x: NDArray = np.array(samples, dtype=self.dtype)
        self._parts.append(x)
        self.n += x.size

    @property
    def full(self) -> bool:
        """At least ``limit`` samples are kept."""
        return self.n >= self.limit

    def __bool__(self) -> bool:
        return bool(self._parts)

    def take(self) -> NDArray | None:
        """The kept samples joined in order (None when there are none); nothing is kept after."""
        if not self._parts:
            return None
        x = self._parts[0] if len(self._parts) == 1 else np.concatenate(self._parts)
        self._parts, self.n = [], 0
        return x
