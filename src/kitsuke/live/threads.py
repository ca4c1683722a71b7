"""Two pipelined stages on two threads, with a bounded hand-off between them.

Stage A (capture + pose estimation) runs on a daemon worker thread over the
source; stage B (correction, cloth, rendering, display) runs on the calling
thread, where the OpenGL context lives. While B works on frame n, A works on
frame n + 1.

Live cameras use ``drop=True``: the hand-off keeps only the newest results,
so when B falls behind the stale ones are discarded (counted in
``RunStats.dropped``) and latency stays bounded. Video files use
``drop=False``: A waits for B, one output per input.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np

from kitsuke.source.frames import Frame

T = TypeVar("T")

_POLL_S = 0.02  # how often the caller's thread looks at the ``stop`` event
_JOIN_S = 2.0  # longest wait for the worker to notice a stop


@dataclass
class RunStats:
    """What a pipeline run did.

    Attributes
    ----------
    frames_in
        Frames taken from the source.
    frames_out
        Frames stage B finished.
    dropped
        Frames taken but never finished by B (stale results discarded by
        ``drop=True``, or in flight when the run stopped);
        ``frames_out + dropped == frames_in``.
    latency_ms
        (frames_out,) float, per output frame: ``Frame.captured_s`` to the end
        of stage B, milliseconds.
    wall_s
        Duration of the run, seconds.
    stop_reason
        "source ended", "stopped" (stage B returned False or ``stop`` was
        set), or the source's own ``stop_reason`` when it ended for a reason
        (e.g. "camera stopped delivering frames after 120 frames (...)").
    skipped_at_source
        Frames the source itself skipped for being late, never taken (the
        ``dropped`` of a ``realtime`` video file or a keep-latest camera; 0 for a
        source that does not count them).
    statuses
        What stage B made of its frames, frames by status (the try-on's ``dressed``,
        ``no person``, ...; filled in by the caller, empty where it does not count them).
    """

    frames_in: int
    frames_out: int
    dropped: int
    latency_ms: np.ndarray
    wall_s: float
    stop_reason: str
    skipped_at_source: int = 0
    statuses: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict:
        """Plain numbers for reports: fps (frames_out / wall_s), latency median / p95 / max in ms.

        Latency entries are None when no frame came out.
        """
        lat = np.asarray(self.latency_ms, float)
        has = lat.size > 0
        return {
            "frames_in": self.frames_in,
            "frames_out": self.frames_out,
            "dropped": self.dropped,
            "skipped_at_source": self.skipped_at_source,
            "fps": self.frames_out / self.wall_s if self.wall_s > 0 else 0.0,
            "latency_ms_median": float(np.median(lat)) if has else None,
            "latency_ms_p95": float(np.percentile(lat, 95)) if has else None,
            "latency_ms_max": float(lat.max()) if has else None,
            "wall_s": self.wall_s,
            "stop_reason": self.stop_reason,
            "statuses": dict(self.statuses),
        }


@dataclass
class _Handoff(Generic[T]):
    """Bounded hand-off from the worker to the caller; all fields guarded by ``cond``."""

    size: int
    drop: bool
    cond: threading.Condition = field(default_factory=threading.Condition)
    items: deque = field(default_factory=deque)
    dropped: int = 0
    closed: bool = False  # the caller stopped: puts are refused
    done: bool = False  # the worker finished
    error: BaseException | None = None

    def put(self, item: tuple[Frame, T]) -> bool:
        """Hand over one item (newest-only or blocking); False once the caller has stopped."""
        with self.cond:
            if self.drop:
                while len(self.items) >= self.size and not self.closed:
                    self.items.popleft()
                    self.dropped += 1
            else:
                while len(self.items) >= self.size and not self.closed:
                    self.cond.wait()
            if self.closed:
                self.dropped += 1
                return False
            self.items.append(item)
            self.cond.notify_all()
            return True

    def get(self, timeout_s: float) -> tuple[Frame, T] | None:
        """The oldest item, or None when there is none within ``timeout_s`` or the worker is done."""
        with self.cond:
            if not self.items and not self.done:
                self.cond.wait(timeout_s)
            if self.items and self.error is None:
                item = self.items.popleft()
                self.cond.notify_all()
                return item
            return None

    def finish(self, error: BaseException | None) -> None:
        with self.cond:
            self.done = True
            self.error = error
            self.cond.notify_all()

    def close(self) -> None:
        """Refuse further items; what is left counts as dropped."""
        with self.cond:
            self.closed = True
            self.dropped += len(self.items)
            self.items.clear()
            self.cond.notify_all()


def _close_source(source: object) -> None:
    close = getattr(source, "close", None)
    if callable(close):
        close()


def _worker(
    items: Iterable,
    stage: Callable,
    handoff: _Handoff,
    stop: threading.Event | None,
    counts: dict,
    first: bool,
    upstream: _Handoff | None,
) -> None:
    """One stage over its input until it ends, the caller stops, or an exception.

    The first stage reads frames from the source (``stage(frame)``); a later
    one reads ``(frame, result)`` from the stage before (``stage(frame, result)``).
    """
    error: BaseException | None = None
    try:
        for item in items:
            if first:
                counts["frames_in"] += 1
            if handoff.closed or (stop is not None and stop.is_set()):
                with handoff.cond:
                    handoff.dropped += 1
                break
            frame, result = (item, stage(item)) if first else (item[0], stage(*item))
            if not handoff.put((frame, result)):
                break
        else:
            if first:
                counts["source_ended"] = True
    except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
        error = exc
    finally:
        if first:
            try:
                _close_source(items)
            except BaseException as exc:  # noqa: BLE001 - as above
                error = error or exc
            counts["source_closed"] = True
        elif upstream is not None:
            upstream.close()  # the stage before stops too
        handoff.finish(error)


def _drain(handoff: _Handoff, stop: threading.Event | None):
    """The items of ``handoff`` until its worker is done; its error re-raised here."""
    while True:
        if stop is not None and stop.is_set():
            return
        item = handoff.get(_POLL_S)
        if item is not None:
            yield item
            continue
        with handoff.cond:
            if handoff.done and (handoff.error is not None or not handoff.items):
                if handoff.error is not None:
                    raise handoff.error
                return


def run_pipeline(
    source: Iterable[Frame],
    stage_a: Callable[[Frame], T],
    stage_b: Callable[[Frame, T], object],
    drop: bool = True,
    stop: threading.Event | None = None,
    queue_size: int = 1,
) -> RunStats:
    """Run stage A on a worker thread and stage B on this thread, pipelined.

    ``run_stages`` with one worker stage; see there.
    """
    return run_stages(source, [stage_a], stage_b, drop=drop, stop=stop, queue_size=queue_size)


def run_stages(
    source: Iterable[Frame],
    workers: Sequence[Callable],
    final: Callable[[Frame, Any], object],
    drop: bool = True,
    stop: threading.Event | None = None,
    queue_size: int = 1,
) -> RunStats:
    """Run ``workers`` each on its own thread, chained, and ``final`` on this thread.

    While ``final`` works on frame n, the last worker works on n + 1, the
    one before on n + 2 ...

    Parameters
    ----------
    source
        Frames (a CameraSource, VideoFileSource, list, generator ...); closed
        at the end when it has ``close()``.
    workers
        ``workers[0](frame) -> r0`` (capture side, pose), then
        ``workers[k](frame, r_{k-1}) -> r_k``, each on a worker thread.
    final
        ``final(frame, r_last)``, on the calling thread; returning False
        stops the run (anything else, None or a frame, goes on).
    drop
        True: every hand-off keeps only the newest ``queue_size`` results,
        discarding stale ones (live camera). False: each stage waits for the
        next (one output per input).
    stop
        Set from anywhere to stop the run; looked at every ~20 ms.
    queue_size
        Results waiting between two stages, at least 1.

    Returns
    -------
    RunStats; ``dropped`` counts the frames discarded at any hand-off.

    Raises
    ------
    BaseException
        An exception raised by a stage, by iterating the source or by
        ``final`` is re-raised here (same object, same type) once the workers
        have stopped.
    """
    if queue_size < 1:
        raise ValueError(f"queue_size must be at least 1, got {queue_size}")
    if not workers:
        raise ValueError("need at least one worker stage")
    handoffs: list[_Handoff[tuple[Frame, object]]] = [_Handoff(int(queue_size), bool(drop)) for _ in workers]
    counts = {"frames_in": 0, "source_ended": False, "source_closed": False}
    threads = []
    for k, stage in enumerate(workers):
        items = source if k == 0 else _drain(handoffs[k - 1], stop)
        threads.append(threading.Thread(
            target=_worker,
            args=(items, stage, handoffs[k], stop, counts, k == 0, handoffs[k - 1] if k else None),
            name=f"kitsuke-stage-{k}",
            daemon=True,
        ))
    last = handoffs[-1]
    latencies: list[float] = []
    stopped = False
    start_s = time.perf_counter()
    for t in threads:
        t.start()
    try:
        while True:
            if stop is not None and stop.is_set():
                stopped = True
                break
            item = last.get(_POLL_S)
            if item is None:
                with last.cond:
                    if last.done and (last.error is not None or not last.items):
                        break
                continue
            frame, result = item
            keep = final(frame, result)
            latencies.append((time.perf_counter() - frame.captured_s) * 1000.0)
            if keep is False:
                stopped = True
                break
    finally:
        for h in reversed(handoffs):
            h.close()
        for t in reversed(threads):
            t.join(_JOIN_S)
        if threads[0].is_alive() and not counts["source_closed"]:
            # the first worker is stuck inside the source: closing it may free it
            with contextlib.suppress(Exception):  # best effort; the worker is a daemon
                _close_source(source)
            threads[0].join(_JOIN_S)
    wall_s = time.perf_counter() - start_s
    for h in handoffs:  # the first error in data order (an upstream one travels down)
        if h.error is not None:
            raise h.error
    if stopped or not counts["source_ended"]:
        reason = "stopped"
    else:
        reason = str(getattr(source, "stop_reason", "") or "source ended")
    dropped = 0
    for h in handoffs:
        with h.cond:
            dropped += h.dropped
    return RunStats(
        frames_in=counts["frames_in"],
        frames_out=len(latencies),
        dropped=dropped,
        latency_ms=np.asarray(latencies, float),
        wall_s=wall_s,
        stop_reason=reason,
        skipped_at_source=int(getattr(source, "dropped", 0) or 0),
    )
