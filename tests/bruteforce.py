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
