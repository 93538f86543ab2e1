"""A campaign folder damaged after the fact (a chunk file truncated, a file
removed, a scenario edited by hand): every mc command that reads the damage
says so in one line naming the folder and the file or array, exits 2 and
writes nothing; an edited scenario or dispersion file is refused, not
resumed into a campaign that mixes two scenarios."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from kanechain.cli import main

from .test_campaign import files, mc_run

# (what is done to the folder, the commands that read it, what the line names)
DAMAGE = [
    ("truncate runs.zarr/meta/c/0", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr/meta: cannot be read (Zstd decompression error"),
    ("truncate runs.zarr/final/c/0/0", ("summary", "resume"),
     "runs.zarr/final: cannot be read (Zstd decompression error"),
    ("truncate runs.zarr/traj/c/0/0/0", ("trajectory",),
     "runs.zarr/traj: cannot be read (Zstd decompression error"),
    # a chunk file removed: Zarr would read the runs on record as ok as NaN
    ("remove runs.zarr/values/c/0/0", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr/values/c/0/0: missing (the chunk file of run 0, stored as finished)"),
    ("remove runs.zarr/final/c/0/0", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr/final/c/0/0: missing (the chunk file of run 0, stored as finished)"),
    ("remove runs.zarr/traj/c/0/0/0", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr/traj/c/0/0/0: missing (the chunk file of run 0, stored as finished)"),
    ("garble runs.zarr/meta/zarr.json", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr: cannot be read (Expecting value"),
    ("remove runs.zarr/traj", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr: cannot be read (no 'traj')"),
    ("remove runs.zarr", ("summary", "resume", "trajectory", "scenario"),
     "runs.zarr: cannot be read ("),
    ("garble campaign.toml", ("resume", "trajectory", "scenario"),
     "campaign.toml: cannot be read (Expected '=' after a key"),
    ("remove scenario.toml", ("resume", "trajectory", "scenario"),
     "scenario.toml: cannot be read (No such file or directory)"),
    ("edit scenario.toml", ("resume", "trajectory", "scenario"),
     "scenario.toml: changed since the campaign was made"),
    ("edit dispersions.toml", ("resume", "trajectory", "scenario"),
     "dispersions.toml: changed since the campaign was made"),
]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("damaged") / "ref"
    assert mc_run(out, "--workers", "1") == 0
    return out


def damage(folder: Path, what: str) -> None:
    verb, name = what.split(" ", 1)
    path = folder / name
    if verb == "truncate":
        with open(path, "r+b") as fh:
            fh.truncate(5)
    elif verb == "garble":
        path.write_text("garbage[\n")
    elif verb == "remove":
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    else:  # edit: a change that leaves the file valid TOML
        path.write_text(path.read_text() + "\n# edited\n")


def command(kind: str, out: Path, tmp: Path) -> list[str]:
    return {"summary": ["mc", "summary", str(out)],
            "resume": ["mc", "resume", str(out), "--workers", "1", "-q"],
            "trajectory": ["mc", "trajectory", str(out), "0", "-o", str(tmp / "run0.npz")],
            "scenario": ["mc", "scenario", str(out), "0", "-o", str(tmp / "run0.toml")]}[kind]


@pytest.mark.parametrize("what, kinds, says", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_a_damaged_campaign_folder_is_named_in_one_line(campaign, tmp_path, capsys, what, kinds,
                                                        says):
    out = tmp_path / "out"
    shutil.copytree(campaign, out)
    damage(out, what)
    before = files(tmp_path)
    for kind in kinds:
        capsys.readouterr()
        assert main(command(kind, out, tmp_path)) == 2, kind
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"kanechain: {out}: {says}"), (kind, err)
        assert files(tmp_path) == before, kind  # nothing written, nothing removed


def test_the_undamaged_folder_passes_the_same_commands(campaign, tmp_path):
    """The commands above succeed on the folder as made (so each refusal
    above is the damage's)."""
    out = tmp_path / "out"
    shutil.copytree(campaign, out)
    for kind in ("summary", "resume", "trajectory", "scenario"):
        assert main(command(kind, out, tmp_path)) == 0, kind
