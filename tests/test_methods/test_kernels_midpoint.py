"""The branch integrator's middle knots: the Dormand–Prince continuous extension at θ = 1/2.

The weights are checked against the order conditions (Butcher's rooted trees) of the published
Dormand–Prince tableau, written here in exact rationals independently of methods/phase_plane/kernels/runge_kutta.py.
"""

from fractions import Fraction as F
from functools import cache

import numpy as np

from toppbench.methods.phase_plane.kernels.runge_kutta import MIDPOINT_WEIGHTS

# Dormand & Prince (1980), RK5(4)7M: the rows of A (the 7th stage is the FSAL one, its row the weights b).
_ROWS = [[], [F(1, 5)], [F(3, 40), F(9, 40)], [F(44, 45), F(-56, 15), F(32, 9)],
         [F(19372, 6561), F(-25360, 2187), F(64448, 6561), F(-212, 729)],
         [F(9017, 3168), F(-355, 33), F(46732, 5247), F(49, 176), F(-5103, 18656)],
         [F(35, 384), F(0), F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84)]]
A = [[row[j] if j < len(row) else F(0) for j in range(7)] for row in _ROWS]


@cache
def _trees(nodes: int) -> tuple:
    """Every rooted tree with ``nodes`` nodes, a tree being the sorted tuple of its subtrees."""
    if nodes == 1:
        return ((),)

    def forests(size: int, largest: int):
        if size == 0:
            yield ()
            return
        for first in range(min(size, largest), 0, -1):
            for tree in _trees(first):
                for rest in forests(size - first, first):
                    yield (tree,) + rest
    return tuple(sorted({tuple(sorted(forest)) for forest in forests(nodes - 1, nodes - 1)}))


def _order(tree) -> int:
    return 1 + sum(_order(child) for child in tree)


def _density(tree) -> int:
    value = _order(tree)
    for child in tree:
        value *= _density(child)
    return value


def _weights(tree) -> list:
    """Φ_i(t): the elementary weight of every stage i."""
    value = [F(1)] * 7
    for child in tree:
        inner = _weights(child)
        value = [value[i] * sum(A[i][j] * inner[j] for j in range(7)) for i in range(7)]
    return value


def _residuals(weights, order: int, theta=F(1, 2)) -> list[float]:
    """Σ w_i Φ_i(t) − θ^|t| / γ(t) for every tree t of ``order`` nodes."""
    return [float(sum(F(w) * phi for w, phi in zip(weights, _weights(tree))) - theta**order / _density(tree))
            for tree in _trees(order)]


def test_tree_counts_are_butchers():
    assert [len(_trees(n)) for n in range(1, 6)] == [1, 1, 2, 4, 9]


def test_midpoint_weights_have_order_four():
    for order in range(1, 5):
        assert max(abs(r) for r in _residuals(MIDPOINT_WEIGHTS, order)) <= 1e-16
    # One weight is free; the choice keeps the order-5 residual small (it sets the middle knot's error).
    assert max(abs(r) for r in _residuals(MIDPOINT_WEIGHTS, 5)) <= 4e-4


def test_the_tableau_itself_has_order_five():
    # The check above is only as good as its trees and tableau: the step's own weights b satisfy
    # every condition up to order 5 at θ = 1 (and not all of order 6).
    b = A[6]
    for order in range(1, 6):
        assert max(abs(r) for r in _residuals(b, order, F(1))) <= 1e-16
    assert max(abs(r) for r in _residuals(b, 6, F(1))) > 1e-6
    assert MIDPOINT_WEIGHTS[1] == 0.0 and np.isclose(sum(MIDPOINT_WEIGHTS), 0.5, rtol=0, atol=1e-16)
