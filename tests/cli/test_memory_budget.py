"""--memory-budget and GLTRACK_MEMORY_BUDGET on the command line: exit 2 with the figure, nothing written."""

from support.cli import invoke
from support.paper import PAPER


def test_cli_option_refuses_a_normal_spec_under_a_small_budget(tmp_path):
    code, out, err = invoke("compile", str(PAPER), "--out", str(tmp_path / "o"), "-q", "--memory-budget", "10MiB",
                             "--solver", "sparse")
    assert code == 2 and not (tmp_path / "o" / "paper-crane").exists()
    assert err.count("\n") == 1 and "needing about 27.9 MiB, over the 10 MiB memory budget" in err, err
    code, _, err = invoke("compile", str(PAPER), "--out", str(tmp_path / "o"), "-q", "--memory-budget", "1GiB")
    assert code == 0, err


def test_env_budget_applies_and_bad_env_is_exit_2(tmp_path, monkeypatch):
    monkeypatch.setenv("GLTRACK_MEMORY_BUDGET", "2MiB")  # the banded paper solve needs ~6 MiB
    code, _, err = invoke("compile", str(PAPER), "--out", str(tmp_path / "o"), "-q")
    assert code == 2 and "over the 2 MiB memory budget" in err
    monkeypatch.setenv("GLTRACK_MEMORY_BUDGET", "lots")
    code, _, err = invoke("compile", str(PAPER), "--out", str(tmp_path / "o"), "-q")
    assert code == 2 and err.startswith("gltrack: error: GLTRACK_MEMORY_BUDGET: memory budget must be") \
        and err.count("\n") == 1, err


def test_bad_option_is_exit_2(tmp_path):
    code, _, err = invoke("compile", str(PAPER), "--out", str(tmp_path / "o"), "--memory-budget", "-1")
    assert code == 2 and "--memory-budget" in err and not (tmp_path / "o").exists()
