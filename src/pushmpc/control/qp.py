"""Sparse QP skeleton with a fixed sparsity pattern and named, in-place updatable blocks.

The MPC's QP (``min ½ xᵀPx + qᵀx  s.t.  l ≤ A x ≤ u``) is assembled once; every control step
only rewrites the numerical values of the blocks that change (the discretized dynamics, the
pushing-constraint coefficients) and the bound vectors. :class:`SparseBlocks` records, for every
block written at build time, where its entries land in the CSC ``data`` array, so an update is
one fancy-indexing assignment.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["SparseBlocks"]


@dataclass
class SparseBlocks:
    """Collects COO entries in named groups, then freezes into CSC with a slot permutation."""

    n_rows: int
    n_cols: int
    _rows: list[NDArray[np.int64]] = field(default_factory=list)
    _cols: list[NDArray[np.int64]] = field(default_factory=list)
    _vals: list[NDArray[np.float64]] = field(default_factory=list)
    _groups: dict[str, tuple[int, int]] = field(default_factory=dict)
    _count: int = 0
    matrix: sp.csc_matrix | None = None
    _slot_of_data: NDArray[np.int64] | None = None
    _data_of_slot: NDArray[np.int64] | None = None

    def add(self, r0: int, c0: int, block: NDArray[np.float64], group: str | None = None) -> None:
        """Add a dense block at (r0, c0); every entry is kept in the pattern, zeros included."""
        block = np.atleast_2d(np.asarray(block, dtype=float))
        r, c = np.indices(block.shape)
        self._rows.append((r + r0).ravel())
        self._cols.append((c + c0).ravel())
        self._vals.append(block.ravel())
        start = self._count
        self._count += block.size
        if group is not None:
            if group in self._groups:
                g0, g1 = self._groups[group]
                if g1 != start:
                    raise ValueError(f"group {group!r} must be written contiguously")
                self._groups[group] = (g0, self._count)
            else:
                self._groups[group] = (start, self._count)

    def freeze(self) -> sp.csc_matrix:
        """Build the CSC matrix and the slot ↔ data permutation. Duplicates are an error."""
        rows = np.concatenate(self._rows)
        cols = np.concatenate(self._cols)
        vals = np.concatenate(self._vals)
        tag = sp.coo_matrix(
            (np.arange(1, len(vals) + 1, dtype=float), (rows, cols)),
            shape=(self.n_rows, self.n_cols),
        ).tocsc()
        if tag.nnz != len(vals):
            raise ValueError("duplicate entries in the sparsity pattern")
        tag.sort_indices()
        slot_of_data = tag.data.astype(np.int64) - 1
        data_of_slot = np.empty_like(slot_of_data)
        data_of_slot[slot_of_data] = np.arange(len(slot_of_data))
        self._slot_of_data, self._data_of_slot = slot_of_data, data_of_slot
        tag.data = vals[slot_of_data]
        self.matrix = tag
        return tag

    def data_index(self, group: str) -> NDArray[np.int64]:
        """Positions in ``matrix.data`` of a group's entries, in the order they were added."""
        if self._data_of_slot is None:
            raise RuntimeError("freeze() first")
        g0, g1 = self._groups[group]
        return self._data_of_slot[g0:g1]
