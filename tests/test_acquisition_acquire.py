"""Acquiring a profile: repeatable, the same through Dask as through the local pool, usable by the corrector."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import time
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace

import numpy as np
import pytest
from tqdm import tqdm

from kitsuke.acquisition.acquire import Job, acquire_many
from kitsuke.cloth.garment import load_garment
from kitsuke.cloth.simulation import ClothSimulation
from kitsuke.correction.profile import load_profile, profile_from_json
from kitsuke.errors import KitsukeInputError
from tests.coarse import COARSE_SWEEP as COARSE


def test_profile_is_acquired_not_provisional(coarse_local):
    p = coarse_local.profile
    assert not p.provisional and p.name == "komon-M"
    assert len(p.knee.E_m) == 3 and (p.knee.E_m > 0.1).all() and (p.ankle.E_m > 0.1).all()
    prov = p.provenance
    assert len(prov["garment"]["sha256"]) == 64 and prov["garment"]["name"] == "komon"
    assert set(prov["criteria"]) == {"knee", "ankle"} and prov["sweep"]["mesh"]["skirt_rows"] == 16
    assert set(prov["criteria"]["ankle"]) == {"r", "l"} and len(prov["E_set_by"]["knee"]) == 3
    # K from the settled cloth: wider than deep, area of a hem-sized cross-section
    a, b = p.knee.rest_semi_axes_m
    assert 0.12 < b < a < 0.25


def test_reach_is_each_directions_distance(coarse_local):
    # each leg's reach is how far its sweep moved the joint in each direction
    for lv in ("knee", "ankle"):
        reach = coarse_local.profile.level(lv).reach
        for sd in "lr":
            dirs = coarse_local.directions[lv][sd]
            np.testing.assert_array_equal(reach.phi_deg, [d.phi_deg for d in dirs])
            np.testing.assert_array_equal(reach.R_m[sd], [d.distance_m for d in dirs])


def test_round_trip_through_json(coarse_local, tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(coarse_local.profile.to_json()))
    back = load_profile(path)
    np.testing.assert_allclose(back.ankle.E_m, coarse_local.profile.ankle.E_m, atol=1e-8)
    np.testing.assert_allclose(back.knee.reach.R_m["l"], coarse_local.profile.knee.reach.R_m["l"], atol=1e-8)


def test_reacquiring_gives_the_same_E(coarse_local):
    again = acquire_many([Job("komon", "M")], step_deg=60.0, settings=COARSE, workers=1)[0]
    np.testing.assert_array_equal(again.profile.knee.E_m, coarse_local.profile.knee.E_m)
    np.testing.assert_array_equal(again.profile.ankle.E_m, coarse_local.profile.ankle.E_m)


@pytest.mark.slow
def test_a_threads_sweeps_share_one_dressing_and_come_out_as_each_dressed_anew(monkeypatch):
    from kitsuke.acquisition import acquire, sweep

    garment = load_garment("komon")
    made = []
    real = acquire.dress_standing
    monkeypatch.setattr(acquire, "dress_standing", lambda *a, **k: made.append(a) or real(*a, **k))
    tasks = [("komon", garment, "M", lv, sd, phi, COARSE) for lv, sd, phi in
             (("knee", "r", 150.0), ("ankle", "l", 210.0), ("knee", "l", 90.0))]
    try:
        shared = [acquire._sweep_task(t)[2] for t in tasks]
        assert len(made) == 1  # one dressing for the three
        other = replace(COARSE, hold_s=COARSE.hold_s + 1 / 30)
        acquire._sweep_task(("komon", garment, "M", "knee", "r", 150.0, other))
        assert len(made) == 2  # other settings: dressed anew
    finally:
        acquire._LAST_DRESSING.forget()
    for (_, _, _, lv, sd, phi, _), got in zip(tasks, shared):
        assert got == sweep.sweep_direction(garment, lv, phi, "M", COARSE, sd)  # each dressed anew


@pytest.mark.slow
def test_dask_cluster_gives_the_local_result(coarse_local):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = acquire_many([Job("komon", "M")], step_deg=60.0, settings=COARSE, scheduler=cluster.scheduler_address)[0]
    np.testing.assert_array_equal(remote.profile.knee.E_m, coarse_local.profile.knee.E_m)
    np.testing.assert_array_equal(remote.profile.ankle.E_m, coarse_local.profile.ankle.E_m)
    assert remote.profile.provenance["executor"].startswith("dask distributed")


def test_a_scheduler_address_where_something_else_listens_is_one_line():
    """Dask's Client timed out on the connection but not on the handshake: a web server at
    the address (here a socket that accepts and never answers) kept the run waiting for ever."""
    import socket

    from kitsuke.acquisition.acquire import _dask_client

    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        t0 = time.perf_counter()
        with pytest.raises(KitsukeInputError, match=r"no Dask scheduler answered in 2 s"):
            _dask_client(address, timeout_s=2.0)
        assert time.perf_counter() - t0 < 30
    with socket.socket() as closed:  # a port nothing listens on: refused at once
        closed.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{closed.getsockname()[1]}"
    with pytest.raises(KitsukeInputError, match=r"no Dask scheduler answered \("):
        _dask_client(address, timeout_s=2.0)


@pytest.mark.parametrize("step_deg", [7.0, 0.0, -30.0, float("nan")])
def test_bad_step_is_refused(step_deg):
    with pytest.raises(ValueError, match="divide 180"):  # 0 raised ZeroDivisionError
        acquire_many([Job("komon", "M")], step_deg=step_deg)


def test_profile_json_validates_and_round_trips(coarse_local):
    made = coarse_local.profile
    back = profile_from_json(made.to_json(), "acquired")
    assert (back.name, back.provisional) == (made.name, made.provisional)
    assert back.provenance == made.provenance
    same = {"rtol": 0.0, "atol": 5e-10}  # the file keeps 9 decimals
    for level in ("knee", "ankle"):
        a, b = made.level(level), back.level(level)
        np.testing.assert_allclose(b.E_m, a.E_m, **same)
        np.testing.assert_allclose(b.rest_semi_axes_m, a.rest_semi_axes_m, **same)
        assert a.reach is not None and b.reach is not None
        np.testing.assert_allclose(b.reach.phi_deg, a.reach.phi_deg, **same)
        for side in "lr":
            np.testing.assert_allclose(b.reach.R_m[side], a.reach.R_m[side], **same)


def _dies_on_3(task):
    if task == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer would
    time.sleep(0.05)
    return task


def _refuses_2(task):
    if task == 2:
        raise KitsukeInputError("g/small.toml", "garment too small for the body")
    return task


@pytest.mark.parametrize("task_fn, error", [(_dies_on_3, BrokenProcessPool), (_refuses_2, KitsukeInputError)])
def test_the_local_pool_ends_on_a_dead_worker_or_a_tasks_error(monkeypatch, task_fn, error):
    """A worker killed mid-run ends the run (it had waited for that sweep forever), and a
    task's bad-input error reaches the caller as itself; no worker is left running."""
    from kitsuke.acquisition import acquire as acq

    monkeypatch.setattr(acq, "_sweep_task", task_fn)  # the workers are forked after this
    before = set(multiprocessing.active_children())
    t0 = time.perf_counter()
    with pytest.raises(error):
        acq._pooled(list(range(8)), 2, tqdm(disable=True))
    assert time.perf_counter() - t0 < 20
    deadline = time.perf_counter() + 10.0  # a terminated worker is reaped once it has exited
    while set(multiprocessing.active_children()) - before and time.perf_counter() < deadline:
        time.sleep(0.1)
    assert not set(multiprocessing.active_children()) - before


