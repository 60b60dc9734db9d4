"""Output folders that never lose a user's files (``pushmpc run`` / ``reproduce``).

The contract (README, "Command line"):

* a run writes into a temporary hidden sibling of its output folder and renames it into place
  when it ends; an interrupted or failed run removes the temporary folder (SIGINT and SIGTERM
  alike, see :mod:`pushmpc.cli`) and any parent folder it created;
* an output folder that exists and is not empty is refused (:class:`OutputError`, exit 2),
  unless ``overwrite``: then only the files that pushmpc wrote there, listed with their SHA-256
  in the folder's :data:`MANIFEST`, are replaced; any other file (a user's, or one of pushmpc's
  that was edited since) is kept, and a new output that would replace it is refused;
* the current folder, its parents, the home folder, ``runs/`` itself, the folder holding the
  scenario file, and a symbolic link are never output folders;
* :func:`slug` turns a scenario's ``name`` into a folder name that stays inside ``runs/``.

Nothing here deletes a directory that pushmpc did not create, or a file not in a manifest
with matching content.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import unicodedata
from collections.abc import Iterator
from pathlib import Path, PurePosixPath
from typing import Any

from pushmpc.interrupts import raise_pending

__all__ = ["MANIFEST", "OutputError", "OutputFolder", "default_out", "slug"]

#: Written into every output folder: which files pushmpc wrote there, with their SHA-256.
MANIFEST = ".pushmpc-manifest.json"
_NAME_MAX = 255  # bytes in one path component (Linux, macOS)
_SLUG_MAX = 80


class OutputError(Exception):
    """The output folder cannot be used (exit code 2); the message names the flag."""


def slug(name: str) -> str:
    """A folder name for ``name``: ASCII letters, digits, ``.``, ``_`` and ``-`` only, no
    leading dot or dash, at most 80 characters; ``"scenario"`` if nothing is left."""
    text = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^A-Za-z0-9._-]+", "-", text)
    text = re.sub(r"-{2,}", "-", text).strip("-.")
    text = text[:_SLUG_MAX].rstrip("-.")
    return text or "scenario"


def default_out(name: str) -> Path:
    """``runs/<slug(name)>``."""
    return Path("runs") / slug(name)


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block ends (no half-moved output folder)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _is_plain_rel(rel: str) -> bool:
    """A manifest entry: a normalised relative POSIX path with no ``..``, ``.`` or NUL."""
    if not isinstance(rel, str) or not rel or "\0" in rel or "\\" in rel or rel == MANIFEST:
        return False
    parts = PurePosixPath(rel).parts
    return (not rel.startswith("/") and "/".join(parts) == rel
            and all(p not in ("", ".", "..") for p in parts))


def _member(root: Path, rel: str) -> os.stat_result | None:
    """``lstat`` of ``root/rel`` if every folder on the way is a real folder (no symlink), else
    None; None too if it does not exist."""
    cur = root
    parts = PurePosixPath(rel).parts
    for part in parts[:-1]:
        cur = cur / part
        try:
            st = os.lstat(cur)
        except OSError:
            return None
        if not stat.S_ISDIR(st.st_mode):
            return None
    try:
        return os.lstat(root / rel)
    except OSError:
        return None


def _tree_files(root: Path) -> list[str]:
    """Relative POSIX paths of the files under ``root`` (not following links)."""
    out = []
    for dirpath, _dirs, files in os.walk(root):
        base = Path(dirpath).relative_to(root)
        out += [(base / f).as_posix() for f in files]
    return sorted(out)


def read_manifest(folder: Path) -> dict[str, str] | None:
    """``{relative path: sha256}`` of the files pushmpc wrote into ``folder``; None if the
    folder has no valid manifest. Entries that are not plain relative paths are dropped."""
    st = _member(folder, MANIFEST)
    if st is None or not stat.S_ISREG(st.st_mode) or st.st_size > 16 * 2**20:
        return None
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, dict):
        return None
    return {k: v for k, v in files.items() if _is_plain_rel(k) and isinstance(v, str)}


def _check_name(out: Path, flag: str) -> None:
    text = str(out)
    if "\0" in text:
        raise OutputError(f"{flag}: the folder name contains a NUL byte")
    if not text.strip():
        raise OutputError(f"{flag}: empty folder name")
    for part in out.parts:
        if len(os.fsencode(part)) > _NAME_MAX:
            raise OutputError(f"{flag}: a folder name is longer than {_NAME_MAX} bytes "
                              f"({len(os.fsencode(part))})")


def protected_reason(target: Path, scenario: Path | None = None) -> str | None:
    """Why ``target`` (resolved) may never be an output folder, or None."""
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents:
        return "it is the current folder or one of its parents"
    try:
        home = Path.home().resolve()
    except (RuntimeError, KeyError):  # pragma: no cover - no home folder
        home = None
    if home is not None and (target == home or target in home.parents):
        return "it is the home folder or one of its parents"
    if target == (cwd / "runs").resolve():
        return "it is runs/ itself (runs go into runs/NAME)"
    if scenario is not None:
        with contextlib.suppress(OSError, ValueError, RuntimeError):
            if target in scenario.resolve().parents:
                return "it holds the scenario file"
    return None


class OutputFolder:
    """Write a job's outputs into :attr:`tmp`, then :meth:`commit` them to ``out``.

    Use as a context manager: leaving it with an exception (including KeyboardInterrupt)
    removes the temporary folder and the parent folders it created. ``flag`` names the option
    in error messages; ``scenario`` is the scenario file (its folder is protected).
    """

    def __init__(self, out: Path, *, overwrite: bool = False, scenario: Path | None = None,
                 flag: str = "--out", command: str = "run") -> None:
        self.out = Path(out)
        self.flag = flag
        self.overwrite = overwrite
        self.command = command
        self._created: list[Path] = []
        self.tmp: Path | None = None
        self._fill = False
        self.target = self._check(scenario)

    # ------------------------------------------------------------------ checks
    def _check(self, scenario: Path | None) -> Path:
        out, flag = self.out, self.flag
        _check_name(out, flag)
        absolute = Path(os.path.abspath(out))
        if absolute.is_symlink():
            raise OutputError(f"{flag}: {out} is a symbolic link; name the folder itself")
        try:
            target = absolute.resolve()
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"{flag}: cannot use {out}: {exc}") from None
        why = protected_reason(target, scenario)
        if why is not None:
            raise OutputError(f"{flag}: refusing to write into {out}: {why}; choose a new "
                              "folder")
        try:
            st = os.lstat(target)
        except FileNotFoundError:
            return target
        except OSError as exc:
            raise OutputError(f"{flag}: cannot create {out}: {exc.strerror}") from None
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{flag}: {out} exists and is not a folder; choose a new folder")
        try:
            empty = not any(os.scandir(target))
        except OSError as exc:
            raise OutputError(f"{flag}: cannot read {out}: {exc.strerror}") from None
        if not empty:
            if not self.overwrite:
                raise OutputError(
                    f"{flag}: {out} exists and is not empty; choose a new folder, or add "
                    "--overwrite to replace the files an earlier pushmpc run wrote there")
            if read_manifest(target) is None:
                raise OutputError(
                    f"{flag}: {out} was not written by pushmpc (no {MANIFEST}); --overwrite "
                    "replaces only pushmpc's own files: choose a new folder")
        self._fill = True
        return target

    # ------------------------------------------------------------------ lifecycle
    def __enter__(self) -> OutputFolder:
        parent = self.target.parent
        missing = [p for p in [parent, *parent.parents] if not p.exists()]
        try:
            for p in reversed(missing):
                p.mkdir()
                self._created.append(p)
            stem = self.target.name[:40]
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{stem}.pushmpc-tmp.", dir=parent))
        except OSError as exc:
            self._remove_created()
            raise OutputError(f"{self.flag}: cannot create {self.out}: "
                              f"{exc.strerror or exc}") from None
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is not None:
            self.discard()

    def discard(self) -> None:
        """Remove the temporary folder and the parents created for it."""
        with signals_blocked():
            if self.tmp is not None:
                shutil.rmtree(self.tmp, ignore_errors=True)
                self.tmp = None
            self._remove_created()

    def _remove_created(self) -> None:
        for p in reversed(self._created):
            with contextlib.suppress(OSError):
                p.rmdir()  # only if still empty
        self._created = []

    def commit(self) -> None:
        """Write the manifest and move the outputs into place (signals held meanwhile)."""
        tmp = self.tmp
        assert tmp is not None, "commit() outside the with block"
        raise_pending()  # an interrupt swallowed by a C callback: no output, as for any other
        with signals_blocked():
            files = [f for f in _tree_files(tmp) if f != MANIFEST]
            manifest = {"written_by": "pushmpc", "command": self.command,
                        "files": {f: _sha256(tmp / f) for f in files}}
            (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
            umask = os.umask(0)
            os.umask(umask)
            tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private: the usual permissions
            if not self._fill:
                try:
                    os.rename(tmp, self.target)
                except OSError as exc:
                    raise OutputError(f"{self.flag}: cannot create {self.out}: "
                                      f"{exc.strerror}") from None
                self.tmp = None
                self._created = []
                return
            self._merge(tmp, files)

    def _merge(self, tmp: Path, files: list[str]) -> None:
        """Move the new files into the existing folder, replacing only pushmpc's own."""
        out = self.target
        old = read_manifest(out) or {}
        ours = {rel for rel, digest in old.items()
                if (st := _member(out, rel)) is not None and stat.S_ISREG(st.st_mode)
                and _sha256(out / rel) == digest}
        for rel in [*files, MANIFEST]:
            st = _member(out, rel)
            blocked = st is None and any(
                (s := _member(out, a)) is not None and not stat.S_ISDIR(s.st_mode)
                for a in _ancestors(rel))
            if blocked or (st is not None and rel != MANIFEST and rel not in ours):
                raise OutputError(
                    f"{self.flag}: {self.out}/{rel} exists and was not written by pushmpc (or "
                    "was edited since); it is kept: choose a new folder")
        for rel in sorted(ours - set(files)):
            (out / rel).unlink()
        for rel in [*files, MANIFEST]:
            dest = out / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / rel, dest)
        for rel in sorted(ours - set(files), key=lambda r: -r.count("/")):
            for a in reversed(_ancestors(rel)):
                with contextlib.suppress(OSError):
                    (out / a).rmdir()  # only the folders left empty
        shutil.rmtree(tmp, ignore_errors=True)
        self.tmp = None
        self._created = []


def _ancestors(rel: str) -> list[str]:
    """``a/b/c`` → ``["a", "a/b"]``."""
    parts = PurePosixPath(rel).parts
    return ["/".join(parts[:i]) for i in range(1, len(parts))]
