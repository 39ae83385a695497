"""The rubber's element kernels (:mod:`shoefem.fe.kernels.rubber`) over a whole body: the
elements in chunks of ``_CHUNK`` on :func:`~shoefem.threads.kernel_threads` threads, the
element matrices handed to a scatter chunk by chunk in element order (no (E, 24, 24)
array kept), the internal forces summed to the nodes (docs/fe.md, "Assembly").
"""

from __future__ import annotations

import numpy as np

from shoefem.fe.kernels.hexahedra import HexGeometry, scatter_vector
from shoefem.fe.kernels.rubber import dilatation_rate, hyperelastic_element, rubber_constants
from shoefem.threads import kernel_threads, thread_pool

_CHUNK = 1024   # elements per batch: 1024 beat 4096 by 10-20% (cache), 32x32x16 block


_WAVE = 4   # chunks per thread computed before they are consumed (scattered)


def _chunks(n: int, chunk: int) -> list[slice]:
    """The elements ``0..n`` in consecutive slices of at most ``chunk``, as many as a
    multiple of the kernel threads (fewer only when there are fewer elements), their
    lengths differing by one at most: on two threads the coarse lining's 3,328 elements in
    chunks of 1,024 left one thread a last chunk of 256 against the other's 1,024."""
    threads = kernel_threads()
    count = min(-(-max(-(-n // chunk), 1) // threads) * threads, n)
    bounds = np.arange(count + 1) * n // max(count, 1)
    return [slice(int(start), int(stop)) for start, stop in zip(bounds[:-1], bounds[1:])]


def _map_chunks(function, chunks, consume=None):
    """``function(index, chunk)`` for every chunk on :func:`kernel_threads` threads; with
    ``consume``, ``consume(chunk, result)`` runs in the calling thread, in chunk order, on
    waves of ``_WAVE * threads`` chunks: ``index % (_WAVE * threads)`` names a buffer that
    is free again once its chunk was consumed.

    A wave is computed in parallel and then consumed while the threads wait: a scatter by
    ``np.add.at`` holds the GIL, and overlapping it with the kernels (whose many short
    numpy calls each need the GIL) stalled them: in a trial on the fine roller under load,
    0.28-0.34 s of kernels on two threads took 0.56-0.67 s with the scatter alongside.
    """
    threads = min(kernel_threads(), len(chunks))
    wave = _WAVE * threads if consume is not None else max(len(chunks), 1)   # nothing to consume: one wave
    for first in range(0, len(chunks), wave):
        batch = list(enumerate(chunks[first:first + wave], start=first))
        if threads == 1:
            results = [function(index, chunk) for index, chunk in batch]
        else:
            results = list(thread_pool(threads).map(lambda job: function(*job), batch))
        if consume is not None:
            for (_, chunk), result in zip(batch, results):
                consume(chunk, result)


def assemble_body(geometry: HexGeometry, u_nodes: np.ndarray, *, formulation: str, tangent: bool,
                  material=None, mu: float | None = None, kappa: float | None = None, chunk: int = _CHUNK,
                  scatter=None, history=None, iso_scale=None, tangent_pressure: np.ndarray | None = None):
    """Nodal internal forces (N, 3) and element matrices (E, 24, 24) or None of the rubber
    ``material`` (or the Neo-Hookean one of ``mu``, ``kappa``), computed in chunks of
    ``chunk`` elements on :func:`kernel_threads` threads; ``history`` (E, Q, 3, 3), a
    fixed second Piola-Kirchhoff stress per point added to the rubber's (the viscous
    branches', :func:`shoefem.fe.kernels.rubber.hyperelastic_element`); ``iso_scale`` (E, Q),
    a factor on the isochoric constants per point (the steady rolling solve's).

    With ``scatter`` (and ``tangent``), ``scatter(elements, matrices)`` receives the element
    matrices of each chunk (a slice of the elements and an (e, 24, 24) array valid only
    during the call) in element order, in the calling thread, and no (E, 24, 24) array is
    kept: None is returned in its place (a summation in element order gives the numbers
    of the kept matrices scattered at once). ``tangent_pressure`` (E,), Pa: the mixed
    elements' pressures of the tangent (:func:`~shoefem.fe.kernels.rubber.hyperelastic_element`).
    """
    rubber = rubber_constants(material, mu=mu, kappa=kappa)
    n = geometry.n_elements
    residual = np.empty((n, 24))
    keep = tangent and scatter is None
    matrices = np.empty((n, 24, 24)) if keep else None
    buffers = None
    chunks = _chunks(n, chunk)
    if tangent and not keep:
        waves = min(_WAVE * kernel_threads(), len(chunks))
        size = max((part.stop - part.start for part in chunks), default=0)
        buffers = [np.empty((size, 24, 24)) for _ in range(waves)]

    def run(index, part):
        out = None
        if keep:
            out = matrices[part]
        elif tangent:
            out = buffers[index % len(buffers)][:part.stop - part.start]   # index % wave
        pressure = None if tangent_pressure is None else tangent_pressure[part]
        residual[part], K = hyperelastic_element(geometry, u_nodes, rubber=rubber, formulation=formulation,
                                                 tangent=tangent, elements=part, out=out, tangent_pressure=pressure,
                                                 history=None if history is None else history[part],
                                                 iso_scale=None if iso_scale is None else iso_scale[part])
        return K

    _map_chunks(run, chunks, scatter if tangent and not keep else None)
    return scatter_vector(geometry, residual, u_nodes.shape[0]), matrices


def body_dilatation(geometry: HexGeometry, u_nodes: np.ndarray, du_nodes: np.ndarray, *,
                    chunk: int = _CHUNK) -> tuple[np.ndarray, np.ndarray]:
    """The mixed elements' dilatation theta (E,) at ``u_nodes`` and its derivative along
    ``du_nodes`` (E,) (:func:`~shoefem.fe.kernels.rubber.dilatation_rate`), in chunks on
    :func:`kernel_threads` threads."""
    n = geometry.n_elements
    theta, rate = np.empty(n), np.empty(n)

    def run(_, part):
        theta[part], rate[part] = dilatation_rate(geometry, u_nodes, du_nodes, part)

    _map_chunks(run, _chunks(n, chunk))
    return theta, rate
