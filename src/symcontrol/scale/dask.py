"""Models computed and solved on a Dask cluster, their post boxes kept on the workers.

``executor=DaskExecutor(client)`` (``pip install "symcontrol[dask]"``) in
:meth:`SymbolicModel.growth_bound <symcontrol.abstraction.model.SymbolicModel.growth_bound>`
and the other factories: the chunks are computed on the workers **and stay there**, one
contiguous range of states per worker, held by a :class:`PostChunk` actor. The result is a
:class:`DistributedModel`. :func:`symcontrol.synthesize` runs its fixed points as rounds:
this process keeps the per-cell arrays and finds the candidates of each iteration; each
worker receives the cells whose status changed since the last round and its candidates,
updates its replica of the bad cells and tests its candidates' boxes against it
(:class:`DistributedModel.box_tests`, the model's own box test: the solvers do not know
where the boxes are). The winning set, values and inputs are bit-identical to the local
path (each decision depends only on the bad cells and the state's own boxes; the candidates
and their order are the same). What a round costs on the network is in
``result.statistics`` (``rounds_on_workers``, ``bytes_sent``, ``bytes_received``) and
``docs/cluster.md``.

``executor=ChunkExecutor(client)`` uses the workers as a plain ``concurrent.futures``
executor (:mod:`symcontrol.abstraction.executors`): they compute the chunks, which come back
here. A raw ``Client`` is refused with both choices (it meant a :class:`DistributedModel`
before 0.2); :func:`local_cluster` and :func:`connect` return a :class:`DaskExecutor`.

For example (``tests/test_distributed.py`` runs this on a LocalCluster)::

    import symcontrol as sc
    with sc.distributed.local_cluster(n_workers=2, memory_limit="6GB") as cluster:
        model = sc.SymbolicModel.growth_bound(..., executor=cluster)  # boxes on the workers
        result = sc.synthesize(model, sc.Reach(target))               # rounds on the workers

This is the only module of symcontrol that knows Dask.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from typing import Any, NamedTuple

import numpy as np

from symcontrol.abstraction.boxtests import BoxTester, ascending, in_given_order
from symcontrol.abstraction.executors import ModelExecutor, Placement, is_dask_client, map_ranges
from symcontrol.abstraction.model import SymbolicModel
from symcontrol.abstraction.plan import PLANS, BuildPlan, BuildRecipe, Tally
from symcontrol.abstraction import poststore
from symcontrol.abstraction.poststore import PostChunks, PostSink
from symcontrol.abstraction.sizing import check_cells_fit, chunk_bytes, storage_for
from symcontrol.core.errors import ArgumentTypeError, ModelSizeError
from symcontrol.core.progress import Progress
from symcontrol.core.resources import format_bytes, memory_budget

__all__ = ["DaskExecutor", "ChunkExecutor", "DistributedModel", "PostChunk", "WorkerChunk", "connect",
           "local_cluster", "worker_peak_memory", "workers_info", "WORKER_SHARE",
           # the executors' own names, here as before 0.2 (sc.distributed is this module)
           "BuildRecipe", "is_dask_client", "map_ranges"]

log = logging.getLogger(__name__)


class DaskExecutor(ModelExecutor):
    """``executor=DaskExecutor(client)``: the chunks are computed on the workers of a Dask ``client``
    and stay there (a :class:`DistributedModel`, solved in rounds on the workers).

    :func:`local_cluster` and :func:`connect` return one, so that what they give can be passed
    as ``executor=`` directly. Anything else is the client's (``executor.run(...)``,
    ``executor.scheduler_info()``, ``executor.cluster``); :meth:`close` (or ``with``) closes
    the client and the local cluster it started, if any."""

    def __init__(self, client, *, owned_cluster=None) -> None:
        if isinstance(client, DaskExecutor):        # the same client, and the cluster it closes
            owned_cluster = owned_cluster or client._owned_cluster
            client = client.client
        if not callable(getattr(client, "scheduler_info", None)):
            raise ArgumentTypeError(f"DaskExecutor needs a dask.distributed.Client, got {type(client).__name__}")
        self.client = client
        self._owned_cluster = owned_cluster

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("client", "_owned_cluster"):
            raise AttributeError(name)
        return getattr(self.client, name)

    def close(self) -> None:
        """Close the client and the local cluster this executor started (if any)."""
        try:
            self.client.close()
        finally:
            if self._owned_cluster is not None:
                cluster, self._owned_cluster = self._owned_cluster, None
                cluster.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def place(self, grid, n_inputs: int, storage, chunk_pairs: int) -> Placement:
        if storage is not None:
            raise ArgumentTypeError(f"storage={storage!r} does not apply with a DaskExecutor: the post boxes stay "
                                    "on its workers (model.gather(storage=...) brings them here, on disk if need be)")
        M = max(1, n_inputs)
        check_cells_fit(grid, M, f"a model of {grid.n_cells:,} cells x {M:,} inputs, its post boxes on the workers,")
        return Placement(None, True, chunk_pairs)

    def build(self, plan: BuildPlan, recipe: BuildRecipe, placement: Placement, *, progress: Progress | None,
              model_class: type, fields: dict) -> "DistributedModel":
        grid = plan.grid
        chunk_states = plan.chunk_states(placement.chunk_pairs)
        chunks, futures, statistics, n_nonfinite, seconds = build_on_dask(self.client, plan, recipe, chunk_states,
                                                                          progress=progress)
        fields["parameters"]["n_nonfinite_pairs"] = n_nonfinite
        model = make_distributed_model(grid, plan.inputs, plan.active, chunks, futures, statistics,
                                       seconds=seconds, **fields)
        log.info("built %r in %.2f s on %d Dask workers", model, seconds, len(chunks))
        return model

    def __repr__(self) -> str:
        return f"DaskExecutor({self.client!r})"


class ChunkExecutor:
    """A Dask ``Client`` seen as a plain executor: chunks are computed on its workers and come
    back (``executor=ChunkExecutor(client)``), without caching the tasks' results on the
    scheduler (``pure=False``)."""

    def __init__(self, client) -> None:
        if isinstance(client, DaskExecutor):
            client = client.client
        self.client = client

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)


# -- Dask ----------------------------------------------------------------------------------------


def _require_dask():
    try:
        import distributed  # lazy: the optional Dask extra, loaded only when a cluster is used
    except ImportError as error:  # pragma: no cover - depends on the install
        raise ImportError("symcontrol's Dask support needs dask.distributed: pip install 'symcontrol[dask]'") \
            from error
    return distributed


def local_cluster(n_workers: int = 2, *, memory_limit: str | int | None = "auto", threads_per_worker: int = 1,
                  **kwargs) -> DaskExecutor:
    """A :class:`DaskExecutor` on a new ``LocalCluster`` on this machine (``n_workers``
    processes, each with ``memory_limit``): pass it as ``executor=``; its ``close()`` (or
    ``with``) closes the client and the cluster. ``.client`` is the ``dask.distributed.Client``."""
    distributed = _require_dask()
    cluster = distributed.LocalCluster(n_workers=n_workers, threads_per_worker=threads_per_worker,
                                       memory_limit=memory_limit, processes=True, dashboard_address=None,
                                       **kwargs)
    return DaskExecutor(distributed.Client(cluster), owned_cluster=cluster)


def connect(scheduler: str, *, n_workers: int = 2, memory_limit: str | int | None = "auto") -> DaskExecutor:
    """A :class:`DaskExecutor` on a running Dask scheduler (``"tcp://host:8786"``); ``"local"``
    starts a :func:`local_cluster` of ``n_workers`` workers with ``memory_limit`` each (closed
    with the executor)."""
    if scheduler == "local":
        return local_cluster(n_workers, memory_limit=memory_limit)
    distributed = _require_dask()
    return DaskExecutor(distributed.Client(scheduler))


def _peak_rss() -> int:
    # runs on a worker (sent by client.run)
    import resource  # lazy: POSIX only, so importing this module works everywhere

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024


def worker_peak_memory(client) -> list[int]:
    """Peak resident bytes of each worker process of ``client`` so far."""
    return list(client.run(_peak_rss).values())


class PostChunk:
    """A Dask actor: the post boxes of the states ``begin .. end - 1``, computed and kept on its
    worker, and the box tests of the fixed points on them."""

    def __init__(self, recipe: BuildRecipe, begin: int, end: int, chunk_states: int) -> None:
        self.begin, self.end = int(begin), int(end)
        start = time.perf_counter()
        self.rows, self.tally, self.n_nonfinite = recipe.plan().compute_range(self.begin, self.end, chunk_states)
        PLANS.pop(recipe.token, None)     # the whole range is built: the plan's per-cell arrays can go
        self.seconds = time.perf_counter() - start
        self.bad: np.ndarray | None = None
        self.tester = None

    def summary(self) -> tuple:
        return self.tally, self.n_nonfinite, self.rows.dtype.str, int(self.rows.nbytes), self.seconds

    def start(self, bad: np.ndarray, tester_args: tuple) -> int:
        """A fixed point begins: the replica of the bad cells, and the grid's box tester."""
        self.bad = np.array(bad, dtype=np.uint8)
        self.tester = BoxTester(*tester_args)
        return 0

    def check(self, changed: np.ndarray, values: np.ndarray, cands: np.ndarray, first: np.ndarray) -> np.ndarray:
        """Apply the bad cells' changes, then per candidate (ascending, in this chunk) the first
        input whose box holds no bad cell, or -1."""
        if changed.size:
            self.bad[changed] = values
        out, _ = self.tester.check(PostChunks(self.rows, base=self.begin), cands, self.bad, first)
        return out

    def rows_of(self, states: np.ndarray) -> np.ndarray:
        return self.rows[np.asarray(states, dtype=np.int64) - self.begin]

    def rows_range(self, begin: int, end: int) -> np.ndarray:
        return self.rows[int(begin) - self.begin:int(end) - self.begin]


