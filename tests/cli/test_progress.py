"""Progress of a long compile on stderr: on a terminal only (a pty here), never with --quiet
or when stderr is a pipe; the stage names come from the compile itself."""

import os
import pty
import select
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "paper-crane.yaml"


def _run(args, tmp_path, tty: bool):
    env = dict(os.environ, GLTRACK_PROGRESS_AFTER="0", PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "gltrack", "compile", str(SPEC), "--out", str(tmp_path), *args]
    if not tty:
        p = subprocess.run(cmd, env=env, capture_output=True, timeout=300)
        return p.returncode, p.stderr
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        r, _, _ = select.select([master], [], [], 0.2)
        if r:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the pty
                break
            if not chunk:
                break
            out += chunk
        elif p.poll() is not None:
            break
    p.wait(timeout=300)
    os.close(master)
    return p.returncode, out


def test_progress_on_a_terminal(tmp_path):
    rc, err = _run([], tmp_path, tty=True)
    assert rc == 0
    assert b"gltrack: " + str(SPEC).encode() + b": " in err
    stages = [s for s in (b"reading", b"solve", b"error estimate", b"limits", b"writing") if s + b" (" in err]
    assert stages, err[-500:]
    assert err.endswith(b"\r\x1b[K")  # the line is erased when the compile ends
    assert b"error" not in err.replace(b"error estimate", b"")


def test_no_progress_when_quiet_or_not_a_terminal(tmp_path):
    rc, err = _run(["--quiet"], tmp_path / "a", tty=True)
    assert rc == 0 and err == b""
    rc, err = _run([], tmp_path / "b", tty=False)
    assert rc == 0 and err == b""
