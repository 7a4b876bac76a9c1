"""Running `accumulate`'s chunk tasks: on the active dask.distributed client, or on dask's
local threads inside a worker or when a thread count is asked for, with a progress bar."""

from __future__ import annotations


def compute_tasks(tasks, progress: bool, num_workers: int | None):
    """Run the chunk tasks: on the active dask.distributed client if there is one (and no
    thread count was asked for), else on dask's local threads; a tqdm bar if asked.

    Parameters
    ----------
    tasks : list of dask.delayed
        The chunk tasks (keys starting ``polyshear-chunk`` tick the local bar).
    progress : bool
        Show a progress bar.
    num_workers : int or None
        Local threads; None: the active client, else dask's default.

    Returns
    -------
    tuple or list
        The tasks' results, in order.
    """
    import dask

    client = None
    if num_workers is None and not inside_dask_worker():
        try:
            from distributed import get_client

            client = get_client()
        except (ImportError, ValueError):  # ValueError: no client is running
            client = None
    if client is not None:
        from distributed import as_completed
        from tqdm.auto import tqdm  # a widget in notebooks

        futures = client.compute(tasks)
        if progress:
            for _ in tqdm(as_completed(futures), total=len(futures), desc="analyze", unit="chunk"):
                pass
        return client.gather(futures)
    kwargs = {} if num_workers is None else dict(scheduler="threads", num_workers=num_workers)
    with ProgressBar(len(tasks), progress):
        return dask.compute(*tasks, **kwargs)


def inside_dask_worker() -> bool:
    """True inside a dask.distributed task: submitting subtasks from there to the same
    cluster would wait forever on a one-thread worker, so local threads are used instead.

    Returns
    -------
    bool
        Whether this code runs in a dask.distributed worker.
    """
    try:
        from distributed import get_worker

        get_worker()
        return True
    except (ImportError, ValueError):
        return False


class ProgressBar:
    """tqdm bar ticking on every finished chunk task of the local dask schedulers.

    Parameters
    ----------
    total : int
        Number of chunk tasks.
    enabled : bool
        Show the bar (False: a no-op context).
    """

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = total, enabled

    def __enter__(self):
        if not self.enabled:
            return self
        from dask.callbacks import Callback
        from tqdm.auto import tqdm  # a widget in notebooks

        bar = tqdm(total=self.total, desc="analyze", unit="chunk")

        class _Tick(Callback):
            def _posttask(self, key, result, dsk, state, worker_id):
                if str(key).startswith("polyshear-chunk"):
                    bar.update(1)

        self.bar, self.cb = bar, _Tick()
        self.cb.__enter__()
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.cb.__exit__(*exc)
            self.bar.close()
        return False


__all__ = ["ProgressBar", "compute_tasks", "inside_dask_worker"]
