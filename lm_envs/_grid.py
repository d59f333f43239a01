"""The obstacle layouts' solvability search (:func:`lm_envs.obstacles.grid_path`),
compiled: a breadth-first search over the (x, theta1) grid, free cells and contact
rows given as boolean arrays."""
from __future__ import annotations

import numpy as np
import numba

from lm_envs._jit import CACHE

_JIT = dict(cache=CACHE)


@numba.njit(**_JIT)
def grid_bfs(free, contact, i0, j0, goal_col):
    """lm_envs.obstacles' grid search: breadth first from (i0, j0) over ``free`` cells to
    the first cell of ``goal_col`` in a ``contact`` row; moves one row up or down, and
    from a contact row also to the neighbouring columns into contact rows (in that
    order). Returns the (row, col) cells of the path, or an empty (0, 2) array."""
    rows, cols = free.shape
    parent = np.full(rows * cols, -2, dtype=np.int64)          # -2: unseen, -1: the start
    queue = np.empty(rows * cols, dtype=np.int64)
    head, tail = 0, 1
    queue[0] = i0 * cols + j0
    parent[i0 * cols + j0] = -1
    moves = np.empty((8, 2), dtype=np.int64)
    while head < tail:
        cur = queue[head]
        head += 1
        i, j = cur // cols, cur % cols
        if j == goal_col and contact[i]:
            n = 0
            c = cur
            while c != -1:
                n += 1
                c = parent[c]
            out = np.empty((n, 2), dtype=np.int64)
            c = cur
            for k in range(n - 1, -1, -1):
                out[k, 0], out[k, 1] = c // cols, c % cols
                c = parent[c]
            return out
        moves[0, 0], moves[0, 1] = i + 1, j
        moves[1, 0], moves[1, 1] = i - 1, j
        m = 2
        if contact[i]:
            for dj in (-1, 1):
                for di in (-1, 0, 1):
                    moves[m, 0], moves[m, 1] = i + di, j + dj
                    m += 1
        for k in range(m):
            a, b = moves[k, 0], moves[k, 1]
            if 0 <= a < rows and 0 <= b < cols and free[a, b] and (b == j or contact[a]) and parent[a * cols + b] == -2:
                parent[a * cols + b] = cur
                queue[tail] = a * cols + b
                tail += 1
    return np.empty((0, 2), dtype=np.int64)
