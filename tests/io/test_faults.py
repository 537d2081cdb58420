"""Faults: SIGKILL at random moments, a full disk, a read-only output folder.

Kill test: many compiles into one out/ folder, each killed after a random delay; after
every kill each OUT/<name>/ present is a complete set consistent with its report (the
atomic staging + rename), and the next normal run removes the staging folders left behind.
`make test` runs GLTRACK_KILL_ROUNDS=30 rounds (about 20 s), `make fuzz` 200.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.cli import invoke, run_cli
from support.fuzz import check_folder_consistent
from support.paper import ROOT

from gltrack.constants import STAGE_PREFIX

KILL_ROUNDS = int(os.environ.get("GLTRACK_KILL_ROUNDS", "30") or 30)
FAST_SPECS = ["paper-crane", "crane1d-damped", "flexible-axis"]


def _specs(folder: Path, rng: random.Random) -> list[Path]:
    """The fast shipped specs, each with a random dt: a mixed set would show in n and the hash."""
    out = []
    for name in FAST_SPECS:
        text = (ROOT / "specs" / f"{name}.yaml").read_text()
        dt = rng.choice(["0.01", "0.008", "0.0125"])
        p = folder / f"{name}.yaml"
        p.write_text(text.replace("dt: 0.01", f"dt: {dt}"))
        out.append(p)
    return out


def _check_out(out: Path) -> int:
    """Every visible folder is a complete consistent set; return how many there are."""
    if not out.exists():
        return 0
    n = 0
    for e in out.iterdir():
        if e.name.startswith(STAGE_PREFIX):
            continue  # a killed run's staging folder: invisible to readers, removed by the next run
        assert e.is_dir() and not e.is_symlink(), e
        check_folder_consistent(e)
        n += 1
    return n


@pytest.mark.slow
def test_sigkill_at_random_moments_leaves_only_complete_sets(tmp_path):
    rng = random.Random(7)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # for the killed runs (Popen: they must run in the background)
    # time full runs, to spread the kills over one: the faster of two (the first pays cold
    # caches, and on a loaded machine one slow timing made most later runs finish unkilled)
    full = float("inf")
    for _ in range(2):
        specs = _specs(tmp_path, rng)
        t0 = time.monotonic()
        r = run_cli("compile", *specs, "--out", out, "-q", timeout=120)
        assert r.code == 0, r.stderr
        full = min(full, time.monotonic() - t0)
    killed = finished = 0
    stale_seen = 0
    for rnd in range(KILL_ROUNDS):
        specs = _specs(tmp_path, rng)
        jobs = ["--jobs", "2"] if rnd % 5 == 4 else []
        p = subprocess.Popen([sys.executable, "-m", "gltrack", "compile", *map(str, specs), "--out", str(out), "-q",
                              *jobs], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             start_new_session=True)
        time.sleep(rng.uniform(0.1, 1.0) * full)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)  # the compiler and its workers
            killed += 1
        else:
            finished += 1
            assert p.returncode == 0, p.stderr.read()
        p.wait(timeout=60)
        p.stderr.close()
        _check_out(out)
        stale_seen += sum(e.name.startswith(STAGE_PREFIX) for e in out.iterdir()) if out.exists() else 0
    assert killed >= KILL_ROUNDS // 3, (killed, finished)
    # one more normal run: everything complete, and no staging folder left behind
    specs = _specs(tmp_path, rng)
    r = run_cli("compile", *specs, "--out", out, "-q", timeout=120)
    assert r.code == 0, r.stderr
    assert _check_out(out) == len(FAST_SPECS)
    assert [e.name for e in out.iterdir() if e.name.startswith(STAGE_PREFIX)] == []
    print(f"kill test: {KILL_ROUNDS} rounds, {killed} killed, {finished} finished, "
          f"{stale_seen} staging folders seen between rounds")


# ---- full disk and read-only output folders (real filesystems: a tmpfs, as root) -----------------


def _mount_tmpfs(path: Path, opts: str) -> None:
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip() or 'not root'}); needs root or CAP_SYS_ADMIN")


def _umount(path: Path) -> None:
    subprocess.run(["umount", "-l", str(path)], capture_output=True)


@pytest.fixture
def tmpfs(tmp_path):
    mounted = []

    def make(name: str, opts: str) -> Path:
        p = tmp_path / name
        _mount_tmpfs(p, opts)
        mounted.append(p)
        return p

    yield make
    for p in mounted:
        _umount(p)


PAPER = ROOT / "specs" / "paper-crane.yaml"


def test_full_disk_is_exit_2_and_leaves_nothing_partial(tmpfs):
    disk = tmpfs("full", "size=64k")
    code, _, err = invoke("compile", PAPER, "--out", disk / "out", "-q")
    assert code == 2 and err == f"gltrack: error: {disk / 'out'}: no space left on device\n", err
    assert sorted(os.listdir(disk / "out")) == []  # no partial file, no staging folder


def test_full_disk_keeps_the_previous_set(tmpfs):
    disk = tmpfs("fill", "size=2m")
    out = disk / "out"
    assert invoke("compile", PAPER, "--out", out, "-q")[0] == 0
    before = {f.name: f.read_bytes() for f in (out / "paper-crane").iterdir()}
    with open(disk / "filler", "wb") as fh:  # fill the rest of the disk
        try:
            while True:
                fh.write(b"\0" * 65536)
        except OSError:
            pass
    code, _, err = invoke("compile", PAPER, "--out", out, "-q")
    assert code == 2 and "no space left on device" in err, err
    assert {f.name: f.read_bytes() for f in (out / "paper-crane").iterdir()} == before
    assert sorted(os.listdir(out)) == ["paper-crane"]


def test_read_only_output_folder_is_exit_2(tmpfs):
    ro = tmpfs("ro", "size=1m")
    assert invoke("compile", PAPER, "--out", ro / "out", "-q")[0] == 0
    before = (ro / "out" / "paper-crane" / "setpoints.csv").read_bytes()
    r = subprocess.run(["mount", "-o", "remount,ro", str(ro)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot remount read-only: {r.stderr.strip()}")
    for out in (ro / "out", ro / "new-out"):  # an existing folder, and one that would have to be created
        code, _, err = invoke("compile", PAPER, "--out", out, "-q")
        assert code == 2, err
        assert err.startswith(f"gltrack: error: {out}: ") and "read-only file system" in err.lower(), err
        assert err.count("\n") == 1
    assert (ro / "out" / "paper-crane" / "setpoints.csv").read_bytes() == before
    assert not (ro / "new-out").exists()


def test_unwritable_folder_for_a_non_root_user_is_exit_2(tmp_path):
    # root ignores permission bits: simulate EACCES where the staging folder is created
    import tempfile

    out = tmp_path / "out"
    out.mkdir()
    orig = tempfile.mkdtemp

    def deny(*a, **k):
        raise PermissionError(13, "Permission denied")

    tempfile.mkdtemp = deny
    try:
        code, _, err = invoke("compile", PAPER, "--out", out, "-q")
    finally:
        tempfile.mkdtemp = orig
    assert code == 2 and err == f"gltrack: error: {out}: permission denied (the output folder is not writable)\n"
    assert os.listdir(out) == []


def test_an_error_message_names_the_output_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = invoke("compile", PAPER, "--out", f, "-q")
    assert code == 2, err
    assert err.startswith(f"gltrack: error: {f}") and err.count("\n") == 1, err
    code, _, err = invoke("compile", PAPER, "--out", f / "sub", "-q")
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
