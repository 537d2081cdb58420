"""Resource guards: a grid over the memory budget is refused before allocation, with the figure."""

import tracemalloc

import pytest
from support.paper import PAPER

from gltrack.constants import DEFAULT_MEMORY_BUDGET
from gltrack.errors import OptionError, SpecError
from gltrack.spec.build import load_spec, parse_memory_budget, resolve_memory_budget


def tiny_dt_spec(tmp_path, dt="1.0e-9"):
    p = tmp_path / "tiny.yaml"
    p.write_text(PAPER.read_text().replace("dt: 0.01", f"dt: {dt}"))
    return p


@pytest.mark.parametrize("text,nbytes", [("2GiB", 2 * 1024**3), ("512MiB", 512 * 1024**2), ("1.5GB", 1.5e9),
                                          ("1e9", 10**9), ("64k", 64000), ("10 MiB", 10 * 1024**2),
                                          (4096, 4096)])
def test_parse_memory_budget(text, nbytes):
    assert parse_memory_budget(text) == int(nbytes)


@pytest.mark.parametrize("bad", ["", "abc", "0", "-5", "2XB", "nan", "inf GiB"])
def test_parse_memory_budget_refuses(bad):
    with pytest.raises(OptionError, match="memory budget"):
        parse_memory_budget(bad)


def test_budget_default_env_and_option(monkeypatch):
    monkeypatch.delenv("GLTRACK_MEMORY_BUDGET", raising=False)
    assert resolve_memory_budget() == DEFAULT_MEMORY_BUDGET == 8 * 1024**3
    monkeypatch.setenv("GLTRACK_MEMORY_BUDGET", "2GiB")
    assert resolve_memory_budget() == 2 * 1024**3
    assert resolve_memory_budget("1GiB") == 1024**3  # the option wins


def test_tiny_dt_refused_before_allocation_with_the_figure(tmp_path):
    spec = tiny_dt_spec(tmp_path)
    tracemalloc.start()
    try:
        with pytest.raises(SpecError) as ei:
            load_spec(spec)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = str(ei.value)
    assert "reference.dt: the grid would have 7,012,45" in msg, msg
    assert "TiB, over the 8 GiB memory budget" in msg, msg
    assert peak < 50 * 1024**2  # nothing of the grid's size was allocated


