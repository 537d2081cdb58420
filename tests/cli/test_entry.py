"""The plain-``compile`` fast path of the entry point against the typer application: the same
options, the same results, and everything else handed to typer."""

import sys
from pathlib import Path

import pytest

from gltrack.cli import entry

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "specs" / "paper-crane.yaml"


def test_fast_path_knows_exactly_the_options_of_the_typer_command():
    import typer.main

    from gltrack.cli.app import app

    cmd = typer.main.get_command(app).commands["compile"]
    declared = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts) if o.startswith("-")}
    handled = set(entry.VALUE_OPTIONS) | set(entry.FLAG_OPTIONS)
    assert handled | {"--verify"} == declared - {"--help"}


@pytest.mark.parametrize("argv", [
    ["compile"], ["compile", "--help"], ["--help"], ["schema"], ["check", "x"],
    ["compile", "a.yaml", "--verify"], ["compile", "a.yaml", "--jobs", "two"], ["compile", "a.yaml", "-qk"],
    ["compile", "a.yaml", "--out"], ["compile", "a.yaml", "--bogus"], ["compile", "a.yaml", "-o=x"],
])
def test_anything_but_a_plain_compile_goes_to_typer(argv):
    assert entry.parse_compile(argv) is None


def test_parse_plain_compile():
    opts = entry.parse_compile(["--traceback", "compile", "a.yaml", "b.yaml", "-o", "o", "--jobs=2", "-q",
                                "--solver", "sparse", "--memory-budget=1GiB", "-k"])
    assert opts == {"specs": ["a.yaml", "b.yaml"], "out": "o", "solver": "sparse", "jobs": 2,
                    "memory_budget": "1GiB", "quiet": True, "keep_going": True, "traceback": True}


@pytest.mark.parametrize("extra", [["-q"], ["--jobs", "-1"], ["--solver", "qr"], ["--memory-budget", "lots"], []])
def test_same_result_as_typer(extra, tmp_path, capsys):
    from gltrack.cli.app import main as typer_main

    argv = ["compile", str(PAPER), *extra]
    rc_fast = entry.main([*argv, "--out", str(tmp_path / "a")])
    fast = capsys.readouterr()
    rc_typer = typer_main([*argv, "--out", str(tmp_path / "b")])
    slow = capsys.readouterr()
    assert rc_fast == rc_typer
    assert fast.err.replace(str(tmp_path / "a"), "") == slow.err.replace(str(tmp_path / "b"), "")
    assert fast.out.count("paper-crane") == slow.out.count("paper-crane")
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    assert files_a == files_b
    for f in files_a:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


def test_plain_compile_does_not_load_typer(tmp_path):
    import subprocess

    code = ("import sys; from gltrack.cli import main; "
            f"rc = main(['compile', {str(PAPER)!r}, '--out', {str(tmp_path)!r}, '-q']); "
            "print(rc, 'typer' in sys.modules, 'rich' in sys.modules, 'scipy.sparse' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert out.stdout.split()[:3] == ["0", "False", "False"], out.stderr


def test_a_plain_compile_runs_blas_on_one_thread_whatever_the_environment(tmp_path):
    """The fast path sets the BLAS thread count before numpy loads (not threadpoolctl per
    compile): a fresh process told to use 2 threads compiles, and its BLAS pools have 1."""
    import os
    import subprocess

    code = ("import sys; from gltrack.cli.entry import main; "
            f"rc = main(['compile', {str(PAPER)!r}, '-o', {str(tmp_path)!r}, '-q']); "
            "from threadpoolctl import threadpool_info; "
            "print(rc, sorted({i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'}))")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "[1]"]
    assert (tmp_path / "paper-crane" / "report.json").exists()
