"""Byte identity: every file that compiling each shipped spec writes has the sha256 recorded
in tests/data/golden.sha256.  This pins the output against unintended change only; what the
numbers *are* is tested against independent truth elsewhere.  After an intended change,
regenerate the file with ``python scripts/update_golden.py`` and say why in the commit."""

from __future__ import annotations

import hashlib

from support.cli import invoke
from support.paper import DATA, SPECS

GOLDEN = DATA / "golden.sha256"


def read_golden() -> dict[str, str]:
    out = {}
    for line in GOLDEN.read_text().splitlines():
        name, digest = line.split(" ")
        out[name] = digest
    return out


def test_every_output_file_of_every_shipped_spec_is_byte_identical(tmp_path):
    golden = read_golden()
    assert {name.split("/")[0] for name in golden} == {p.stem for p in SPECS}, "a spec was added or removed: " \
        "run scripts/update_golden.py"
    r = invoke("compile", *SPECS, "--out", tmp_path, "-q")
    assert r.code == 0, r.stderr
    got = {f"{p.parent.name}/{p.name}": hashlib.sha256(p.read_bytes()).hexdigest()
           for p in sorted(tmp_path.glob("*/*")) if p.is_file()}
    assert sorted(got) == sorted(golden)  # the same files, no more, no fewer
    changed = sorted(name for name in got if got[name] != golden[name])
    assert changed == [], f"output changed: {changed} (intended? run scripts/update_golden.py)"
