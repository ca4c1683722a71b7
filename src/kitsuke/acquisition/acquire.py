"""Acquire a constraint profile: every (level, leg, φ) sweep, in parallel, then K, then the profile.

The sweeps are independent, so they run in separate processes: a local pool
over the machine's cores by default, or a Dask distributed cluster given its
scheduler address (a shop's whole catalogue: many garments times body
sizes). The solver is deterministic, so the executor changes nothing in the
result (tested).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kitsuke.acquisition.kfit import EllipseFit, fit_ellipse, slice_points
from kitsuke.acquisition.sweep import (
    DEFAULT_SWEEP,
    SIDES,
    SWEEP_SOLVER,
    DirectionResult,
    Dressed,
    E_from_boundary,
    SweepSettings,
    dress_standing,
    standing_for,
    sweep_direction,
    sweep_directions_deg,
)
from kitsuke.cloth.body import CAPSULE, CollisionBody, body_measures
from kitsuke.cloth.garment import Garment, load_garment
from kitsuke.cloth.simulation import (
    SOLVER_FRAME_S,
    ClothSimulation,
    check_fit,
    rest_body_from_pose,
)
from kitsuke.core.body_pose import KP, BodyPose
from kitsuke.correction.profile import LENGTH_RANGE_M, LEVELS, ConstraintProfile, LevelRegion, Reach
from kitsuke.errors import KitsukeInputError, first_line


@dataclass(frozen=True)
class Job:
    """One profile to acquire: a garment (preset name or TOML path) on a body preset."""

    garment: str
    body: str = "M"

    @property
    def name(self) -> str:
        """The profile's name (``profile_name``), the garment file read for it."""
        return profile_name(load_garment(self.garment), self.body)


def profile_name(garment: Garment, body: str) -> str:
    """An acquired profile's name, and its file's stem: ``{[garment] name}-{body}``."""
    return f"{garment.name}-{body}"


@dataclass
class Acquired:
    """A finished job: the profile, and the record behind it.

    Attributes
    ----------
    job
        What was acquired.
    profile
        E and K, ready for the corrector.
    directions
        Level -> moved leg (``r``, ``l``) -> the per-direction sweep results,
        in sweep order (φ ascending).
    E_by_side
        Level -> moved leg -> (n,) E(θ) read off that leg's boundary, metres;
        the profile's E is the smaller of the two at each θ.
    k_fits
        Level -> the fitted rest ellipse.
    rest_grid_m
        (rows, cols, 3) the settled skirt in the rest pose.
    garment
        The garment as read and hashed for the sweeps (the report draws it without reading
        its file again).
    """

    job: Job
    profile: ConstraintProfile
    directions: dict[str, dict[str, list[DirectionResult]]]
    E_by_side: dict[str, dict[str, np.ndarray]]
    k_fits: dict[str, EllipseFit]
    rest_grid_m: np.ndarray
    garment: Garment


class _LastDressing(threading.local):
    """The standing dressing this thread made last, with what it was made of (garment, body, settings).

    Every direction starts from the same dressing of its garment on its body, and making it
    takes a little longer than judging a pose (0.37 s on komon M, against 0.25-0.31 s a
    pose, seven a direction): made once per worker thread instead of once per direction,
    with the cloth step's frames built once, the full acquisition took 152-158 s where it
    took 188-202 (README, "Acquisition"). Per thread, because a Dask worker runs tasks in threads and a
    dressing's cloth is stepped in place. The sweeps come out the same to the bit
    (``tests/test_acquisition_acquire.py``). The key is ``dress_standing``'s arguments, not
    module state it reads (``SWEEP_SOLVER``), so each run forgets the client thread's dressing
    before and after (``_run_tasks``); a Dask worker thread keeps its last one until its next
    task of another garment, body or settings.
    """

    of: tuple[Garment, str, SweepSettings] | None = None
    dressed: Dressed | None = None

    def get(self, garment: Garment, body: str, settings: SweepSettings) -> Dressed:
        """The dressing of ``garment`` on ``standing_for(body)`` with ``settings``: the last one if the same."""
        of = (garment, body, settings)
        if self.dressed is None or self.of != of:
            self.of, self.dressed = of, dress_standing(garment, standing_for(body), settings, body)
        return self.dressed

    def forget(self) -> None:
        """Let this thread's dressing go (the client's, after sweeps run in its own thread)."""
        self.of, self.dressed = None, None


_LAST_DRESSING = _LastDressing()


