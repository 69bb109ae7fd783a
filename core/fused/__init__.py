"""A compiled (numba) kernel of the whole stepping loop, behind ``core.simulate.simulate``.

The numpy path of ``core.simulate`` is the reference: this package runs the same model, the same
step rule, events and metrics one sample at a time in compiled code, and the tests hold the two
to the same results. Single samples the kernel hands back (non-finite states, redundant
constraint sets) run on the numpy path.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from core.fused.cache import cache_dir
from core.model import Model, Params

__all__ = ["RUNNING", "cache_dir", "integrate"]

# the running arrays of core.simulate that the kernel reads and writes, in stepper.Out's order
RUNNING = ("t", "y", "steps", "release", "cl_min", "cl_time", "f_max", "m_max", "drift", "drift_rot", "work",
           "frame", "load_max", "load_min")


# samples per parameter block: the block of 1e5 samples was 290 MB, built in 2 s (4 % of the run,
# mostly first-touch page faults); 4096 rows (12 MB for the benchmark scenario) are reused warm
CHUNK = 4096
# with a stop check, blocks of samples that take about this long (s): the first block is one
# sample, the next ones sized by the rate so far (a sample of a 20 s kick-off takes 40 ms, one of
# a 2 s one 0.5 ms), so a stop is seen within a block and a sample
STOP_SECONDS = 0.1


def integrate(model: Model, params: Params, idx: np.ndarray, out: dict[str, np.ndarray],
              check: Callable[[], None] | None = None,
              history: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run samples ``idx (M,)`` of the batch in the arrays of ``out``, in place.

    ``out`` maps the names of ``RUNNING`` to the running arrays of ``core.simulate`` (``t (B,)``,
    ``y (B, N, 13)`` holding the initial states, ``steps``, ``cl_min``/``cl_time (B, P)``, and
    ``release``/``f_max``/``m_max``/``drift (B, L + U)``, ``load_max``/``load_min (B, L + U, 6)``, joints
    then bushings), initialised as
    that path initialises them. ``history (B,)`` marks the samples whose history points are
    recorded. Returns the positions in ``idx`` that must be rerun by the numpy path, and the
    recorded points (``stepper.Hist``'s fields but ``on`` and ``n``, ``(k, ...)`` in record
    order, the handed-back samples' points left out). ``check()``, called before every block
    of samples (blocks of about ``STOP_SECONDS`` with a check), may raise to abandon the run.
    """
    from core.fused import layout, stepper  # here, not at import: the element modules import this package
    from core.fused.indexing import compiled

    idx = np.ascontiguousarray(idx, np.int64)
    status = np.zeros(params.batch, np.int64)
    o = stepper.Out(status=status, **{name: out[name] for name in RUNNING})
    hist = _history_buffers(model, params.batch, idx, history)
    w = kernel = None
    lo, block = 0, CHUNK if check is None else 1
    page = hi = 0       # the parameter rows of idx[page:hi], built CHUNK at a time (memory), not per block
    while lo < len(idx):
        if check is not None:
            check()
        if lo >= hi:
            page, hi = lo, min(lo + CHUNK, len(idx))
            part = idx[page:hi]
            whole = len(part) == params.batch and bool(np.all(part == np.arange(params.batch)))
            P, st = layout.build(model, params if whole else params.take(part))   # a copy only of a part
            w = layout.work(model, st) if w is None else w
        end = min(lo + block, hi)
        rows = idx[lo:end]
        args = (rows, P[lo - page:end - page], st, w, o, hist)
        # the types are the same for every block: the signature is looked up once (0.3 ms)
        kernel = compiled(stepper.run, *args) if kernel is None else kernel
        start = time.perf_counter()
        kernel(*args)
        lo = end
        if check is not None:
            per_sample = (time.perf_counter() - start) / len(rows)
            block = int(min(CHUNK, max(1.0, STOP_SECONDS / max(per_sample, 1e-9))))
    deferred = np.flatnonzero(status[idx] == stepper.DEFER)
    n = int(hist.n[0])
    kept = ~np.isin(hist.sample[:n], idx[deferred])
    return deferred, {name: getattr(hist, name)[:n][kept] for name in stepper.Hist._fields if name not in ("on", "n")}


def _history_buffers(model: Model, B: int, idx: np.ndarray, history: np.ndarray | None):
    """Empty ``stepper.Hist`` buffers for the history samples among ``idx``: a sample records at
    most one point per history interval, plus the first and the last."""
    from core.fused import stepper

    on = np.zeros(B, np.bool_) if history is None else np.ascontiguousarray(history, np.bool_)
    H = int(on[idx].sum()) * (int(np.ceil(model.t_end / model.history_dt)) + 2)
    J = model.n_joint + len(model.bushing_names)
    return stepper.Hist(on=on, n=np.zeros(1, np.int64), sample=np.zeros(H, np.int64), t=np.zeros(H),
                        y=np.zeros((H, model.n_body, 13)), frame=np.zeros((H, 3)), force=np.zeros((H, J)),
                        moment=np.zeros((H, J)), load=np.zeros((H, J, 6)), clearance=np.zeros((H, model.clearance.n_pair)))
