"""A compiled (numba) kernel of the whole stepping loop, behind ``core.simulate.simulate``.

The numpy path of ``core.simulate`` is the reference: this package runs the same model, the same
step rule, events and metrics one sample at a time in compiled code, and the tests hold the two
to the same results. Models with aerodynamic tables or bushings run on the numpy path
(``unsupported`` says why), and so do single samples the kernel hands back (non-finite states,
redundant constraint sets).
"""

from __future__ import annotations

import numpy as np

from core.fused import layout, stepper
from core.fused.layout import unsupported
from core.model import Model, Params

__all__ = ["integrate", "unsupported"]


def integrate(model: Model, params: Params, idx: np.ndarray, y0: np.ndarray, out: dict) -> np.ndarray:
    """Run samples ``idx (M,)`` of the batch from ``y0 (B, N, 13)`` into the arrays of ``out``.

    ``out`` holds the running arrays of ``core.simulate`` (``t (B,)``, ``y (B, N, 13)``,
    ``steps``, ``release (B, L)``, ``cl_min``/``cl_time (B, P)``, ``f_max``/``m_max``/``drift
    (B, L)``), initialised as that path initialises them. Returns the positions in ``idx`` that
    must be rerun by the numpy path.
    """
    status = np.zeros(params.batch, np.int64)
    o = stepper.Out(out["t"], out["y"], status, out["steps"], out["release"], out["cl_min"], out["cl_time"],
                    out["f_max"], out["m_max"], out["drift"])
    out["y"][:] = y0
    p, st = layout.build(model, params)
    stepper.run(np.ascontiguousarray(idx, np.int64), p, st, o)
    return np.flatnonzero(status[idx] == stepper.DEFER)
