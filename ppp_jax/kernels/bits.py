"""Bit-packed grids: an ``(..., H, W)`` bool plane as ``(..., H, NW)`` uint32 words (bit = column).

Transit and push runs become Kogge-Stone occluded fills: ``log2(n)`` shift-and-mask steps move a
whole run of cells at once, 32 cells per machine word.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

WORD = 32


def n_words(width: int) -> int:
    return -(-width // WORD)


def pack(plane: jax.Array) -> jax.Array:
    """``(..., H, W) bool`` to ``(..., H, NW) uint32``.

    One word's columns at a time: padding a 48-wide plane to 64 and reshaping it made XLA copy
    it through a slow layout change (5x the whole port graph's packing time at 48x48)."""
    w = plane.shape[-1]
    words = []
    for lo in range(0, w, WORD):
        cols = plane[..., lo : lo + WORD].astype(jnp.uint32)
        shifts = jnp.arange(cols.shape[-1], dtype=jnp.uint32)
        words.append(jnp.sum(cols << shifts, axis=-1, dtype=jnp.uint32))
    return jnp.stack(words, axis=-1)


def unpack(words: jax.Array, width: int) -> jax.Array:
    """``(..., H, NW) uint32`` to ``(..., H, width) bool``."""
    bits = (words[..., None] >> jnp.arange(WORD, dtype=jnp.uint32)) & 1
    return bits.reshape(*words.shape[:-1], -1)[..., :width].astype(bool)


def test_bit(words: jax.Array, row: jax.Array, col: jax.Array) -> jax.Array:
    """Bit ``(row, col)`` of ``(..., H, NW)`` words (indices broadcast; must be inside)."""
    word = words[..., row, col // WORD]
    return ((word >> (col % WORD).astype(jnp.uint32)) & 1).astype(bool)


def shift_cols(x: jax.Array, k: int) -> jax.Array:
    """Move every bit ``k`` columns right (``k > 0``, towards higher columns) or left (``k < 0``)."""
    q, r = divmod(abs(k), WORD)
    nw = x.shape[-1]
    zeros = jnp.zeros_like(x[..., :1])
    if k > 0:
        if q:
            x = jnp.concatenate([jnp.zeros_like(x[..., : min(q, nw)]), x[..., : nw - q]], axis=-1)
        if r:
            carry = jnp.concatenate([zeros, x[..., :-1]], axis=-1) >> (WORD - r)
            x = (x << r) | carry
        return x
    if q:
        x = jnp.concatenate([x[..., q:], jnp.zeros_like(x[..., : min(q, nw)])], axis=-1)
    if r:
        carry = jnp.concatenate([x[..., 1:], zeros], axis=-1) << (WORD - r)
        x = (x >> r) | carry
    return x


def shift_rows(x: jax.Array, k: int) -> jax.Array:
    """Move every bit ``k`` rows down (``k > 0``) or up (``k < 0``); axis -2."""
    h = x.shape[-2]
    k = max(-h, min(h, k))
    zeros = jnp.zeros_like(x[..., : abs(k), :])
    if k > 0:
        return jnp.concatenate([zeros, x[..., : h - k, :]], axis=-2)
    if k < 0:
        return jnp.concatenate([x[..., -k:, :], zeros], axis=-2)
    return x


def shift(x: jax.Array, direction: int, k: int = 1) -> jax.Array:
    """Move bits ``k`` cells in ``direction`` (0..3 = u d l r)."""
    if direction == 0:
        return shift_rows(x, -k)
    if direction == 1:
        return shift_rows(x, k)
    return shift_cols(x, -k if direction == 2 else k)


def fill(seeds: jax.Array, ok: jax.Array, direction: int, extent: int) -> jax.Array:
    """Kogge-Stone occluded fill: ``seeds`` plus every cell reached by stepping in ``direction``
    through cells of ``ok`` (each entered cell must be ``ok``); ``extent`` bounds the run length."""
    gen, pro = seeds, jnp.broadcast_to(ok, seeds.shape)
    k = 1
    while k < extent:
        gen = gen | (pro & shift(gen, direction, k))
        pro = pro & shift(pro, direction, k)
        k *= 2
    return gen


def flood(seeds: jax.Array, free: jax.Array, height: int, width: int) -> jax.Array:
    """Cells reachable from ``seeds`` by 4-connected steps within ``free`` (packed planes)."""
    seeds = seeds & free

    def body(state):
        cur, _ = state
        new = cur
        for d in range(4):
            new = fill(new, free, d, height if d < 2 else width)
        return new, jnp.any(new != cur)

    out, _ = jax.lax.while_loop(lambda s: s[1], body, (seeds, jnp.bool_(True)))
    return out