def test_a_dead_worker_is_one_line(monkeypatch):
    """The run a killed worker ended printed BrokenProcessPool's traceback, exit 1."""
    from kitsuke.acquisition import acquire as acq

    monkeypatch.setattr(acq, "_sweep_task", _dies_on_3)
    with pytest.raises(KitsukeInputError, match=r"^a pool of 2 sweep workers: one died \(killed, or out of memory\)"):
        acq._run_tasks(list(range(8)), 2, None, progress=False)


def test_a_direction_that_breaks_at_every_distance_tried_is_named():
    """One bisection step tries only half the bone's reach, which breaks: the reach came out
    0 m and the run ended after every sweep naming its own output as a bad profile."""

    with pytest.raises(KitsukeInputError, match=r"^garment komon, body M: the (left|right) (knee|ankle) broke the "
                                                r"kimono at every distance tried in direction \d+°, down to "):
        acquire_many([Job("komon", "M")], step_deg=60.0, settings=replace(COARSE, bisection_steps=1), workers=1)


def test_a_garment_file_is_recorded_by_its_absolute_path(tmp_path, monkeypatch):
    """A catalog's garment was recorded as typed, relative to where the run was."""
    from importlib import resources

    from kitsuke.acquisition.acquire import _garment_source
    from kitsuke.cloth.garment import load_garment

    (tmp_path / "cat").mkdir()
    (tmp_path / "cat" / "mine.toml").write_bytes(resources.files("kitsuke.cloth").joinpath("data/komon.toml").read_bytes())
    monkeypatch.chdir(tmp_path)
    assert _garment_source(load_garment("cat/mine.toml")) == str(tmp_path.resolve() / "cat" / "mine.toml")
    assert _garment_source(load_garment("komon")) == "komon (preset)"


def test_more_workers_than_sweeps_start_one_a_sweep(monkeypatch):
    """``--workers 100000`` forked all of them at once (a fork pool starts every worker at its
    first task): thousands of processes, the machine stalled. A pool gets one worker a core at
    most, and a sweep."""
    from kitsuke.acquisition import acquire as acq

    asked = []

    def run_tasks(tasks, workers, scheduler, progress):
        asked.append((len(tasks), workers))
        raise KitsukeInputError("stop", "here")  # nothing run: only the pool's size is wanted

    monkeypatch.setattr(acq, "_run_tasks", run_tasks)
    with pytest.raises(KitsukeInputError, match="^stop: here$"):
        acquire_many([Job("komon", "M")], step_deg=60.0, settings=COARSE, workers=100_000)
    (n_tasks, workers), = asked
    assert n_tasks == 2 * 2 * len(acq.sweep_directions_deg(60.0)) and workers == min(n_tasks, os.cpu_count())


def test_the_rest_slices_cloth_never_re_dresses_either(monkeypatch):
    """K's ellipses are cut from the standing kimono (``acquire.rest_fits``), on the sweep's solver."""
    from kitsuke.acquisition import acquire

    built = []
    build = ClothSimulation.build.__func__

    def recorded(cls, *args, **kwargs):
        built.append(kwargs["settings"])
        return build(cls, *args, **kwargs)

    monkeypatch.setattr(ClothSimulation, "build", classmethod(recorded))
    acquire.rest_fits(load_garment("komon"), "M", COARSE)
    assert built and all(s.redress_after_s == 0.0 for s in built)
