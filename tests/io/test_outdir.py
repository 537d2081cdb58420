"""load_output reads back what compile wrote (checked against the CSV text itself), refuses an
edited folder, and update_output adds files while keeping the others byte for byte."""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
from support.verify import compile_to

from gltrack.constants import STAGE_PREFIX
from gltrack.errors import SpecError
from gltrack.io.outdir import load_output, update_output


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return compile_to(tmp_path_factory.mktemp("outdir"))


def table(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_load_output_is_the_written_folder(folder):
    out = load_output(folder)
    header, sp = table(folder / "setpoints.csv")
    th, tr = table(folder / "trajectory.csv")
    assert out.folder == folder and out.name == "short" and out.dt == 0.02
    assert out.axes == ("xT", "yT") and out.report["n"] == len(sp) == len(out.t)
    assert np.array_equal(out.t, np.arange(len(sp)) * 0.02)
    for j, ax in enumerate(out.axes):
        assert np.array_equal(out.pos[:, j], sp[:, header.index(ax)])
        assert np.array_equal(out.vel[:, j], sp[:, header.index(f"{ax}_vel")])
        assert np.array_equal(out.acc[:, j], sp[:, header.index(f"{ax}_acc")])
    assert np.array_equal(out.ref, tr[:, [th.index("ref_xL"), th.index("ref_yL")]])
    assert np.array_equal(out.states, tr[:, [th.index(s) for s in ("xL", "vxL", "yL", "vyL")]])
    # rebuilt from the copied spec.yaml: the same model the folder was compiled for
    assert out.model.kind == "crane2d" and out.model.params["length"] == 1.0
    assert np.array_equal(out.predicted_outputs, out.states[:, [0, 2]])


def test_an_edited_spec_is_refused(folder, tmp_path):
    edited = tmp_path / "short"
    edited.mkdir()
    for p in folder.iterdir():
        (edited / p.name).write_bytes(p.read_bytes())
    (edited / "spec.yaml").write_bytes((folder / "spec.yaml").read_bytes() + b"# edited\n")
    with pytest.raises(SpecError, match="does not match report.json") as ei:
        load_output(edited)
    assert ei.value.file == str(edited / "spec.yaml")
    (edited / "trajectory.csv").unlink()
    with pytest.raises(SpecError, match="trajectory.csv: missing"):
        load_output(edited)


def test_update_output_keeps_the_other_files(folder, tmp_path):
    copy = tmp_path / "o" / "short"
    copy.mkdir(parents=True)
    for p in folder.iterdir():
        (copy / p.name).write_bytes(p.read_bytes())
    (copy / "old-extra.txt").write_text("stale")
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    seen = {}

    def derive(files):
        seen.update(files)
        return {"index.txt": ",".join(sorted(files))}

    result = update_output(copy, {"verify.json": "{}\n"}, drop=lambda name: name.startswith("old-"), derive=derive)
    assert result == copy
    after = {p.name: p.read_bytes() for p in copy.iterdir()}
    kept = {k: v for k, v in before.items() if not k.startswith("old-")}
    assert {k: after[k] for k in kept} == kept  # every other file, byte for byte
    assert after["verify.json"] == b"{}\n" and "old-extra.txt" not in after
    assert set(after) == set(kept) | {"verify.json", "index.txt"}
    assert after["index.txt"].decode() == ",".join(sorted(set(kept) | {"verify.json"}))
    assert set(seen) == set(kept) | {"verify.json"}
    assert not [e for e in os.listdir(copy.parent) if e.startswith(STAGE_PREFIX)]
    assert load_output(copy).report == load_output(folder).report  # still a valid output folder
