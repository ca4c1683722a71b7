"""Write files so that they are complete or absent: temporary name, then rename.

- ``check_output``: an output refused before any work (a device, a folder, no permission);
- ``refuse_over_input``: a folder output's file that is one of the run's inputs;
- ``atomic_path``, ``write_text_atomic``, ``write_json_atomic``: one file;
- ``staged_folder``: a run's several files, all moved in at the end or none;
- ``remove_stale_temporaries``: what a killed run left of either.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import math
import os
import shutil
import socket
import stat
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

from kitsuke.errors import KitsukeInputError


def check_output(path: str | os.PathLike, folder: bool = False) -> Path:
    """Refuse, before any work, an output that cannot be written: one line naming it.

    ``path`` must be a regular file or not exist yet (a folder when ``folder``); the
    nearest folder above it that exists must be a writable folder: one that takes a new
    file, tried with an empty probe file removed at once (the permission bits alone let
    root through on /proc, refused only after the work). Nothing else is created.

    Raises
    ------
    KitsukeInputError
        The path is empty, a device, a folder (a file when ``folder``), under a file,
        or in a folder this user cannot write.
    """
    if not str(path):
        raise KitsukeInputError("output", "the path is empty")
    target = Path(path)
    if target.exists():
        mode = target.stat().st_mode
        if folder and not stat.S_ISDIR(mode):
            raise KitsukeInputError(str(target), "exists and is not a folder")
        if not folder and not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
            raise KitsukeInputError(str(target), f"exists and is {kind}; give a file name to write")
    parent = target if folder and target.exists() else target.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise KitsukeInputError(str(target), f"{parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise KitsukeInputError(str(target), f"cannot write in {parent} (permission denied)")
    try:
        fd, probe = tempfile.mkstemp(prefix=_PROBE_PREFIX, dir=parent)
    except OSError as exc:
        raise KitsukeInputError(str(target), f"cannot write in {parent} ({exc.strerror or exc})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return target


def _make_folders(folder: Path) -> list[Path]:
    """``mkdir -p folder``; the folders this call made, deepest first (not one that was there
    already under another spelling: in ``a/../b`` only ``a``). On failure, none is left made.

    Raises
    ------
    OSError
        A folder could not be made (a file in the way, no permission).
    """
    made: list[Path] = []
    try:
        for p in [*reversed(folder.parents), folder]:  # top down, as written
            if not p.exists():
                try:
                    p.mkdir()
                except FileExistsError:  # made meanwhile by someone else: theirs
                    continue
                made.append(p)
    except OSError:
        _remove_empty(made[::-1])
        raise
    return made[::-1]


def _remove_empty(folders: list[Path]) -> None:
    """Remove each of ``folders`` (deepest first) that is empty; anything with a file in it stays."""
    for folder in folders:
        with contextlib.suppress(OSError):
            folder.rmdir()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    On any exception the temporary file is removed, ``path`` is untouched, and the
    folders made for it are removed again. A temporary of ``path`` that a killed run
    left is removed first (``remove_stale_temporaries``). A ``path`` that is a device or a folder is
    refused (``check_output``): renamed over, ``/dev/null`` would become a file.
    """
    target = check_output(path)  # never renamed over a device or a folder
    made: list[Path] = []
    try:
        made = _make_folders(target.parent)
        remove_stale_temporaries(target.parent, target.name)
        fd, tmp = tempfile.mkstemp(prefix=f".{_temp_stem(target.name)}.{_owner_tag()}", suffix=".part",
                                   dir=target.parent)
    except OSError as exc:
        _remove_empty(made)
        raise KitsukeInputError(str(target), f"cannot write here ({exc.strerror or exc})") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        with _naming(target, tmp_path):
            yield tmp_path
        os.chmod(tmp_path, 0o644)  # mkstemp makes 0600; outputs are for others to read
        try:
            os.replace(tmp_path, target)
        except OSError as exc:
            raise KitsukeInputError(str(target), f"cannot write here ({exc.strerror or exc})") from None
        made = []  # written: its folders stay
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
        _remove_empty(made)


_STAGE_PREFIX = ".kitsuke-stage."
_PROBE_PREFIX = ".kitsuke-probe."  # check_output's empty file, removed as soon as made

