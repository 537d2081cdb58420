"""Spec names cannot escape the output folder; links in out/ are not followed."""

import os

import pytest
from support.cli import invoke
from support.fuzz import assert_one_error_line, check_folder_consistent
from support.paper import ROOT

PAPER = (ROOT / "specs" / "paper-crane.yaml").read_text()


@pytest.mark.parametrize("name", ["../evil", "/tmp/evil", "a/b", "..", ".", ".hidden", "a\\\\b", "é", "$(id)",
                                  "x y", "~root", "a/../b", "'\\0'"])
def test_names_cannot_escape(tmp_path, name):
    spec = tmp_path / "s.yaml"
    spec.write_text(PAPER.replace("name: paper-crane", f'name: "{name}"'))
    out = tmp_path / "sub" / "out"
    code, _, err = invoke("compile", spec, "--out", out, "-q")
    assert code == 2, err
    assert_one_error_line(err, spec)
    assert "name" in err
    assert not out.exists() and sorted(os.listdir(tmp_path)) == ["s.yaml"]


@pytest.mark.parametrize("stem", ["..", ".hidden", "a b"])
def test_file_stems_that_are_no_names_need_a_name_key(tmp_path, stem):
    spec = tmp_path / f"{stem}.yaml"
    spec.write_text(PAPER.replace("name: paper-crane\n", ""))
    code, _, err = invoke("compile", spec, "--out", tmp_path / "out", "-q")
    assert code == 2 and "give a 'name' key" in err, err


def test_link_where_the_folder_goes_is_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "setpoints.csv").write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "paper-crane").symlink_to(victim)
    spec = tmp_path / "paper-crane.yaml"
    spec.write_text(PAPER)
    assert invoke("compile", spec, "--out", out, "-q")[0] == 0
    assert (victim / "setpoints.csv").read_text() == "precious\n" and sorted(os.listdir(victim)) == ["setpoints.csv"]
    assert not (out / "paper-crane").is_symlink()
    check_folder_consistent(out / "paper-crane")


def test_link_to_a_file_is_replaced_and_the_file_kept(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "paper-crane").symlink_to(victim)
    spec = tmp_path / "paper-crane.yaml"
    spec.write_text(PAPER)
    assert invoke("compile", spec, "--out", out, "-q")[0] == 0
    assert victim.read_text() == "precious\n"
    check_folder_consistent(out / "paper-crane")


def test_staging_looking_links_are_not_followed_by_the_cleanup(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "keep").write_text("x")
    out = tmp_path / "out"
    out.mkdir()
    (out / ".gltrack-paper-crane-new-abc-1").symlink_to(victim)  # a dead pid's staging name, but a link
    (out / ".gltrack-paper-crane-old-1").symlink_to(victim)
    spec = tmp_path / "paper-crane.yaml"
    spec.write_text(PAPER)
    assert invoke("compile", spec, "--out", out, "-q")[0] == 0
    assert (victim / "keep").read_text() == "x"


def test_dangling_link_as_output_folder_is_exit_2(tmp_path):
    out = tmp_path / "out"
    out.symlink_to(tmp_path / "nowhere")
    code, _, err = invoke("compile", ROOT / "specs" / "paper-crane.yaml", "--out", out, "-q")
    assert code == 2 and "dangling link" in err and not (tmp_path / "nowhere").exists(), err
