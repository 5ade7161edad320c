"""Who computes a model's chunks, and where its post boxes end up: the executors of the build.

The builder (:mod:`symcontrol.abstraction.builder`) hands every build to a
:class:`ModelExecutor`, which owns its path:

:class:`InProcess` (``executor=None``, the default)
    the chunks are computed here, one after the other, and stored here: in memory when
    the model fits the memory budget, else in a memory-mapped file
    (:mod:`symcontrol.abstraction.poststore`);
:class:`Pool` (any ``concurrent.futures``-style executor: ``ProcessPoolExecutor``,
mpi4py's ``MPIPoolExecutor``, ``sc.distributed.ChunkExecutor(client)``)
    the chunks are computed by its workers from a
    :class:`~symcontrol.abstraction.plan.BuildRecipe` (each worker prepares the same plan),
    come back, and are stored here as above. The model is the same, bit for bit;
a :class:`ModelExecutor` of a layer above
    :class:`symcontrol.scale.DaskExecutor` keeps the chunks on the workers of a Dask
    cluster (a :class:`~symcontrol.scale.dask.DistributedModel`).

A raw ``dask.distributed.Client`` is refused (:func:`as_executor`): it has ``submit``, but
before symcontrol 0.2 ``executor=client`` kept the post boxes on the workers, so a plain pool
would silently bring a model that may not fit back here. ``sc.distributed.local_cluster()`` and
``connect()`` return a ``DaskExecutor``, so ``executor=client`` made by them keeps its meaning.

A new way of computing or placing chunks is one :class:`ModelExecutor` subclass; the builder
and the solvers never ask which one they have.
"""

from __future__ import annotations

import abc
import collections
import logging
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from symcontrol.abstraction.plan import PLANS, BuildPlan, BuildRecipe
from symcontrol.abstraction.sizing import storage_for
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.core.progress import Progress

__all__ = ["ModelExecutor", "InProcess", "Pool", "Placement", "as_executor", "is_dask_client", "map_ranges"]

log = logging.getLogger(__name__)

#: Chunk tasks an executor holds at once (their results wait here until stored, in order).
_WINDOW = 8


@dataclass(frozen=True)
class Placement:
    """Where the post boxes of a build go: ``directory`` (``None``: memory), whether the file is
    temporary, and the build's chunk size in pairs."""

    directory: Path | None
    temporary: bool
    chunk_pairs: int


class ModelExecutor(abc.ABC):
    """Computes the chunks of a build and makes the model from them."""

    @abc.abstractmethod
    def place(self, grid, n_inputs: int, storage, chunk_pairs: int) -> Placement:
        """Decide, before anything is computed, where the post boxes go (refusing, with a
        :class:`~symcontrol.core.errors.ModelSizeError`, what does not fit)."""

    @abc.abstractmethod
    def build(self, plan: BuildPlan, recipe: BuildRecipe, placement: Placement, *, progress: Progress | None,
              model_class: type, fields: dict):
        """The model: ``model_class(grid, inputs, post, active, statistics=..., seconds=..., **fields)``
        or a subclass of it that keeps its post boxes elsewhere."""


class InProcess(ModelExecutor):
    """The chunks computed here, one after the other, and stored here (in memory or on disk)."""

    def place(self, grid, n_inputs: int, storage, chunk_pairs: int) -> Placement:
        directory, chunk_pairs = storage_for(grid, n_inputs, storage, chunk_pairs)
        return Placement(directory, storage is None, chunk_pairs)

    def computed(self, plan: BuildPlan, recipe: BuildRecipe, ranges, chunk_states: int) -> Iterator[tuple[int, tuple]]:
        """``(begin, plan.compute_range(...))`` for each range, in order."""
        for begin, end in ranges:
            yield begin, plan.compute_range(begin, end, chunk_states)

    def build(self, plan: BuildPlan, recipe: BuildRecipe, placement: Placement, *, progress: Progress | None,
              model_class: type, fields: dict):
        built = plan.run(lambda plan, ranges, chunk_states: self.computed(plan, recipe, ranges, chunk_states),
                         progress=progress, chunk_pairs=placement.chunk_pairs, directory=placement.directory,
                         temporary=placement.temporary)
        fields["parameters"]["n_nonfinite_pairs"] = built.n_nonfinite
        model = model_class(plan.grid, plan.inputs, built.post, built.active, statistics=built.statistics,
                            seconds=built.seconds, **fields)
        log.info("built %r in %.2f s (%s path)", model, built.seconds, built.path)
        return model


