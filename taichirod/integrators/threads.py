"""A batch's rods spread over the CPU's threads, a rod a block of Taichi's parallel loop.

Taichi's CPU backend cuts a kernel's outermost range-for into blocks of at least 512
iterations and gives a block to one thread, so a loop over fewer than 512 rods runs on one
thread: the push diagram's 39 rods used one of this machine's two cores. The integrators' rod
loops therefore run over ``iterations(R)``, and an iteration k that ``holds(k)`` advances rod
``k // SPREAD`` (the others are empty, ~1 ns each). Measured on a toy kernel of 39 rods:
1.78 s on one thread, 0.90 s spread over two.
"""
import taichi as ti

SPREAD = 512
"""Taichi's least block (runtime cpu_parallel_range_for: max(512, items / (threads * 32)))."""


def iterations(R: int) -> int:
    """The rod loop's iterations for a batch of R rods (one rod needs no spreading)."""
    return R * SPREAD if R > 1 else 1


@ti.func
def holds(k):
    """Whether iteration k holds a rod (rod k // SPREAD)."""
    return k % SPREAD == 0