def _sweep_task(
    task: tuple[str, Garment, str, str, str, float, SweepSettings],
) -> tuple[str, str, DirectionResult]:
    """Top-level (picklable) task: (garment key, garment, body, level, side, φ°, settings) -> (key,
    body, the direction's result). The garment travels parsed, as the client read and hashed it:
    a worker on another machine needs no copy of the file."""
    key, garment, body, level, side, phi_deg, settings = task
    dressed = _LAST_DRESSING.get(garment, body, settings)
    return key, body, sweep_direction(garment, level, phi_deg, body, settings, side, dressed)


def _quiet_worker() -> None:
    """A pool worker leaves Ctrl-C and SIGTERM to the parent, which ends the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pooled(tasks: list, workers: int, bar: tqdm) -> list:
    """``_sweep_task`` over ``tasks`` in a local process pool. Any exception here (Ctrl-C, SIGTERM,
    a task's error) terminates the workers before it goes on: the executor alone waits for every
    sweep still queued. A worker that dies (killed, out of memory) ends it as BrokenProcessPool."""
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"), initializer=_quiet_worker)
    out = []
    procs = []
    try:
        futures = [pool.submit(_sweep_task, t) for t in tasks]
        procs = list((pool._processes or {}).values())  # private, but the executor has no terminate
        for fut in as_completed(futures):
            out.append(fut.result())
            bar.update()
    except BaseException:
        procs += [p for p in (pool._processes or {}).values() if p not in procs]
        for proc in procs:
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.join(timeout=5.0)
        raise
    pool.shutdown()
    return out


def check_dressable(garment: Garment, body: str) -> None:
    """Refuse, before any sweep, a garment too small for the standing body preset ``body``
    (the check ``ClothSimulation.build`` makes on each sweep's dressing)."""
    stand = standing_for(body)
    pose = BodyPose(stand[None], np.ones(len(KP), dtype=bool), SOLVER_FRAME_S)
    cbody = CollisionBody.for_pose(pose, body)
    check_fit(garment, cbody, rest_body_from_pose(pose, cbody),
              f"on body {body} (the bodies are S, M and L)")


def rest_fits(garment: Garment, body: str, settings: SweepSettings) -> tuple[dict[str, EllipseFit], np.ndarray]:
    """K at knee and ankle height from the kimono settled on the standing body; per level its
    ellipse fit, and the settled skirt's grid (rows, cols, 3), metres.

    The ankles' slice is taken just above the hem when the hem ends above
    the ankle joints (it does by 3 cm: the ankle bone shows).
    """
    stand = standing_for(body)
    pose = BodyPose(stand[None], np.ones(len(KP), dtype=bool), SOLVER_FRAME_S)
    sim = ClothSimulation.build(garment, pose, body=body, settings=SWEEP_SOLVER, **settings.mesh_options())
    for _ in range(15):
        sim.step(stand, SOLVER_FRAME_S)
    grid = sim.skirt_grid_m.copy()
    fits = {}
    hem_top = float(grid[-1, :, 1].max())
    for level in LEVELS:
        y = 0.5 * (stand[KP[f"{level}_l"], 1] + stand[KP[f"{level}_r"], 1])
        y = max(y, hem_top + 0.005)  # the hem ends 3 cm above the ankle joints: slice just above it
        pts = slice_points(grid, y) - stand[0, [0, 2]]
        fits[level] = fit_ellipse(pts)
    return fits, grid


def _executor_label(workers: int, scheduler: str | None) -> str:
    return f"dask distributed at {scheduler}" if scheduler else f"local process pool, {workers} worker{'' if workers == 1 else 's'}"


def _garment_source(garment: Garment) -> str:
    """Where ``garment`` was read: a preset's name, or its file's absolute path."""
    path = Path(garment.source)
    return str(path.resolve()) if path.is_file() else garment.source


def _check_some_reach(garment: Garment, body: str, dirs: dict, settings: SweepSettings) -> None:
    """Refuse a sweep that broke at every distance it tried: its reach would be 0 m, which no
    profile holds (a length of 1 mm at least), and the run ended naming its own output."""
    for lv, by_side in dirs.items():
        for sd, results in by_side.items():
            for d in results:
                if d.distance_m < LENGTH_RANGE_M[0]:
                    nearest = min((j.distance_m for j in d.tried), default=0.0)
                    raise KitsukeInputError(
                        f"garment {garment.name}, body {body}",
                        f"the {'left' if sd == 'l' else 'right'} {lv} broke the kimono at every distance tried in "
                        f"direction {d.phi_deg:g}°, down to {nearest * 100:.1f} cm ({d.criterion}, with "
                        f"--bisection-steps {settings.bisection_steps}): no reach to measure; more steps try "
                        "nearer, or the garment is too small for the body")


#: How long a Dask scheduler has to answer, seconds.
SCHEDULER_TIMEOUT_S = 30.0


def _dask_client(scheduler: str, timeout_s: float = SCHEDULER_TIMEOUT_S):
    """A Dask ``Client`` on ``scheduler``, or one line after ``timeout_s``.

    Client's own timeout covers the connection, not the handshake's reply: a web server
    at the address answered the handshake with a 400 and Client waited for ever. So it
    connects in a thread of its own (a daemon: one that never answers is left behind).
    """
    from distributed import Client

    done: dict = {}

    def connect() -> None:
        try:
            done["client"] = Client(scheduler, timeout=timeout_s)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            done["error"] = exc

    thread = threading.Thread(target=connect, name="kitsuke-dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 5.0)
    where = f"scheduler {scheduler}"
    if thread.is_alive():
        raise KitsukeInputError(where, f"no Dask scheduler answered in {timeout_s:.0f} s "
                                       "(something else listens there, or nothing answers)")
    error = done.get("error")
    if isinstance(error, OSError):  # Dask's TimeoutError too: nothing at that address answered
        raise KitsukeInputError(where, f"no Dask scheduler answered ({first_line(error)})") from None
    if error is not None:
        raise error
    return done["client"]


def _run_tasks(tasks: list, workers: int, scheduler: str | None, progress: bool) -> list:
    """Run ``_sweep_task`` over ``tasks``; results in completion order, with a progress bar."""
    bar = tqdm(total=len(tasks), desc="kitsuke acquire", unit="direction", disable=None if progress else True)
    _LAST_DRESSING.forget()
    out = []
    try:
        if scheduler:
            from distributed import as_completed as dask_completed

            with _dask_client(scheduler) as client:
                futures = client.map(_sweep_task, tasks, pure=False)
                for fut in dask_completed(futures):
                    out.append(fut.result())
                    bar.update()
        elif workers <= 1:
            for t in tasks:
                out.append(_sweep_task(t))
                bar.update()
        else:
            try:
                out.extend(_pooled(tasks, workers, bar))
            except BrokenProcessPool:
                # the pool's own size, not --workers: that is capped at the cores and the sweeps
                raise KitsukeInputError(f"a pool of {workers} sweep workers", "one died (killed, or out of memory); "
                                                                             "nothing written") from None
    finally:
        bar.close()
        _LAST_DRESSING.forget()
    return out


def _kitsuke_version() -> str:
    try:
        return version("kitsuke")
    except PackageNotFoundError:
        return "unknown"


def acquire_many(
    jobs: list[Job],
    step_deg: float = 5.0,
    settings: SweepSettings = DEFAULT_SWEEP,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> list[Acquired]:
    """Acquire every job's profile; all their sweeps share one pool (or cluster).

    Parameters
    ----------
    jobs
        Garment x body pairs.
    step_deg
        θ step of the profile over [0°, 180°), and of the displacement
        directions swept (forward through the side to back); must divide 180.
    settings
        Judging and search settings (stated in each profile).
    workers
        Local processes (default: the machine's cores), at most one per core and per sweep (a
        fork pool starts them all at once: ``--workers 100000`` forked thousands and stalled the
        machine; the sweeps are CPU-bound, so more than the cores gain nothing); ignored with
        ``scheduler``.
    scheduler
        A Dask distributed scheduler address, e.g. ``tcp://host:8786``.
    """
    n = round(180.0 / step_deg) if step_deg > 0 else 0  # 0 and NaN: refused below
    if n < 2 or not math.isclose(n * step_deg, 180.0, abs_tol=1e-9):
        raise ValueError(f"step_deg must divide 180 into at least 2 steps, got {step_deg}")
    phis = sweep_directions_deg(step_deg)
    workers = workers or os.cpu_count() or 1
    garments = {j.garment: load_garment(j.garment) for j in jobs}  # validate before any work
    named: dict[str, Job] = {}
    for j in jobs:
        check_dressable(garments[j.garment], j.body)
        name = profile_name(garments[j.garment], j.body)
        if name in named:
            raise KitsukeInputError(garments[j.garment].source, f"its profile would be {name}, as "
                                    f"{garments[named[name].garment].source}'s is: give it its own [garment] name")
        named[name] = j
    tasks = [(j.garment, garments[j.garment], j.body, lv, sd, phi, settings)
             for j in jobs for lv in LEVELS for sd in SIDES for phi in phis]
    workers = min(workers, len(tasks), os.cpu_count() or 1)
    t0 = time.perf_counter()
    results = _run_tasks(tasks, workers, scheduler, progress)
    elapsed = time.perf_counter() - t0
    by_job: dict[tuple[str, str], dict[tuple[str, str, float], DirectionResult]] = {}
    for garment, body, res in results:
        by_job.setdefault((garment, body), {})[(res.level, res.side, res.phi_deg)] = res
    out = []
    for job in jobs:
        g = garments[job.garment]
        fits, grid = rest_fits(g, job.body, settings)
        done = by_job[(job.garment, job.body)]
        dirs = {lv: {sd: [done[(lv, sd, phi)] for phi in phis] for sd in SIDES} for lv in LEVELS}
        _check_some_reach(g, job.body, dirs, settings)
        cb = CollisionBody.from_measures(body_measures(job.body))
        floors = {lv: 2.0 * cb.radii_m[CAPSULE["thigh_r" if lv == "knee" else "shank_r"]] + settings.min_gap_m
                  for lv in LEVELS}
        by_side = {
            lv: {sd: E_from_boundary(np.array([d.boundary_m for d in dirs[lv][sd]]), n, floors[lv]) for sd in SIDES}
            for lv in LEVELS
        }
        # The wrap is left over right, so the legs are not mirror images: E
        # holds for either leg moving only as the smaller of the two.
        E = {lv: np.minimum(by_side[lv]["r"], by_side[lv]["l"]) for lv in LEVELS}
        # Each joint's own reach from below its hip, as the corrector reads it (the standing
        # joints are straight below their hips, so the displacement is that distance; an ankle,
        # swung about its knee, from below the knee: the same point on the standing body).
        reach = {lv: Reach(np.array(phis, dtype=float), {sd: np.array([d.distance_m for d in dirs[lv][sd]])
                                                         for sd in SIDES}) for lv in LEVELS}
        regions = {lv: LevelRegion(E[lv], fits[lv].semi_axes_m.copy(), reach[lv]) for lv in LEVELS}
        provenance = {
            "method": "acquired: kitsuke's cloth simulation, bisection on each displacement direction of "
                      "each leg, E(θ) read off each leg's boundary, the smaller kept (kitsuke acquire)",
            # a file by its absolute path (a catalog's as typed was relative to where the run was)
            "garment": {"name": g.name, "source": _garment_source(g), "sha256": g.sha256},
            "body": asdict(body_measures(job.body)),
            "solver": asdict(SWEEP_SOLVER),
            "sweep": settings.to_dict(),
            "breaks_when": {
                "outside": f"a thigh or shank point more than {settings.outside_tol_m} m outside the skirt",
                "strain": f"skirt edge strain above {settings.strain_factor} x the fabric's limit {g.stretch_limit}",
                "unstable": "a step with NaN or a runaway velocity",
                # not a break: what ends a direction where none comes (a criterion it may record)
                "reach": "none up to the moved bone's full length from its pivot: the direction ends there",
            },
            "sweep_phi_deg": phis,
            "criteria": {lv: {sd: [d.criterion for d in dirs[lv][sd]] for sd in SIDES} for lv in LEVELS},
            "boundary_d_m": {lv: {sd: [[round(v, 5) for v in d.boundary_m] for d in dirs[lv][sd]] for sd in SIDES}
                             for lv in LEVELS},
            "E_set_by": {lv: ["r" if by_side[lv]["r"][i] <= by_side[lv]["l"][i] else "l" for i in range(n)]
                         for lv in LEVELS},
            "E_floor_m": {lv: round(floors[lv], 5) for lv in LEVELS},
            "K": {lv: fits[lv].to_dict() for lv in LEVELS},
            "kitsuke_version": _kitsuke_version(),
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "time_s": round(elapsed, 1),  # the whole batch's sweeps
            "jobs_in_batch": len(jobs),
            "executor": _executor_label(workers, scheduler),
        }
        profile = ConstraintProfile(profile_name(g, job.body), regions["knee"], regions["ankle"], False, provenance)
        out.append(Acquired(job, profile, dirs, by_side, fits, grid, g))
    return out


def acquire(
    garment: str = "komon", body: str = "M", step_deg: float = 5.0, settings: SweepSettings = DEFAULT_SWEEP,
    workers: int | None = None, scheduler: str | None = None, progress: bool = False,
) -> Acquired:
    """One garment on one body; the rest as ``acquire_many``'s."""
    return acquire_many([Job(garment, body)], step_deg=step_deg, settings=settings, workers=workers,
                        scheduler=scheduler, progress=progress)[0]
