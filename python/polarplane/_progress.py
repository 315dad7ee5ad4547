"""Progress of long core calls: a caller's progress function, and a core
call run in a worker thread that reports its share done and stops on Ctrl-C."""

from __future__ import annotations

import concurrent.futures
import inspect
from collections.abc import Callable
from typing import Any

from . import _core

__all__ = ["counted", "progress_calls"]


def progress_calls(
    progress: Callable[..., Any] | None,
) -> tuple[Callable[[str], Any], Callable[[str, float], Any] | None]:
    """The stage call of ``progress`` (``progress(message)``), and its share
    call (``progress(message, done=share)``) if it has a parameter named
    ``done`` (opt-in: ``print`` or ``logging.info`` take more arguments too,
    but mean something else by them)."""
    if progress is None:
        return (lambda _msg: None), None
    try:
        takes = "done" in inspect.signature(progress).parameters
    except (TypeError, ValueError):  # no signature to read (some builtins)
        takes = False
    if not takes:
        return progress, None
    shares = progress
    return progress, lambda message, done: shares(message, done=done)


def counted(
    call: Callable[[Any], Any],
    tick: Callable[[str, float], Any] | None,
    message: str,
    before: int,
    total: int,
) -> Any:
    """``call(counter)``, where the core adds the receivers it finishes to
    ``counter``, run in a worker thread (the core releases the GIL) while
    this one waits: it calls ``tick(message, share done)`` every 0.1 s if
    given, the share counting ``before`` receivers already done out of
    ``total``, and on Ctrl-C (or any error of ``tick``) asks the core to stop
    after its current few receivers and re-raises at once, instead of
    waiting for the whole stage."""
    counter = _core.Counter()
    pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="polarplane")
    try:
        job = pool.submit(call, counter)
        while not concurrent.futures.wait([job], timeout=0.1).done:
            if tick is not None and total > 0:
                tick(message, min(1.0, (before + counter.value) / total))
        out = job.result()
    except BaseException:
        counter.stop()
        raise
    finally:
        pool.shutdown(wait=True)
    if tick is not None and total > 0:
        tick(message, min(1.0, (before + counter.value) / total))
    return out
