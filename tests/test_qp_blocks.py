"""The QP's sparse skeleton (``control.qp.SparseBlocks``): blocks land where they were added,
named groups are found again in the CSC data for in-place updates, and misuse is refused."""

from __future__ import annotations

import numpy as np
import pytest

from pushmpc.control.qp import SparseBlocks


def test_blocks_land_where_added_and_zeros_stay_in_the_pattern() -> None:
    sb = SparseBlocks(4, 5)
    a = np.array([[1.0, 0.0], [3.0, 4.0]])
    sb.add(0, 1, a, group="a")
    sb.add(2, 0, np.array([[5.0, 6.0, 7.0]]), group="b")
    sb.add(3, 4, np.array([[8.0]]))
    M = sb.freeze()
    dense = np.zeros((4, 5))
    dense[0:2, 1:3] = a
    dense[2, 0:3] = [5.0, 6.0, 7.0]
    dense[3, 4] = 8.0
    np.testing.assert_array_equal(M.toarray(), dense)
    assert M.shape == (4, 5) and M.nnz == 8  # the explicit zero is kept
    assert M.has_sorted_indices


def test_group_indices_address_the_group_entries_and_overlaps_are_refused() -> None:
    sb = SparseBlocks(3, 3)
    sb.add(0, 0, np.eye(3))
    sb.add(0, 1, np.array([[10.0], [20.0]]), group="g")  # (0, 1) and (1, 1)
    M = None
    with pytest.raises(ValueError, match=r"^duplicate entries in the sparsity pattern$"):
        M = sb.freeze()  # (1, 1) is in both the identity and g
    assert M is None
    sb = SparseBlocks(3, 3)
    sb.add(2, 2, np.array([[3.0]]))
    sb.add(0, 0, np.array([[1.0, 2.0]]), group="g")
    sb.add(1, 0, np.array([[4.0, 5.0]]), group="g")  # the group goes on (added right after)
    sb.add(2, 0, np.array([[6.0]]), group="h")
    M = sb.freeze()
    ix = sb.data_index("g")
    np.testing.assert_array_equal(M.data[ix], [1.0, 2.0, 4.0, 5.0])
    np.testing.assert_array_equal(M.data[sb.data_index("h")], [6.0])
    M.data[ix] = [-1.0, -2.0, -4.0, -5.0]  # an in-place update writes exactly those entries
    np.testing.assert_array_equal(M.toarray(), [[-1.0, -2.0, 0.0], [-4.0, -5.0, 0.0],
                                                [6.0, 0.0, 3.0]])


def test_a_group_must_be_written_contiguously() -> None:
    sb = SparseBlocks(3, 3)
    sb.add(0, 0, np.array([[1.0]]), group="g")
    sb.add(1, 1, np.array([[1.0]]))
    with pytest.raises(ValueError, match=r"^group 'g' must be written contiguously$"):
        sb.add(2, 2, np.array([[1.0]]), group="g")


def test_group_indices_need_a_frozen_pattern() -> None:
    sb = SparseBlocks(2, 2)
    sb.add(0, 0, np.array([[1.0]]), group="g")
    with pytest.raises(RuntimeError, match=r"^freeze\(\) first$"):
        sb.data_index("g")


def test_a_scalar_block_and_a_row_block_are_accepted() -> None:
    sb = SparseBlocks(2, 3)
    sb.add(1, 2, 7.0, group="s")
    sb.add(0, 0, [1.0, 2.0])
    M = sb.freeze()
    np.testing.assert_array_equal(M.toarray(), [[1.0, 2.0, 0.0], [0.0, 0.0, 7.0]])
    assert M.data[sb.data_index("s")].tolist() == [7.0]
