"""Textbook fixed points on explicit successor sets: the ground truth for the solvers.

Nothing here knows about boxes, summed-area tables or frontiers: a model is a
dict ``succ[(s, j)] = frozenset of successors`` (absent when the pair is disabled).
"""

from __future__ import annotations


def explicit(model):
    """Successor sets of every enabled pair of a SymbolicModel, enumerated one by one."""
    succ = {}
    for s in range(model.grid.n_cells):
        for j in range(model.n_inputs):
            cells = model.successors(s, j)
            if cells.size:
                succ[(s, j)] = frozenset(int(c) for c in cells)
    return succ


def cpre(succ, states, n_inputs, Z):
    return {s for s in states if any((s, j) in succ and succ[(s, j)] <= Z for j in range(n_inputs))}


def safety(succ, states, n_inputs, safe):
    Z = set(safe)
    while True:
        nxt = Z & cpre(succ, states, n_inputs, Z)
        if nxt == Z:
            return Z
        Z = nxt


def reach_avoid(succ, states, n_inputs, target, safe):
    """Winning set and worst-case steps (value) of mu X. (T n Safe) u (Safe n Cpre(X))."""
    X = set(target) & set(safe)
    value = {s: 0 for s in X}
    k = 0
    while True:
        k += 1
        new = (set(safe) & cpre(succ, states, n_inputs, X)) - X
        if not new:
            return X, value
        for s in new:
            value[s] = k
        X |= new


def reach_and_stay(succ, states, n_inputs, target, safe):
    """mu X. nu Y. (T n Safe n Cpre(Y)) u (Safe n Cpre(X)), iterated literally."""
    T, S = set(target), set(safe)
    X = set()
    while True:
        Y = set(states)
        while True:
            nxt = (T & S & cpre(succ, states, n_inputs, Y)) | (S & cpre(succ, states, n_inputs, X))
            if nxt == Y:
                break
            Y = nxt
        if Y == X:
            return X
        X = Y


class DenseGame:
    """The same textbook fixed points with a vectorized Cpre, for models too large to enumerate.

    ``Cpre(Z)`` tests every enabled pair's box against a dense numpy summed-area table of
    the cells not in ``Z``; nothing is restricted to frontiers or regions.
    """

    def __init__(self, model):
        import itertools

        import numpy as np

        self.np = np
        self.shape = model.grid.shape
        multi = model.grid.multi_index(np.arange(model.grid.n_cells))[:, None, :]
        self.enabled = model.enabled_mask()
        lower = multi + model.post[:, :, 0, :].astype(np.int64)
        upper = multi + model.post[:, :, 1, :].astype(np.int64)
        top = np.array(self.shape) - 1
        self.lower = np.clip(np.where(self.enabled[..., None], lower, 0), 0, top)
        self.upper = np.clip(np.where(self.enabled[..., None], upper, 0), 0, top)
        self.corners = list(itertools.product((0, 1), repeat=len(self.shape)))

    def cpre(self, Z, among=None):
        """Cpre(Z), evaluated for the states in ``among`` (all by default; False elsewhere)."""
        np = self.np
        n = len(self.shape)
        table = (~Z).reshape(self.shape).astype(np.int32)
        for d in range(n):
            table = table.cumsum(d, dtype=np.int32)
        sat = np.zeros(tuple(s + 1 for s in self.shape), dtype=np.int32)
        sat[tuple(slice(1, None) for _ in range(n))] = table
        rows = np.arange(Z.size) if among is None else np.flatnonzero(among)
        lower, upper, enabled = self.lower[rows], self.upper[rows], self.enabled[rows]
        count = np.zeros(enabled.shape, dtype=np.int32)
        for corner in self.corners:
            idx = tuple(np.where(corner[d], upper[..., d] + 1, lower[..., d]) for d in range(n))
            count += (-1) ** (n - sum(corner)) * sat[idx]
        result = np.zeros(Z.size, dtype=bool)
        result[rows] = (enabled & (count == 0)).any(axis=1)
        return result

    def safety(self, safe):
        Z = safe.copy()
        while True:
            nxt = self.cpre(Z, among=Z)
            if (nxt == Z).all():
                return Z
            Z = nxt

    def reach_avoid(self, target, safe):
        np = self.np
        X = target & safe
        value = np.where(X, 0, -1)
        k = 0
        while True:
            k += 1
            new = self.cpre(X, among=safe & ~X)
            if not new.any():
                return X, value
            value[new] = k
            X = X | new

    def reach_and_stay(self, target, safe):
        np = self.np
        X = np.zeros_like(safe)
        while True:
            Y = np.ones_like(safe)
            while True:
                nxt = (target & safe & self.cpre(Y)) | (safe & self.cpre(X))
                if (nxt == Y).all():
                    break
                Y = nxt
            if (Y == X).all():
                return X
            X = Y