class WorkerChunk(NamedTuple):
    """The states ``begin .. end - 1`` held by ``actor`` on ``worker``, stored as ``dtype`` in ``nbytes``."""

    begin: int
    end: int
    worker: str
    actor: Any
    dtype: np.dtype
    nbytes: int


def _balanced_ranges(active: np.ndarray, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous ranges of states with about equal numbers of active states."""
    N = active.size
    counts = np.cumsum(active, dtype=np.int64)
    total = int(counts[-1]) if N else 0
    cuts = [0]
    for k in range(1, parts):
        cut = int(np.searchsorted(counts, total * k // parts, side="left")) + 1
        cuts.append(min(max(cut, cuts[-1]), N))
    cuts.append(N)
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def workers_info(client) -> dict:
    """Every worker's entry of the scheduler's information (some Dask versions list 5 by default)."""
    try:
        return client.scheduler_info(n_workers=-1)["workers"]
    except TypeError:               # before n_workers existed, all were listed
        return client.scheduler_info()["workers"]


def build_on_dask(client, plan, recipe: BuildRecipe, chunk_states: int, *, progress=None):
    """Chunks computed on the workers of ``client`` and kept there: a :class:`DistributedModel`'s parts."""
    workers = sorted(workers_info(client))
    if not workers:
        raise ArgumentTypeError("the Dask client has no workers")
    start = time.perf_counter()
    ranges = _balanced_ranges(plan.active, len(workers))
    _check_worker_memory(client, plan, ranges, workers, chunk_states)
    recipe_future = client.scatter(recipe, broadcast=True)
    futures = [client.submit(PostChunk, recipe_future, b, e, chunk_states, actor=True, workers=[w],
                             allow_other_workers=False, pure=False)
               for (b, e), w in zip(ranges, workers)]
    actors = [f.result() for f in futures]
    summaries = [a.summary().result() for a in actors]
    tally = Tally(plan.grid.ndim)
    n_nonfinite = 0
    for part, nonfinite, *_ in summaries:
        tally.merge(part)
        n_nonfinite += nonfinite
    if progress is not None:
        progress("abstraction", plan.grid.n_cells, plan.grid.n_cells)
    chunks = [WorkerChunk(b, e, w, a, np.dtype(s[2]), s[3])
              for (b, e), w, a, s in zip(ranges, workers, actors, summaries)]
    return chunks, futures, tally.result(), n_nonfinite, time.perf_counter() - start


#: Share of a worker's ``memory_limit`` its post boxes and build chunk may take (Dask pauses a
#: worker at 80 % of its limit and restarts it at 95 %).
WORKER_SHARE = 0.7


def _check_worker_memory(client, plan, ranges, workers, chunk_states: int) -> None:
    """Refuse, before building, a share of post boxes above :data:`WORKER_SHARE` of its worker's
    ``memory_limit`` (naming the worker, the share and the limit)."""
    info = workers_info(client)
    n, M = plan.grid.ndim, plan.inputs.shape[0]
    for (b, e), w in zip(ranges, workers):
        limit = info.get(w, {}).get("memory_limit") or 0
        need = (e - b) * M * 2 * n + chunk_bytes(n, min(chunk_states, e - b) * M)
        if limit and need > WORKER_SHARE * limit:
            raise ModelSizeError(
                f"worker {w} would hold states {b:,}..{e - 1:,}: about {format_bytes(need)} of post boxes and "
                f"scratch, above {WORKER_SHARE:.0%} of its memory_limit of {format_bytes(limit)}; add workers, "
                "raise memory_limit, or use a coarser eta")


class RemotePosts:
    """``model.post`` of a :class:`DistributedModel`: rows fetched from the workers by state.

    ``post[states, ...]`` with an integer or an integer array first (what simulation and the
    audit read); a slice over all states would move the whole model here and is refused.
    """

    def __init__(self, model: "DistributedModel") -> None:
        self._model = model
        self.shape = (model.grid.n_cells, model.n_inputs, 2, model.grid.ndim)
        self.ndim = 4
        self.dtype = max((c.dtype for c in model.chunks), key=lambda d: d.itemsize)
        self.nbytes = sum(c.nbytes for c in model.chunks)

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        first = key[0]
        if isinstance(first, slice) or first is Ellipsis or first is None:
            raise ModelSizeError("the post boxes of a DistributedModel stay on the workers: index them by states "
                                 "(post[states, ...]) or call model.gather() for a local model")
        states = np.asarray(first)
        if states.dtype == bool or not np.issubdtype(states.dtype, np.integer):
            raise IndexError(f"a DistributedModel's post is indexed by integer states first, got {first!r}")
        N = self.shape[0]
        flat = states.reshape(-1).astype(np.int64)
        outside = (flat < -N) | (flat >= N)
        if outside.any():
            raise IndexError(f"state {int(flat[outside][0])} is out of range for {N:,} cells")
        flat = np.where(flat < 0, flat + N, flat)
        rows = np.empty((flat.size,) + self.shape[1:], dtype=self.dtype)
        for chunk in self._model.chunks:
            mine = np.flatnonzero((flat >= chunk.begin) & (flat < chunk.end))
            if mine.size:
                rows[mine] = chunk.actor.rows_of(flat[mine]).result()
        if len(key) == 1:
            return rows.reshape(states.shape + self.shape[1:])
        # the states index the fetched rows as they would index the whole array
        return rows[(np.arange(flat.size).reshape(states.shape),) + key[1:]]


class DistributedModel(SymbolicModel):
    """A :class:`~symcontrol.abstraction.model.SymbolicModel` whose post boxes stay on the workers of a
    Dask cluster (one contiguous range of states per worker). :func:`symcontrol.synthesize`
    solves it in rounds on the workers; :meth:`gather` makes a local model (in memory or on
    disk); ``post[states, ...]`` fetches the rows of some states."""

    def _set_post(self, post) -> None:
        pass

    @property
    def post(self):
        return RemotePosts(self)

    @property
    def post_storage(self) -> str:
        return "workers"

    def box_tests(self) -> "RemoteBoxTests":
        """The box test of one solve, in rounds on the workers that hold the boxes."""
        return RemoteBoxTests(self)

    @property
    def nbytes(self) -> int:
        return int(sum(c.nbytes for c in self.chunks) + self.active.nbytes)

    def gather(self, storage=None) -> SymbolicModel:
        """The same model in this process: post boxes in memory, or on disk (``storage``, see
        :mod:`symcontrol.abstraction.poststore`)."""
        directory, _ = storage_for(self.grid, self.n_inputs, storage)
        remote = RemotePosts(self)
        sink = PostSink(remote.shape, remote.dtype, directory, temporary=storage is None)
        row_bytes = max(1, math.prod(remote.shape[1:]) * remote.dtype.itemsize)
        step = max(1, min(poststore.CHUNK_BYTES, memory_budget() // 16) // row_bytes)
        try:
            for chunk in self.chunks:
                for b in range(chunk.begin, chunk.end, step):   # a piece at a time: never a worker's share here
                    sink.put(b, chunk.actor.rows_range(b, min(chunk.end, b + step)).result())
        except BaseException:
            sink.discard()
            raise
        post = sink.finish()
        return SymbolicModel(self.grid, self.inputs, post, self.active, tau=self.tau,
                             measurement_error=self.measurement_error, construction=self.construction,
                             parameters=self.parameters, provenance=self.provenance,
                             statistics=(self.n_enabled_pairs, self.n_transitions, self.reach_lower,
                                         self.reach_upper), seconds=self.seconds)

    def save(self, path, **kwargs):
        raise ModelSizeError("a DistributedModel's post boxes stay on the workers; save model.gather() "
                             "(model.gather(storage=directory) keeps them on disk)")

    @classmethod
    def load(cls, path, *, mmap: bool = False):
        """Refused: a file holds a model whose boxes are here (``SymbolicModel.load``)."""
        raise ArgumentTypeError("a DistributedModel is made on a cluster, not read from a file: "
                                "SymbolicModel.load(path) reads the model")

    def __reduce__(self):
        raise TypeError("a DistributedModel refers to actors of a running cluster and cannot be pickled; "
                        "send model.gather() instead")

    def __repr__(self) -> str:
        return super().__repr__().replace("SymbolicModel(", f"DistributedModel(workers={len(self.chunks)}, ", 1)



def make_distributed_model(grid, inputs, active, chunks, futures, statistics, **kwargs) -> DistributedModel:
    model = DistributedModel(grid, inputs, None, active, statistics=statistics, **kwargs)
    model.chunks = chunks
    model._futures = futures            # keeps the actors alive
    return model


# -- synthesis in rounds -------------------------------------------------------------------------


class RemoteBoxTests:
    """The box tests of one solve on a :class:`DistributedModel`: each round sends every worker the
    bad cells that changed since the last one (or the whole replica, when that is cheaper) and its
    candidates, and gathers the inputs found (see the module docstring)."""

    def __init__(self, model: DistributedModel) -> None:
        grid = model.grid
        self.chunks = model.chunks
        self.N = grid.n_cells
        self.tester_args = BoxTester.arguments(model)
        self.storage = f"{len(self.chunks)} dask workers"
        self.sent: np.ndarray | None = None
        self.bytes_sent = 0
        self.bytes_received = 0
        self.round_trips = 0
        self.round_seconds = 0.0

    def statistics(self) -> dict:
        return {"rounds_on_workers": self.round_trips, "bytes_sent": self.bytes_sent,
                "bytes_received": self.bytes_received, "seconds_in_rounds": round(self.round_seconds, 3)}

    def _send_replica(self) -> None:
        """Every worker gets the whole replica of the bad cells (and the grid's box tester)."""
        for future in [c.actor.start(self.sent, self.tester_args) for c in self.chunks]:
            future.result()
        self.bytes_sent += self.sent.nbytes * len(self.chunks)

    def first_free(self, cands: np.ndarray, bad: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, int]:
        start = time.perf_counter()
        changed = np.empty(0, dtype=np.int64)
        if self.sent is None:
            self.sent = np.array(bad, dtype=np.uint8)
            self._send_replica()
        else:
            changed = np.flatnonzero(bad != self.sent)
            self.sent[changed] = bad[changed]
            if changed.size * 9 > self.N:      # cheaper to send the whole replica (missions switch layers)
                self._send_replica()
                changed = np.empty(0, dtype=np.int64)
        values = self.sent[changed]
        cands, first, order = ascending(cands, first.astype(np.int32))
        cuts = np.searchsorted(cands, [c.begin for c in self.chunks] + [self.N], side="left")
        futures = []
        for k, chunk in enumerate(self.chunks):
            part = slice(int(cuts[k]), int(cuts[k + 1]))
            futures.append(chunk.actor.check(changed, values, cands[part], first[part]))
            self.bytes_sent += changed.nbytes + values.nbytes + cands[part].nbytes + first[part].nbytes
        out = np.concatenate([f.result() for f in futures]).astype(np.int32, copy=False)
        self.bytes_received += out.nbytes
        self.round_trips += 1
        self.round_seconds += time.perf_counter() - start
        return in_given_order(out, order), 0
