"""The frozen QP skeleton keeps its matrix."""

from __future__ import annotations

import numpy as np

from pushmpc.control.qp import SparseBlocks


def test_freeze_keeps_the_matrix_it_returns() -> None:
    sb = SparseBlocks(2, 2)
    sb.add(0, 0, np.eye(2))
    M = sb.freeze()
    assert sb.matrix is M
