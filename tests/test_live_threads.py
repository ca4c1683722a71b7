"""The two-stage runner with real threads, real sleeps and real sources."""

from __future__ import annotations

import threading
import time

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest

from kitsuke.live.threads import RunStats, run_pipeline
from kitsuke.source.frames import CameraSource, Frame, VideoFileSource
from tests.paths import IMAGES

MESSI = IMAGES / "messi5.jpg"
TINY = np.zeros((4, 4, 3), np.uint8)


def frames(n: int) -> list[Frame]:
    now = time.perf_counter()
    return [Frame(TINY, i, i / 30, now) for i in range(n)]


def camera_like(n: int | None, period_s: float, closed: list | None = None):
    """A camera: frame i exists at t0 + i * period_s whether or not anyone reads it.

    ``captured_s`` is that scheduled instant, so a reader that falls behind
    gets old frames (as from a driver's buffer). n None: endless.
    """
    t0 = time.perf_counter()
    i = 0
    try:
        while n is None or i < n:
            due = t0 + i * period_s
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            yield Frame(TINY, i, i * period_s, due)
            i += 1
    finally:
        if closed is not None:
            closed.append(True)


def _settled(before: set[threading.Thread], timeout_s: float = 1.0) -> bool:
    """True once every thread started since ``before`` (``threading.enumerate()``) has ended.

    Threads of earlier tests that end meanwhile do not count either way.
    """
    end = time.perf_counter() + timeout_s
    while set(threading.enumerate()) - before and time.perf_counter() < end:
        time.sleep(0.005)
    return not set(threading.enumerate()) - before


def test_no_drop_gives_one_output_per_input_in_order():
    seen = []
    stats = run_pipeline(
        frames(40), lambda f: f.index * 10, lambda f, r: seen.append((f.index, r)), drop=False
    )
    assert seen == [(i, 10 * i) for i in range(40)]
    assert (stats.frames_in, stats.frames_out, stats.dropped) == (40, 40, 0)
    assert stats.latency_ms.shape == (40,) and np.all(stats.latency_ms >= 0)
    assert stats.stop_reason == "source ended"


def test_drop_keeps_latency_bounded_when_stage_b_is_slow():
    b_s = 0.020
    out = []

    def slow_b(frame, result):
        time.sleep(b_s)
        out.append(frame.index)

    stats = run_pipeline(camera_like(150, 0.002), lambda f: f.index, slow_b, drop=True)
    assert stats.frames_in == 150
    assert stats.dropped > 0 and stats.frames_out + stats.dropped == stats.frames_in
    assert out == sorted(out) and len(set(out)) == len(out)
    assert out[-1] == 149  # the newest frame is never the one dropped at the end
    # bounded near stage B's time, where the blocking hand-off's grows to seconds (the test below);
    # the largest with room for one scheduler hiccup on a loaded machine
    assert np.percentile(stats.latency_ms, 95) < 3 * b_s * 1000 and stats.latency_ms.max() < 10 * b_s * 1000
    assert stats.stop_reason == "source ended"


def test_without_drop_the_same_load_falls_behind():
    # the contrast to the test above: blocking hand-off, latency grows with the backlog
    stats = run_pipeline(
        camera_like(40, 0.002), lambda f: None, lambda f, r: time.sleep(0.020), drop=False
    )
    assert (stats.frames_out, stats.dropped) == (40, 0)
    assert stats.latency_ms.max() > 10 * 20.0
    assert stats.latency_ms[-1] > stats.latency_ms[0]


@pytest.mark.parametrize("drop", [True, False])
def test_stage_b_false_stops_and_the_worker_is_gone(drop):
    before = set(threading.enumerate())
    closed: list = []
    calls = []

    def b(frame, result):
        calls.append(frame.index)
        return len(calls) < 5

    start = time.perf_counter()
    stats = run_pipeline(camera_like(None, 0.001, closed), lambda f: f, b, drop=drop)
    assert time.perf_counter() - start < 1.0
    assert len(calls) == 5 and stats.frames_out == 5
    assert stats.stop_reason == "stopped"
    assert stats.frames_out + stats.dropped == stats.frames_in
    assert closed == [True]  # the source was closed
    assert _settled(before)


def test_stop_event_from_another_thread_stops_promptly():
    before = set(threading.enumerate())
    stop = threading.Event()
    timer = threading.Timer(0.1, stop.set)
    timer.start()
    start = time.perf_counter()
    stats = run_pipeline(
        camera_like(None, 0.002), lambda f: None, lambda f, r: time.sleep(0.005), stop=stop
    )
    elapsed = time.perf_counter() - start
    timer.join()
    assert 0.09 < elapsed < 0.5
    assert stats.stop_reason == "stopped" and stats.frames_out > 3
    assert _settled(before)


