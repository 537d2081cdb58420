"""atomic_output_dir: one folder written as a whole set, the old set kept on failure, staging
leftovers of dead runs removed and those of live runs left alone."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from gltrack.constants import STAGE_PREFIX
from gltrack.errors import OutputError
from gltrack.io.atomic import atomic_output_dir, clean_stale


def tree(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_writes_text_bytes_and_callables(tmp_path):
    def write_png(path):
        path.write_bytes(b"\x89PNG")

    final = atomic_output_dir(tmp_path / "out", "a", {"x.txt": "é\n", "y.bin": b"\x00\xff", "z.png": write_png})
    assert final == tmp_path / "out" / "a"
    assert tree(final) == {"x.txt": "é\n".encode(), "y.bin": b"\x00\xff", "z.png": b"\x89PNG"}
    assert oct(final.stat().st_mode & 0o777) == oct(0o755)
    assert os.listdir(tmp_path / "out") == ["a"]


def test_a_new_set_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "out"
    atomic_output_dir(out, "a", {"old.txt": "1", "both.txt": "1"})
    atomic_output_dir(out, "a", {"both.txt": "2", "new.txt": "2"})
    assert tree(out / "a") == {"both.txt": b"2", "new.txt": b"2"}  # no file of the old set survives
    assert os.listdir(out) == ["a"]


def test_a_failure_while_writing_keeps_the_old_set_and_no_staging(tmp_path):
    out = tmp_path / "out"
    atomic_output_dir(out, "a", {"f.txt": "old"})

    def boom(path):
        path.write_text("half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_output_dir(out, "a", {"f.txt": "new", "g.txt": boom})
    assert tree(out / "a") == {"f.txt": b"old"}
    assert os.listdir(out) == ["a"]


def test_stale_staging_folders_dead_removed_live_kept(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    dead_pid = int(dead.stdout)  # a process that has exited
    live_pid = os.getppid()  # alive for as long as this test runs
    (out / f"{STAGE_PREFIX}a-new-xyz-{dead_pid}").mkdir()
    (out / f"{STAGE_PREFIX}a-old-{dead_pid}").mkdir()
    (out / f"{STAGE_PREFIX}b-new-xyz-{live_pid}").mkdir()
    (out / "keep").mkdir()
    clean_stale(out)
    assert sorted(os.listdir(out)) == sorted([f"{STAGE_PREFIX}b-new-xyz-{live_pid}", "keep"])
    # and every write cleans up the same way
    (out / f"{STAGE_PREFIX}c-new-xyz-{dead_pid}").mkdir()
    atomic_output_dir(out, "c", {"f": "x"})
    assert sorted(os.listdir(out)) == sorted([f"{STAGE_PREFIX}b-new-xyz-{live_pid}", "c", "keep"])


def test_the_output_path_must_be_a_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match=f"{f}: "):
        atomic_output_dir(f, "a", {"g": "y"})
    assert f.read_text() == "x"
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputError, match="dangling link"):
        atomic_output_dir(link, "a", {"g": "y"})
    assert not (tmp_path / "nowhere").exists()
