"""Live try-on speed on a video file at 640x480: frames per second and latency on this machine.

The video is made from a real photograph (basketball1: a man standing), the
view swaying so that the pose tracker has to follow. Three runs over the
same frames, so a noisy machine still gives stable ratios:

* ``serial``: one thread, pose then dressing, frame after frame (the peer);
* ``pipelined``: no frame dropped (as ``kitsuke video``): the throughput the
  two cores give, with two stages (pose | correction, cloth, render: what
  the commands use) and with three (pose | correction, cloth | render);
* ``live``: the file paced at its 30 fps as a camera delivers (a frame
  decoded a frame period late skipped), newest frame only (as ``kitsuke
  live``), two and three stages: output frame rate, frames skipped and
  dropped, and latency from when a frame was due to the composited frame.

Goal (issue 6): at least 30 fps and at most 66 ms latency at 640x480 on 2 cores.

    .venv/bin/python -m benchmarks.bench_live --out out/bench
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

if not __package__:  # run as a file: the repository root, for the shared `benchmarks`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import output_folder, positive_int, write_json
from kitsuke.live.app import Dresser, TryOnOptions
from kitsuke.live.threads import run_stages
from kitsuke.pose.mediapipe_pose import PoseEstimator
from kitsuke.sink.video import VideoWriter
from kitsuke.source.frames import VideoFileSource, read_image

PHOTO = Path(__file__).resolve().parents[2] / "shared" / "data" / "images" / "basketball1.png"


def make_video(path: Path, n_frames: int, fps: float = 30.0) -> Path:
    """A 640x480 MP4 of the photo swaying +-24 px sideways and +-8 px up and down (reflected edges)."""
    import cv2

    img = read_image(PHOTO).image
    with VideoWriter(path, fps, (640, 480)) as video:
        for i in range(n_frames):
            t = i / fps
            m = np.array([[1, 0, 24 * np.sin(2 * np.pi * 0.4 * t)], [0, 1, 8 * np.sin(2 * np.pi * 0.7 * t)]],
                         np.float32)
            video.write(cv2.warpAffine(img, m, (640, 480), borderMode=cv2.BORDER_REFLECT))
    return path



def run_serial(video: Path, options: TryOnOptions) -> dict:
    est, dresser = PoseEstimator(), Dresser(options)
    pose_ms: list[float] = []
    dress_ms: list[float] = []
    stages: dict[str, list[float]] = {}
    t0 = time.perf_counter()
    with VideoFileSource(video) as source:
        for frame in source:
            a = time.perf_counter()
            obs = est.estimate(frame.image)
            b = time.perf_counter()
            dresser(frame.image, frame.t_s, obs)
            c = time.perf_counter()
            pose_ms.append(1000 * (b - a))
            dress_ms.append(1000 * (c - b))
            if dresser.last is not None and dresser.last.status == "dressed":
                for k, v in dresser.last.timings_ms.items():
                    stages.setdefault(k, []).append(v)
    wall = time.perf_counter() - t0
    est.close()
    dresser.close()
    return {
        "frames": len(pose_ms), "wall_s": wall, "fps": len(pose_ms) / wall,
        "pose_ms_median": float(np.median(pose_ms)), "dress_ms_median": float(np.median(dress_ms)),
        "stage_ms_median": {k: float(np.median(v)) for k, v in stages.items()},
    }


def run_threaded(video: Path, options: TryOnOptions, live: bool, stages: int) -> dict:
    est, dresser = PoseEstimator(), Dresser(options)
    source = VideoFileSource(video, realtime=live)
    pose = lambda f: est.estimate(f.image)
    if stages == 2:
        stats = run_stages(source, [pose], lambda f, obs: dresser(f.image, f.t_s, obs), drop=live)
    else:
        stats = run_stages(source, [pose, lambda f, obs: dresser.step(f.image, f.t_s, obs)],
                           lambda f, stepped: dresser.draw(stepped), drop=live)
    est.close()
    dresser.close()
    return {**stats.summary(), "skipped_at_source": source.dropped}  # realtime: frames a frame period late


MIN_FRAMES = 30  # a second: TryOn calibrates on its first 15 frames with the legs in view, dressing none


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench_live", description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=positive_int, default=240,
                    help=f"video length (30 fps; default 240, at least {MIN_FRAMES})")
    ap.add_argument("--out", default="out/bench", help="folder for live.json (default out/bench, from where it runs)")
    args = ap.parse_args(argv)
    if args.frames < MIN_FRAMES:  # 5 frames timed none dressed, and printed the ratios of that
        ap.error(f"--frames {args.frames}: at least {MIN_FRAMES}; the first 15 calibrate, and a frame dressed "
                 "takes the cloth's start-up")
    path = output_folder(ap.prog, args.out, "live.json") / "live.json"
    options = TryOnOptions(mirror=True)
    with tempfile.TemporaryDirectory() as tmp:
        video = make_video(Path(tmp) / "sway.mp4", args.frames)
        PoseEstimator().close()  # load MediaPipe once before timing
        serial = run_serial(video, options)
        runs = {f"{kind}_{n}": run_threaded(video, options, live=kind == "live", stages=n)
                for kind in ("pipelined", "live") for n in (2, 3)}
    doc = {
        "benchmark": "live", "size_px": [640, 480], "frames": args.frames, "serial": serial, **runs,
        "ratio_pipelined_3_over_serial_fps": runs["pipelined_3"]["fps"] / serial["fps"],
        "ratio_pipelined_2_over_serial_fps": runs["pipelined_2"]["fps"] / serial["fps"],  # printed: the commands' two
        "ratio_pipelined_3_over_2_fps": runs["pipelined_3"]["fps"] / runs["pipelined_2"]["fps"],
        "goal": {"fps_min": 30.0, "latency_ms_max": 66.0},
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
    }
    print(f"live try-on, 640x480, {args.frames} frames of a real photo swaying")
    print(f"  serial        {serial['fps']:6.1f} fps  (pose {serial['pose_ms_median']:.1f} ms + dress "
          f"{serial['dress_ms_median']:.1f} ms a frame; "
          + ", ".join(f"{k} {v:.1f}" for k, v in serial["stage_ms_median"].items()) + " ms)")
    for n in (2, 3):
        p, lv = runs[f"pipelined_{n}"], runs[f"live_{n}"]
        print(f"  pipelined {n}st {p['fps']:6.1f} fps  ({p['fps'] / serial['fps']:.2f}x serial), "
              f"latency median {p['latency_ms_median']:.0f} ms")
        print(f"  live {n}st      {lv['fps']:6.1f} fps out, {lv['skipped_at_source']} skipped at the source, "
              f"{lv['dropped']} of {lv['frames_in']} taken dropped, latency "
              f"median {lv['latency_ms_median']:.0f} ms, p95 {lv['latency_ms_p95']:.0f} ms, "
              f"max {lv['latency_ms_max']:.0f} ms")
    write_json(ap.prog, path, doc)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
