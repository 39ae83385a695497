"""Thread and BLAS policy of shoefem, in one place.

- The FE element kernels (and a few sparse products) run in a shared pool of
  :func:`kernel_threads` threads: ``SHOEFEM_THREADS``, else ``OMP_NUM_THREADS`` (Dask
  workers set it to 1, so parallel study cases do not oversubscribe the cores), else the
  usable cores.
- During an FE solve OpenBLAS runs on one thread (:func:`serial_openblas`): its spinning
  threads take the cores that MKL PARDISO's OpenMP threads and the kernel threads need.
  MKL keeps its threads.
- The car's time integration runs all BLAS on one thread (:func:`one_blas_thread`): its
  matrices are 8 x 8 to a few hundred square, where threads only add overhead.
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import ThreadPoolExecutor

__all__ = ["kernel_threads", "thread_pool", "serial_openblas", "one_blas_thread"]


def kernel_threads() -> int:
    """Threads of the element kernels: ``SHOEFEM_THREADS``, else ``OMP_NUM_THREADS`` (Dask
    workers set it to 1, so parallel cases do not oversubscribe the cores), else the
    usable cores.

    NumPy's batched matmul and einsum release the GIL, so chunks of elements run in
    parallel threads: the 32 x 32 x 16 block's tangent took 0.41 s on one thread and
    0.20 s on two (2-core machine, idle).
    """
    for name in ("SHOEFEM_THREADS", "OMP_NUM_THREADS"):
        value = os.environ.get(name)
        if value is not None:
            if not value.strip().isdigit() or int(value) < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
            return int(value)
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


_POOL: dict[int, ThreadPoolExecutor] = {}


def thread_pool(threads: int) -> ThreadPoolExecutor:
    """The process's shared pool of ``threads`` worker threads (kernels, sparse products)."""
    if threads not in _POOL:
        _POOL[threads] = ThreadPoolExecutor(threads, thread_name_prefix="shoefem-kernel")
    return _POOL[threads]


@contextlib.contextmanager
def serial_openblas():
    """Context (or decorator) that runs OpenBLAS, NumPy's and SciPy's BLAS, on one thread.

    Between its calls OpenBLAS's threads spin on the cores that MKL PARDISO's OpenMP
    threads and the element-kernel threads need. On the 32 x 32 x 16 block (2-core machine)
    a PARDISO substitution inside CG took 0.118 s on average with OpenBLAS on two threads
    and 0.078 s on one; the run took 23.0 s against 20.0 s. MKL keeps its threads.
    """
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:
        yield
        return
    with ThreadpoolController().select(internal_api="openblas").limit(limits=1):
        yield


def one_blas_thread():
    """Context that runs every BLAS (OpenBLAS, MKL) on one thread, or does nothing without
    threadpoolctl: small matrix products run far faster on one thread than on several."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")