class Pool(InProcess):
    """Any ``concurrent.futures``-style executor (``submit(fn, *args)`` returning a future with
    ``result()``): its workers compute the chunks, which come back and are stored here."""

    def __init__(self, executor) -> None:
        if not callable(getattr(executor, "submit", None)):
            raise ArgumentTypeError(f"executor must have a submit(fn, *args) method (concurrent.futures style), "
                                    f"got {type(executor).__name__}")
        self.executor = executor

    def computed(self, plan: BuildPlan, recipe: BuildRecipe, ranges, chunk_states: int) -> Iterator[tuple[int, tuple]]:
        return map_ranges(self.executor, recipe, ranges, chunk_states)


def as_executor(executor) -> ModelExecutor:
    """The :class:`ModelExecutor` of ``executor=``: ``None`` is :class:`InProcess`, a
    :class:`ModelExecutor` itself, anything with ``submit`` a :class:`Pool`."""
    if executor is None:
        return InProcess()
    if isinstance(executor, ModelExecutor):
        return executor
    if is_dask_client(executor):
        raise ArgumentTypeError(
            f"executor={type(executor).__name__}(...) is a raw dask.distributed object: say where the post boxes "
            "go. executor=sc.distributed.DaskExecutor(client) keeps them on the workers (what executor=client "
            "meant before 0.2; sc.distributed.local_cluster() and connect() return one); "
            "executor=sc.distributed.ChunkExecutor(client) brings them back here "
            "(for a cluster, client = dask.distributed.Client(cluster))")
    return Pool(executor)


def is_dask_client(executor) -> bool:
    """Whether ``executor`` is a ``dask.distributed`` client or cluster, or of a subclass of one (by
    the modules of its type and bases: this layer does not import Dask)."""
    return any(kind.__module__.split(".")[0] == "distributed" for kind in type(executor).__mro__) and \
        hasattr(executor, "scheduler_info")


def serialize(recipe: BuildRecipe) -> bytes:
    """The recipe as bytes, once: with cloudpickle when installed (it pickles lambdas and the
    functions of problem files), else with pickle; a clear error when neither can."""
    try:
        import cloudpickle  # lazy: an optional dependency (the dask extra), loaded only to send a recipe
    except ImportError:
        cloudpickle = None
    try:
        return (cloudpickle or pickle).dumps(recipe)
    except Exception as error:
        raise ArgumentTypeError(
            f"the system {recipe.sampled.system.name!r} cannot be sent to the executor's workers ({error}); "
            "give f as a module-level function, or install cloudpickle (pip install 'symcontrol[dask]')") from None


def compute_range(token: str, payload: bytes, begin: int, end: int, chunk_states: int):
    """The task an executor runs: post boxes of the states ``begin .. end - 1``."""
    if token not in PLANS:
        pickle.loads(payload).plan()
    return PLANS[token].compute_range(begin, end, chunk_states)


def map_ranges(executor, recipe: BuildRecipe, ranges, chunk_states: int) -> Iterator[tuple[int, tuple]]:
    """``(begin, compute_range(...))`` for each range, computed by ``executor``, in order, with at
    most :data:`_WINDOW` tasks (and their results) in flight."""
    payload = serialize(recipe)
    pending: collections.deque = collections.deque()
    for begin, end in ranges:
        pending.append((begin, executor.submit(compute_range, recipe.token, payload, begin, end, chunk_states)))
        if len(pending) >= _WINDOW:
            first, future = pending.popleft()
            yield first, future.result()
    while pending:
        first, future = pending.popleft()
        yield first, future.result()
