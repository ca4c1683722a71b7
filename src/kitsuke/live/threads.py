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
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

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
    """

    frames_in: int
    frames_out: int
    dropped: int
    latency_ms: np.ndarray
    wall_s: float
    stop_reason: str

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
            "fps": self.frames_out / self.wall_s if self.wall_s > 0 else 0.0,
            "latency_ms_median": float(np.median(lat)) if has else None,
            "latency_ms_p95": float(np.percentile(lat, 95)) if has else None,
            "latency_ms_max": float(lat.max()) if has else None,
            "wall_s": self.wall_s,
            "stop_reason": self.stop_reason,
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
    source: Iterable[Frame],
    stage_a: Callable[[Frame], T],
    handoff: _Handoff[T],
    stop: threading.Event | None,
    counts: dict,
) -> None:
    """Stage A over the source until it ends, the caller stops, or an exception."""
    error: BaseException | None = None
    try:
        for frame in source:
            counts["frames_in"] += 1
            if handoff.closed or (stop is not None and stop.is_set()):
                with handoff.cond:
                    handoff.dropped += 1
                break
            result = stage_a(frame)
            if not handoff.put((frame, result)):
                break
        else:
            counts["source_ended"] = True
    except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
        error = exc
    finally:
        try:
            _close_source(source)
        except BaseException as exc:  # noqa: BLE001 - as above
            error = error or exc
        counts["source_closed"] = True
        handoff.finish(error)


def run_pipeline(
    source: Iterable[Frame],
    stage_a: Callable[[Frame], T],
    stage_b: Callable[[Frame, T], bool | None],
    drop: bool = True,
    stop: threading.Event | None = None,
    queue_size: int = 1,
) -> RunStats:
    """Run stage A on a worker thread and stage B on this thread, pipelined.

    Parameters
    ----------
    source
        Frames (a CameraSource, VideoFileSource, list, generator ...); closed
        at the end when it has ``close()``.
    stage_a
        ``stage_a(frame) -> result``, on the worker thread (capture side, pose).
    stage_b
        ``stage_b(frame, result)``, on the calling thread; returning False
        stops the run (None or True goes on).
    drop
        True: keep only the newest ``queue_size`` results, discarding stale
        ones (live camera). False: stage A waits for B (one output per input).
    stop
        Set from anywhere to stop the run; looked at every ~20 ms.
    queue_size
        Results waiting between the stages, at least 1.

    Returns
    -------
    RunStats

    Raises
    ------
    BaseException
        An exception raised by stage A, by iterating the source or by stage B
        is re-raised here (same object, same type) once the worker has stopped.
    """
    if queue_size < 1:
        raise ValueError(f"queue_size must be at least 1, got {queue_size}")
    handoff: _Handoff[T] = _Handoff(int(queue_size), bool(drop))
    counts = {"frames_in": 0, "source_ended": False, "source_closed": False}
    worker = threading.Thread(
        target=_worker,
        args=(source, stage_a, handoff, stop, counts),
        name="kitsuke-stage-a",
        daemon=True,
    )
    latencies: list[float] = []
    stopped = False
    start_s = time.perf_counter()
    worker.start()
    try:
        while True:
            if stop is not None and stop.is_set():
                stopped = True
                break
            item = handoff.get(_POLL_S)
            if item is None:
                with handoff.cond:
                    if handoff.done and (handoff.error is not None or not handoff.items):
                        break
                continue
            frame, result = item
            keep = stage_b(frame, result)
            latencies.append((time.perf_counter() - frame.captured_s) * 1000.0)
            if keep is False:
                stopped = True
                break
    finally:
        handoff.close()
        worker.join(_JOIN_S)
        if worker.is_alive() and not counts["source_closed"]:
            # the worker is stuck inside the source: closing it may free it
            with contextlib.suppress(Exception):  # best effort; the worker is a daemon
                _close_source(source)
            worker.join(_JOIN_S)
    wall_s = time.perf_counter() - start_s
    if handoff.error is not None:
        raise handoff.error
    if stopped or not counts["source_ended"]:
        reason = "stopped"
    else:
        reason = str(getattr(source, "stop_reason", "") or "source ended")
    with handoff.cond:
        dropped = handoff.dropped
    return RunStats(
        frames_in=counts["frames_in"],
        frames_out=len(latencies),
        dropped=dropped,
        latency_ms=np.asarray(latencies, float),
        wall_s=wall_s,
        stop_reason=reason,
    )
