"""Shared pieces of the benchmark scripts: the timing of back-to-back jitted calls, and (from
`jaxrod._reference.results`, shared with the validation scripts) the description of the machine a result
was measured on and the writing of a result file."""

from __future__ import annotations

import time

import jax


def machine_info() -> dict:
    """`jaxrod._reference.results.machine_info`, imported on use: a tree comparison's worker imports this
    module with another tree's jaxrod on its path, which need not have `jaxrod._reference`."""
    from jaxrod._reference.results import machine_info

    return machine_info()


def write_json(path, data) -> None:
    """`jaxrod._reference.results.write_json`, imported on use (see `machine_info`)."""
    from jaxrod._reference.results import write_json

    write_json(path, data)


__all__ = ["machine_info", "per_call_time", "time_repeat", "write_json"]


def time_repeat(fn, args: tuple, n: int) -> float:
    """Wall time of n back-to-back calls `fn(*args)`, blocking on the last result."""
    t0 = time.perf_counter()
    for _ in range(n):
        out = fn(*args)
    jax.block_until_ready(out)
    return time.perf_counter() - t0


def per_call_time(fn, args: tuple, min_s: float, warm: int) -> float:
    """Seconds per call of `fn(*args)`, after `warm` warm-up calls: n doubles until n calls last at least
    `min_s` (the calibration of the scripts' inner repeat counts)."""
    time_repeat(fn, args, warm)
    n = 1
    while (t := time_repeat(fn, args, n)) < min_s:
        n *= 2
    return t / n


def interleave(calls: dict, repeats: int) -> dict:
    """Wall times of each call of `calls` (a dict of no-argument functions, each blocked on), `repeats`
    times, the order alternating from repeat to repeat: `{name: [seconds, ...]}`, for paired ratios."""
    names = list(calls)
    times = {k: [] for k in names}
    for r in range(repeats):
        for k in names if r % 2 == 0 else names[::-1]:
            t0 = time.perf_counter()
            jax.block_until_ready(calls[k]())
            times[k].append(time.perf_counter() - t0)
    return times