class PoseError(RuntimeError):
    pass


def test_stage_a_exception_propagates_with_its_type():
    before = set(threading.enumerate())
    closed: list = []
    done_b = []

    def a(frame):
        if frame.index == 3:
            raise PoseError("no person in frame 3")
        return frame.index

    with pytest.raises(PoseError, match="frame 3"):
        run_pipeline(camera_like(None, 0.001, closed), a, lambda f, r: done_b.append(r), drop=False)
    assert done_b == [0, 1, 2][: len(done_b)] and len(done_b) <= 3
    assert closed == [True]
    assert _settled(before)


def test_source_exception_propagates_with_its_type():
    def broken():
        yield from frames(2)
        raise OSError("camera unplugged")

    with pytest.raises(OSError, match="unplugged"):
        run_pipeline(broken(), lambda f: None, lambda f, r: None)


def test_stage_b_exception_stops_the_worker():
    before = set(threading.enumerate())
    closed: list = []

    def b(frame, result):
        if frame.index == 2:
            raise KeyError("render failed")

    with pytest.raises(KeyError, match="render failed"):
        run_pipeline(camera_like(None, 0.001, closed), lambda f: None, b, drop=False)
    assert closed == [True]
    assert _settled(before)


def test_generator_that_ends_early_says_source_ended():
    def short():
        yield from frames(7)

    stats = run_pipeline(short(), lambda f: None, lambda f, r: True, drop=True, queue_size=8)
    assert (stats.frames_in, stats.frames_out, stats.dropped) == (7, 7, 0)
    assert stats.stop_reason == "source ended"


def _timed(spans: list, stage: str, seconds: float):
    """A stage that sleeps ``seconds`` and records when it ran: (stage, start, end)."""
    def run(*_):
        t0 = time.perf_counter()
        time.sleep(seconds)
        spans.append((stage, t0, time.perf_counter()))
    return run


def _overlap(spans: list, a: str, b: str) -> bool:
    """Whether some call of stage ``a`` ran while some call of ``b`` did."""
    return any(s0 < e1 and s1 < e0 for x, s0, e0 in spans if x == a for y, s1, e1 in spans if y == b)


def test_stages_overlap_in_time():
    spans: list = []
    stats = run_pipeline(frames(20), _timed(spans, "a", 0.020), _timed(spans, "b", 0.020), drop=False)
    assert stats.frames_out == 20 and len(spans) == 40
    assert _overlap(spans, "a", "b")  # run one after the other, no two calls would meet
    assert stats.wall_s > 0.400  # and it cannot beat one stage's total


def test_summary_numbers():
    stats = RunStats(10, 8, 2, np.array([10.0, 20, 30, 40, 50, 60, 70, 80]), 2.0, "stopped")
    s = stats.summary()
    assert s["fps"] == pytest.approx(4.0)
    assert s["latency_ms_median"] == pytest.approx(45.0)
    assert s["latency_ms_p95"] == pytest.approx(76.5)
    assert s["latency_ms_max"] == 80.0
    assert (s["dropped"], s["frames_in"], s["stop_reason"]) == (2, 10, "stopped")
    empty = RunStats(0, 0, 0, np.zeros(0), 0.0, "source ended").summary()
    assert empty["latency_ms_max"] is None and empty["fps"] == 0.0 and empty["skipped_at_source"] == 0
    assert RunStats(10, 8, 2, np.zeros(8), 2.0, "stopped", skipped_at_source=3).summary()["skipped_at_source"] == 3


def test_queue_size_must_be_positive():
    with pytest.raises(ValueError, match="queue_size"):
        run_pipeline(frames(1), lambda f: None, lambda f, r: None, queue_size=0)


@pytest.fixture(scope="module")
def messi_clip(tmp_path_factory):
    image = iio.imread(MESSI)
    path = tmp_path_factory.mktemp("live") / "messi.mp4"
    writer = imageio_ffmpeg.write_frames(
        str(path), (320, 240), fps=25, macro_block_size=1, ffmpeg_log_level="error"
    )
    writer.send(None)
    for i in range(12):
        writer.send(np.ascontiguousarray(image[i * 8 : i * 8 + 240, i * 18 : i * 18 + 320]))
    writer.close()
    return path