#: A write that fails with one of these names no file (a full disk while a buffer is flushed).
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def _as_given(where: str, target: Path, tmp: Path) -> str | None:
    """``where`` with ``tmp`` (a temporary file, or a staging folder) put back as ``target``, the
    output the user named; None when ``where`` is not ``tmp`` or inside it."""
    path = Path(where)
    return str(target / path.relative_to(tmp)) if path.is_relative_to(tmp) else None


@contextlib.contextmanager
def _naming(target: Path, tmp: Path) -> Iterator[None]:
    """Re-raise an error about ``tmp`` or a file in it as about ``target``: the temporaries'
    hidden names are not what the user gave, and they are removed. A full disk's ``OSError``
    that names no file (a buffer flushed) is of ``target``; a ``KitsukeInputError`` of a
    temporary written inside this one (a writer's own ``atomic_path`` on it) names it too."""
    try:
        yield
    except KitsukeInputError as exc:
        given = _as_given(exc.where, target, tmp)
        if given is None:
            raise
        raise KitsukeInputError(given, exc.problem) from exc
    except OSError as exc:
        if exc.errno not in _FULL:
            raise
        name = str(target) if exc.filename is None else _as_given(str(exc.filename), target, tmp)
        if name is None:
            raise  # another file's error names that file
        raise OSError(exc.errno, exc.strerror or os.strerror(exc.errno), name) from exc


#: A file name longer than this (bytes) is shortened in its temporary's name: the host, pid and
#: random part took a legal 250-character name past the file system's 255.
_LONG_NAME_BYTES = 120


def _temp_stem(name: str) -> str:
    """``name`` as its temporaries carry it: itself, or a long one's start and a hash of it all."""
    if len(name.encode("utf-8")) <= _LONG_NAME_BYTES:
        return name
    start = name.encode("utf-8")[:80].decode("utf-8", errors="ignore")
    return f"{start}~{hashlib.sha256(name.encode('utf-8')).hexdigest()[:16]}"


def _host() -> str:
    """This machine's name as a temporary's name carries it (no dots)."""
    return socket.gethostname().replace(".", "-") or "host"


def _owner_tag() -> str:
    """``<host>.<pid>.``: written into a temporary's name, so that a later run can tell
    whether the run that made it is still alive."""
    return f"{_host()}.{os.getpid()}."


def _left_by_dead_run(rest: str) -> bool:
    """Whether a temporary's name after its prefix (``<host>.<pid>.<random>...``) names a
    process of this host that no longer exists. Another host's (a shared file system)
    and a live process's (any user's) are not."""
    host, _, rest = rest.partition(".")
    pid, _, rest = rest.partition(".")
    if host != _host() or not pid.isdigit() or not rest or int(pid) == os.getpid():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except (PermissionError, OverflowError):  # another user's process; no such pid number
        return False
    return False


def remove_stale_temporaries(folder: Path, name: str | None = None) -> list[Path]:
    """Remove what killed runs of this machine left in ``folder``: staging folders
    (``.kitsuke-stage.<host>.<pid>.*``) and, when ``name`` is given, that file's
    temporaries (``.<name>.<host>.<pid>.*.part``).

    A run stopped by SIGKILL (or a power cut) never reaches its clean-up, so its
    temporaries stay. Removed here: those whose process no longer exists. Returns the
    paths removed.
    """
    removed = []
    for stage in folder.glob(f"{_STAGE_PREFIX}*"):
        if stage.is_dir() and not stage.is_symlink() and _left_by_dead_run(stage.name[len(_STAGE_PREFIX):]):
            shutil.rmtree(stage, ignore_errors=True)
            removed.append(stage)
    if name is not None:
        start = f".{_temp_stem(name)}."
        for part in folder.glob(f"{glob.escape(start)}*.part"):
            if part.is_file() and not part.is_symlink() and _left_by_dead_run(part.name[len(start):]):
                with contextlib.suppress(OSError):
                    part.unlink()
                    removed.append(part)
    return removed


