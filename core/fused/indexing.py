"""Compiling the kernel with plain array indices.

numba wraps every signed integer index (``i < 0 ? i + n : i``: a compare and a conditional move
per array access), and offers no option to turn it off (numba#1533, numba#3205); only an unsigned
index skips it, and numba's arithmetic makes any mixed expression signed again. The kernel reads
and writes its flat buffers at computed addresses, all offsets from 0, so the wrap is pure cost:
measured at 30 % of the kernel's time on the benchmark scenario (663 -> 457 us per sample).

``plain_indices`` compiles with numba's index fix-up reduced to the cast alone, for as long as it
holds numba's compiler lock (no other compilation in the process sees the change), and restores
it after. A numba without that hook compiles as usual: slower, the same results.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from numba import typeof
from numba.core import types
from numba.core.compiler_lock import global_compiler_lock
from numba.np import arrayobj


def _cast_only(context, builder, idxty, idx, size):
    """``arrayobj.fix_integer_index`` without the negative-index wrap."""
    return context.cast(builder, idx, idxty, types.intp)


@contextmanager
def plain_indices() -> Iterator[bool]:
    """Compile with plain indices inside the block; yields whether the hook was there."""
    with global_compiler_lock:
        original = getattr(arrayobj, "fix_integer_index", None)
        if original is None:
            yield False
            return
        arrayobj.fix_integer_index = _cast_only
        try:
            yield True
        finally:
            arrayobj.fix_integer_index = original


def compiled(dispatcher, *args):
    """``dispatcher`` compiled (or loaded from its cache) for the types of ``args``, with plain
    indices: the kernel's entry point is compiled this way before its first call."""
    sig = tuple(typeof(a) for a in args)
    if sig not in dispatcher.overloads:
        with plain_indices():
            dispatcher.compile(sig)
    return dispatcher
