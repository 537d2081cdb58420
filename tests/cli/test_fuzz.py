"""Bad input never crashes: property-based mutations of the shipped specs.

Every mutation of :mod:`support.fuzz` breaks a spec in a known way (wrong types, missing and
unknown keys, NaN/inf, zero or negative values, bad waypoints, mismatched matrices, bad
expressions, huge exponents, deep nesting, alias bombs, non-UTF-8 bytes, bad names, ...):
the compile must end with exit 2, exactly one readable stderr line naming the file, no
traceback and nothing written.  Valid-looking changes may compile; then the folder is a
complete, consistent set.  ``make test`` runs a bounded number of examples;
``make fuzz`` (GLTRACK_FUZZ_EXAMPLES=2000) many more.
"""

from __future__ import annotations

import os
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from support.cli import invoke, run_cli
from support.fuzz import (
    BASES,
    MUTATION_KINDS,
    assert_nothing_written,
    assert_one_error_line,
    check_folder_consistent,
    dump,
    examples,
    invalid_spec,
    valid_ish_spec,
    write_spec,
)
from support.paper import ROOT

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                derandomize=os.environ.get("GLTRACK_FUZZ_RANDOM") is None, database=None)
SEEN: Counter = Counter()


@pytest.mark.slow
@settings(max_examples=examples(300), **SETTINGS)
@given(invalid_spec())
def test_invalid_mutations_are_exit_2_one_line_nothing_written(case):
    base, content, kind = case
    SEEN[kind] += 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = write_spec(tmp, content)
        out = tmp / "out"
        code, stdout, err = invoke("compile", spec, "--out", out, "-q")
        assert code == 2, (kind, base, code, err, content if isinstance(content, str) else content[:300])
        assert_one_error_line(err, spec)
        assert stdout == ""
        assert_nothing_written(out)


@settings(max_examples=examples(8, share=0.05), **SETTINGS)
@given(valid_ish_spec())
def test_valid_looking_mutations_compile_consistently_or_refuse_cleanly(case):
    base, content = case
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = write_spec(tmp, content)
        out = tmp / "out"
        code, _, err = invoke("compile", spec, "--out", out, "-q")
        assert code in (0, 1, 2, 3), (code, err)
        assert "Traceback" not in err and "internal error" not in err, err
        if code in (2, 3):
            assert_one_error_line(err, spec)
            assert_nothing_written(out)
        else:
            check_folder_consistent(out / BASES[base]["name"])


def test_every_mutation_kind_ran():
    # the sample is not vacuous: every kind of mutation was drawn (run after the property above)
    if not SEEN:
        pytest.skip("the invalid-mutation property did not run in this session")
    assert set(SEEN) == set(MUTATION_KINDS), set(MUTATION_KINDS) - set(SEEN)


def test_fifty_megabyte_file_refused_without_reading_it(tmp_path):
    spec = tmp_path / "big.yaml"
    text = dump(BASES["paper-crane"])
    with open(spec, "wb") as fh:
        fh.write(text.encode())
        fh.write(b"# " + b"x" * (50 * 1024 * 1024) + b"\n")
    code, _, err = invoke("compile", spec, "--out", tmp_path / "out", "-q")
    assert code == 2 and "larger than 5 MiB" in err
    assert_one_error_line(err, spec)
    assert_nothing_written(tmp_path / "out")


def test_a_folder_a_fifo_and_a_missing_file_as_spec(tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # reading it would block forever
    for spec in (tmp_path, tmp_path / "missing.yaml", fifo):
        code, _, err = invoke("compile", spec, "--out", tmp_path / "out", "-q")
        assert code == 2, (spec, err)
        assert_one_error_line(err, spec)


# ---- the same at the process level: exit status and stderr of the real program ------------------

PROCESS_CASES = {
    "nan-dt": dump({**BASES["paper-crane"], "reference": {**BASES["paper-crane"]["reference"], "dt": float("nan")}}),
    "bad-bytes": dump(BASES["paper-crane"]).encode() + b"\xff\xfe",
    "deep": "a: " + "[" * 20000 + "]" * 20000 + "\n",
    "bomb": "a: &a [" + ",".join(["x"] * 10) + "]\n" + "".join(
        f"b{i}: &b{i} [" + ",".join([f"*{'a' if i == 0 else f'b{i - 1}'}"] * 10) + "]\n" for i in range(8)),
    "div0": (ROOT / "specs" / "crane1d-damped.yaml").read_text().replace("-g/l", "-g/(l-l)"),
    "tiny-dt": (ROOT / "specs" / "paper-crane.yaml").read_text().replace("dt: 0.01", "dt: 1.0e-9"),
    "escape": (ROOT / "specs" / "paper-crane.yaml").read_text().replace("name: paper-crane", "name: ../evil"),
}


@pytest.mark.parametrize("case", sorted(PROCESS_CASES))
def test_process_level_no_traceback(tmp_path, case):
    spec = write_spec(tmp_path, PROCESS_CASES[case])
    p = run_cli("compile", spec, "--out", tmp_path / "out", "-q", timeout=120)
    err = p.stderr  # decoded with errors="replace"
    assert p.code == 2, (case, err)
    assert_one_error_line(err, spec)
    assert_nothing_written(tmp_path / "out")
    assert not (tmp_path / "evil").exists()