def refuse_over_input(dest: str | os.PathLike, protect: Mapping[Path, str]) -> None:
    """Refuse a folder output's file ``dest`` that is one of the run's inputs (``protect``: real
    path -> what it is, "--profile"): simulate's kimono.png replaced the garment's own pattern
    beside it, exit 0.

    Raises
    ------
    KitsukeInputError
        Naming ``dest`` and the input it is.
    """
    what = protect.get(Path(os.path.realpath(dest)))
    if what is not None:
        raise KitsukeInputError(str(dest), f"is the file given as {what}, which this run would write over; "
                                           "give the output folder another place")


@contextlib.contextmanager
def staged_folder(
    path: str | os.PathLike, replaces: tuple[str, ...] = (), protect: Mapping[Path, str] | None = None
) -> Iterator[Path]:
    """Yield a temporary folder inside ``path``; when the block ends without error, move every
    file written in it into ``path``, each by a rename.

    A command with several outputs (``simulate``, ``demo``) writes them all here: on any
    exception the temporary folder is removed, and ``path`` holds none of this run's files
    (a ``path`` made for the run, and the folders made above it, are removed again). Files
    already in ``path`` that this run does not write are kept, except those matching a
    ``replaces`` glob (the command's own names, ``frame_*.obj``): an earlier run's, which
    would otherwise stand among this run's as if of it; a subfolder that leaves empty goes
    too. Inside, not beside: the renames stay on one file system (a symlinked or mounted
    ``path``) and need no right to write in ``path``'s parent. A staging folder that a
    killed run left in ``path`` is removed first (``remove_stale_temporaries``). ``protect``: the
    files the run reads (real path -> what it is, "--profile"): one that a file of the run would
    replace refuses the whole move, before the first file, and a ``replaces`` glob leaves them.
    """
    target = check_output(path, folder=True)
    protected = {Path(os.path.realpath(p)): what for p, what in (protect or {}).items()}
    made: list[Path] = []
    try:
        made = _make_folders(target)
        remove_stale_temporaries(target)
        tmp = Path(tempfile.mkdtemp(prefix=_STAGE_PREFIX + _owner_tag(), dir=target))
    except OSError as exc:
        _remove_empty(made)
        raise KitsukeInputError(str(target), f"cannot write here ({exc.strerror or exc})") from None
    try:
        with _naming(target, tmp):
            yield tmp
        files = sorted(f for f in tmp.rglob("*") if f.is_file())
        for f in files:  # every destination checked before the first file moves
            refuse_over_input(check_output(target / f.relative_to(tmp)), protected)
        for f in files:
            dest = target / f.relative_to(tmp)
            try:
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(f, dest)
            except OSError as exc:
                raise KitsukeInputError(str(dest), f"cannot write here ({exc.strerror or exc})") from None
        written = {target / f.relative_to(tmp) for f in files}
        inside = target.resolve()
        emptied: set[Path] = set()
        for pattern in replaces:
            for old in target.glob(pattern):
                # not through a symlink out of the folder: only what a run of this command left here
                if (old.is_file() and old not in written and old.resolve().parent.is_relative_to(inside)
                        and old.resolve() not in protected):
                    old.unlink()
                    emptied.update(p for p in old.parents if p.is_relative_to(target) and p != target)
        _remove_empty(sorted(emptied, key=lambda p: -len(p.parts)))  # keyframes/front_lift/, then keyframes/
        made = []  # the run's folder stays
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)  # only if empty: nothing of anyone else's is removed


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, by Python's own file calls: an encoder that writes
    to the file itself can lose a failed write (Pillow's JPEG on a full disk: a truncated photo
    renamed into place, exit 0), so pictures are encoded in memory first."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def finite_json(value: object) -> object:
    """``value`` with every non-finite float replaced by None, through dicts, lists and tuples."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def write_json_atomic(path: str | os.PathLike, data: dict, indent: int = 2) -> None:
    """Write ``data`` as indented UTF-8 JSON to ``path`` atomically.

    A float that is not finite (a ratio to a motion that never moves, a strain of a
    run with no edges) is written as null: JSON has no NaN or Infinity, and strict
    readers refuse Python's.
    """
    text = json.dumps(finite_json(data), indent=indent, ensure_ascii=False, allow_nan=False)
    write_text_atomic(path, text + "\n")
