"""Scale: models built and solved on a Dask cluster (``pip install "symcontrol[dask]"``).

:class:`~symcontrol.scale.dask.DaskExecutor` keeps a model's post boxes on the workers of a
cluster (:class:`~symcontrol.scale.dask.DistributedModel`, solved there in rounds);
:func:`~symcontrol.scale.dask.local_cluster` and :func:`~symcontrol.scale.dask.connect` give a
:class:`~symcontrol.scale.dask.DaskExecutor` (pass it as ``executor=``). ``sc.distributed`` is
:mod:`symcontrol.scale.dask`. This is the only place that knows Dask: it extends the abstraction layer (an
executor, a model, its box test) and imports nothing above synthesis. See ``docs/cluster.md``.
"""

from symcontrol.scale.dask import (
    ChunkExecutor,
    DaskExecutor,
    DistributedModel,
    connect,
    local_cluster,
    worker_peak_memory,
    workers_info,
)

__all__ = ["DaskExecutor", "ChunkExecutor", "DistributedModel", "connect", "local_cluster", "worker_peak_memory",
           "workers_info"]
