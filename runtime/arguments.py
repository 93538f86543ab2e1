"""The command line's files, checked before any work is done: an input is a
readable file of the right kind, an output is a place the command can write
in a format it can write.  Every refusal is one ``Misuse`` line naming the
argument; nothing is written by a check, and no input is ever an output."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class Misuse(ValueError):
    """A command-line argument that cannot work (exit status 2)."""


# the first bytes of the files a user may hand a command by mistake
_MAGIC = ((b"PK\x03\x04", "npz"), (b"PK\x05\x06", "npz"), (b"\x93NUMPY", "npy"),
          (b"\x89PNG", "png"), (b"%PDF", "pdf"))
KIND_TEXT = {"npz": "an .npz archive (a trajectory?)", "npy": "an .npy array",
             "png": "a PNG image", "pdf": "a PDF document", "text": "a text file"}


def sniff(path: Path) -> str:
    """The kind of an existing file from its first bytes: npz, npy, png, pdf or text."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    return next((kind for magic, kind in _MAGIC if head.startswith(magic)), "text")


def _named(path: str, arg: str) -> Path:
    """The path of a file argument; an empty one (Path("") is the current folder) is refused."""
    if not str(path):
        raise Misuse(f"{arg}: an empty name, not a file")
    return Path(path)


def input_file(path: str, arg: str) -> tuple[Path, str]:
    """An existing, readable regular file and its kind."""
    p = _named(path, arg)
    if not p.exists():
        raise Misuse(f"{arg} {path}: no such file")
    if p.is_dir():
        raise Misuse(f"{arg} {path}: is a folder, not a file")
    if not p.is_file():
        raise Misuse(f"{arg} {path}: is not a regular file")
    try:
        return p, sniff(p)
    except OSError as err:
        raise Misuse(f"{arg} {path}: cannot read: {err.strerror}") from None


def scenario_input(path: str, arg: str = "scenario", what: str = "a scenario file") -> Path:
    """An existing text file: a scenario, or ``what`` (a dispersion file), TOML."""
    p, kind = input_file(path, arg)
    if kind != "text":
        raise Misuse(f"{arg} {path}: is {KIND_TEXT[kind]}, not {what} (TOML text)")
    return p


def trajectory_input(path: str, arg: str = "trajectory") -> Path:
    p, kind = input_file(path, arg)
    if kind != "npz":
        raise Misuse(f"{arg} {path}: is {KIND_TEXT[kind]}, not a trajectory file (.npz, "
                     f"written by kanechain run)")
    return p


def _writable_folder(folder: Path, arg: str, path: str) -> None:
    """Create and remove a temporary file: the only sure test that a place
    takes files (permissions, read-only mounts, /proc)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".kanechain-probe-")
    except OSError as err:
        raise Misuse(f"{arg} {path}: cannot write in {str(folder) or '.'}: "
                     f"{err.strerror or err}") from None
    os.close(fd)
    os.unlink(tmp)


def _not_an_input(p: Path, arg: str, path: str, inputs) -> None:
    for i in inputs:
        if p.exists() and Path(i).exists() and os.path.samefile(p, i):
            raise Misuse(f"{arg} {path}: is the input file {i}; it would be overwritten")


def output_file(path: str, arg: str, suffixes, inputs=()) -> Path:
    """A file the command may (over)write: a suffix it writes, not a folder,
    in an existing folder it can write in, not one of its inputs."""
    p = _named(path, arg)
    if p.is_dir():
        raise Misuse(f"{arg} {path}: is an existing folder; give a file name, e.g. "
                     f"{p / ('out' + next(iter(suffixes)))}")
    if p.suffix.lower() not in suffixes:
        got = f"a {p.suffix!r} file" if p.suffix else "a file without an extension"
        raise Misuse(f"{arg} {path}: cannot write {got} (this command writes "
                     f"{', '.join(suffixes)})")
    if p.exists() and not p.is_file():
        raise Misuse(f"{arg} {path}: exists and is not a regular file")
    _not_an_input(p, arg, path, inputs)
    _in_writable_folder(p, arg, path)
    return p


def _in_writable_folder(p: Path, arg: str, path: str) -> None:
    folder = p.parent
    if not folder.exists():
        raise Misuse(f"{arg} {path}: folder {folder} does not exist")
    if not folder.is_dir():
        raise Misuse(f"{arg} {path}: {folder} is not a folder")
    _writable_folder(folder, arg, path)


def new_folder(path: str, arg: str, hint: str = "") -> Path:
    """A folder the command creates whole (a campaign): absent or empty, in an
    existing folder it can write in.  ``hint`` follows the refusal of one
    that exists."""
    p = _named(path, arg)
    if p.exists() and not (p.is_dir() and not any(p.iterdir())):
        raise Misuse(f"{arg} {path}: exists{hint}")
    _in_writable_folder(p, arg, path)
    return p


def output_folder(path: str, arg: str, names, inputs=()) -> Path:
    """A folder that exists or can be made, and takes the files ``names``."""
    p = _named(path, arg)
    if p.exists() and not p.is_dir():
        raise Misuse(f"{arg} {path}: is an existing file, not a folder (this command writes "
                     f"{', '.join(names) or 'its files'} into a folder)")
    base = p
    while not base.exists():
        base = base.parent
    if not base.is_dir():
        raise Misuse(f"{arg} {path}: {base} is not a folder")
    for name in names:
        target = p / name
        if target.exists() and not target.is_file():
            raise Misuse(f"{arg} {path}: {target} exists and is not a regular file")
        _not_an_input(target, arg, path, inputs)
    _writable_folder(base, arg, path)
    return p
