"""``default_rng(SeedSequence(seed, spawn_key=(i,))).random(D)`` for many ``i`` at once.

The ``random`` design draws each sample from a generator of its own (SPEC 7: the inputs of a
sample depend on its index only). numpy builds that generator at ~18 us a sample, 2-3 % of a
campaign's time at the kernel's rate; here the same three steps run over an array of indices
with numpy's integer arithmetic, bit for bit the same numbers:

1. ``SeedSequence``'s pool: the entropy words ``[seed words padded to 4, i]`` hashed and mixed
   (its ``mix_entropy``), then ``generate_state(4, uint64)`` (``numpy/random/bit_generator.pyx``);
2. ``PCG64``'s seeding from those words: ``state = 0, inc = 2 seq + 1``, a step, ``state +=
   initstate``, a step (``pcg64.h``, 128-bit arithmetic on pairs of uint64);
3. each draw a step and the XSL-RR output, ``(x >> 11) * 2^-53`` as ``Generator.random``.

Indices or seeds of more than 32 bits fall back to numpy's own objects.
"""

from __future__ import annotations

import numpy as np

_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_M32 = 0xFFFFFFFF
_POOL = 4
_MULT = (2549297995355413924, 4865540595714422341)          # PCG's 128-bit multiplier, (hi, lo)
U64 = np.uint64


def _hash_consts(n: int, init: int, mult: int) -> list[int]:
    """The hash constant at each of ``n`` successive hashes (it advances whatever the data)."""
    out, h = [], init
    for _ in range(n):
        out.append(h)
        h = (h * mult) & _M32
    return out


def _hashmix(value: np.ndarray, h: int, mult: int) -> np.ndarray:
    h2 = (h * mult) & _M32
    v = ((value ^ U64(h)) * U64(h2)) & U64(_M32)
    return v ^ (v >> U64(16))


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    r = (U64(_MIX_L) * x - U64(_MIX_R) * y) & U64(_M32)
    return r ^ (r >> U64(16))


def _pool(seed_words: list[int], index: np.ndarray) -> list[np.ndarray]:
    """SeedSequence's mixed pool of 4 uint32 words (held in uint64) for each index."""
    entropy = [np.full(index.shape, w, U64) for w in seed_words + [0] * (_POOL - len(seed_words))]
    entropy.append(index.astype(U64))
    consts = iter(_hash_consts(_POOL + _POOL * (_POOL - 1) + (len(entropy) - _POOL) * _POOL, _INIT_A, _MULT_A))
    mixer = [_hashmix(entropy[i], next(consts), _MULT_A) for i in range(_POOL)]
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                mixer[dst] = _mix(mixer[dst], _hashmix(mixer[src], next(consts), _MULT_A))
    for src in range(_POOL, len(entropy)):
        for dst in range(_POOL):
            mixer[dst] = _mix(mixer[dst], _hashmix(entropy[src], next(consts), _MULT_A))
    return mixer


def _state_words(pool: list[np.ndarray]) -> list[np.ndarray]:
    """``generate_state(4, uint64)``: four uint64 words from 8 hashed uint32 draws of the pool."""
    consts = _hash_consts(8, _INIT_B, _MULT_B)
    w32 = [_hashmix(pool[k % _POOL], consts[k], _MULT_B) for k in range(8)]
    return [w32[2 * k] | (w32[2 * k + 1] << U64(32)) for k in range(4)]


def _mul64(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 128-bit product of uint64 arrays as (hi, lo)."""
    m = U64(_M32)
    a0, a1, b0, b1 = a & m, a >> U64(32), b & m, b >> U64(32)
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> U64(32)) + (p01 & m) + (p10 & m)
    hi = p11 + (p01 >> U64(32)) + (p10 >> U64(32)) + (mid >> U64(32))
    return hi, a * b


def _step(hi: np.ndarray, lo: np.ndarray, inc_hi: np.ndarray, inc_lo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``state * MULT + inc`` modulo 2^128."""
    mh, ml = U64(_MULT[0]), U64(_MULT[1])
    ph, pl = _mul64(lo, np.full_like(lo, ml))
    ph = ph + hi * ml + lo * mh
    lo2 = pl + inc_lo
    return ph + inc_hi + (lo2 < pl).astype(U64), lo2


def uniforms(seed: int, index: np.ndarray, D: int) -> np.ndarray:
    """``(k, D)``: row r is ``default_rng(SeedSequence(seed, spawn_key=(index[r],))).random(D)``."""
    index = np.asarray(index, np.int64)
    if len(index) == 0:
        return np.zeros((0, D))
    if seed < 0 or seed > _M32 or index.min() < 0 or index.max() > _M32:
        return np.stack([np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(i),))).random(D)
                         for i in index])
    with np.errstate(over="ignore"):
        s = _state_words(_pool([seed], index))
        init_hi, init_lo, seq_hi, seq_lo = s
        inc_hi = (seq_hi << U64(1)) | (seq_lo >> U64(63))
        inc_lo = (seq_lo << U64(1)) | U64(1)
        zero = np.zeros_like(init_lo)
        hi, lo = _step(zero, zero, inc_hi, inc_lo)
        lo2 = lo + init_lo
        hi, lo = _step(hi + init_hi + (lo2 < lo).astype(U64), lo2, inc_hi, inc_lo)
        out = np.empty((len(index), D))
        for d in range(D):
            hi, lo = _step(hi, lo, inc_hi, inc_lo)
            x, rot = hi ^ lo, hi >> U64(58)
            x = (x >> rot) | (x << ((U64(64) - rot) & U64(63)))
            out[:, d] = (x >> U64(11)) * (2.0 ** -53)
    return out