def test_video_file_source_through_the_pipeline(messi_clip):
    got = []
    with VideoFileSource(messi_clip) as video:
        stats = run_pipeline(
            video,
            lambda f: float(f.image.mean()),
            lambda f, r: got.append((f.index, r)),
            drop=False,
        )
    assert [i for i, _ in got] == list(range(12))
    assert len({round(r, 3) for _, r in got}) > 6  # different images, not one repeated
    assert stats.stop_reason == "source ended" and video._reader is None


def test_camera_source_stop_reason_comes_through(messi_clip):
    before = set(threading.enumerate())
    cam = CameraSource(str(messi_clip))
    stats = run_pipeline(cam, lambda f: f.image.shape, lambda f, r: None, drop=False)
    assert stats.frames_out == 12
    assert stats.stop_reason.startswith("camera stopped delivering frames after 12 frames")
    assert _settled(before)


def test_quitting_mid_video_stops_ffmpeg(messi_clip):
    before = set(threading.enumerate())
    video = VideoFileSource(messi_clip)
    stats = run_pipeline(video, lambda f: None, lambda f, r: f.index < 2, drop=False)
    assert stats.frames_out == 3 and stats.stop_reason == "stopped"
    assert video._reader is None and video.stop_reason == "stopped"
    assert not video.ended_early
    assert _settled(before)


# -- three stages: pose, cloth, render (run_stages) ---------------------------------------------


def test_three_stages_in_order_one_output_per_input():
    from kitsuke.live.threads import run_stages

    seen = []
    before = set(threading.enumerate())
    stats = run_stages(frames(25), [lambda f: f.index * 10, lambda f, r: r + 1],
                       lambda f, r: seen.append((f.index, r)), drop=False)
    assert seen == [(i, 10 * i + 1) for i in range(25)]
    assert (stats.frames_in, stats.frames_out, stats.dropped) == (25, 25, 0)
    assert stats.stop_reason == "source ended"
    assert _settled(before)


def test_three_stages_overlap_in_time():
    from kitsuke.live.threads import run_stages

    spans: list = []
    stats = run_stages(frames(20), [_timed(spans, "a", 0.020), _timed(spans, "b", 0.020)],
                       _timed(spans, "c", 0.020), drop=False)
    assert stats.frames_out == 20 and len(spans) == 60
    assert _overlap(spans, "a", "b") and _overlap(spans, "b", "c") and _overlap(spans, "a", "c")


def test_three_stages_drop_keeps_the_count_and_bounds_latency():
    from kitsuke.live.threads import run_stages

    stats = run_stages(camera_like(120, 0.002), [lambda f: None, lambda f, r: time.sleep(0.004)],
                       lambda f, r: time.sleep(0.015), drop=True)
    assert stats.frames_out + stats.dropped == stats.frames_in == 120
    assert stats.dropped > 0
    assert np.percentile(stats.latency_ms, 95) < 5 * 15.0 + 40.0 and stats.latency_ms.max() < 500.0


def test_an_error_in_the_middle_stage_comes_through_and_stops_everything():
    from kitsuke.live.threads import run_stages

    class Boom(Exception):
        pass

    def middle(f, r):
        if f.index == 7:
            raise Boom("cloth blew up")
        return r

    before = set(threading.enumerate())
    with pytest.raises(Boom, match="cloth blew up"):
        run_stages(frames(50), [lambda f: f.index, middle], lambda f, r: None, drop=False)
    assert _settled(before, 3.0)


def test_final_stage_stopping_stops_both_workers():
    from kitsuke.live.threads import run_stages

    before = set(threading.enumerate())
    stats = run_stages(camera_like(None, 0.002), [lambda f: None, lambda f, r: None],
                       lambda f, r: f.index < 10, drop=True)
    assert stats.stop_reason == "stopped"
    assert stats.frames_out + stats.dropped == stats.frames_in
    assert _settled(before, 3.0)


def test_the_frames_a_source_skipped_are_reported():
    """A source that counts frames it skipped for being late (``dropped``: a realtime video
    file, a keep-latest camera) has them in the run's stats, apart from the pipeline's own."""

    class Skipping(list):
        dropped = 0

        def __iter__(self):
            for i, f in enumerate(super().__iter__()):
                if i % 3 == 2:
                    self.dropped += 1
                    continue
                yield f

    source = Skipping(frames(9))
    stats = run_pipeline(source, lambda f: None, lambda f, r: None, drop=False)
    assert (stats.frames_in, stats.skipped_at_source, stats.dropped) == (6, 3, 0)
    assert stats.frames_in + stats.skipped_at_source == 9
    assert run_pipeline(frames(4), lambda f: None, lambda f, r: None).skipped_at_source == 0
