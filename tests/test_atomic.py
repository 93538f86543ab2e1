"""Atomic writes leave either the whole file, with ordinary permissions, or nothing."""

import os
import stat

import pytest

from kanechain.atomic import atomic_path


def test_written_file_has_umask_permissions(tmp_path):
    target = tmp_path / "out.npz"
    with atomic_path(target) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    assert target.read_bytes() == b"x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz"]


def test_failure_leaves_nothing_and_keeps_old_file(tmp_path):
    target = tmp_path / "out.npz"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            with open(tmp, "wb") as fh:
                fh.write(b"partial")
            raise RuntimeError("integration failed")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz"]
