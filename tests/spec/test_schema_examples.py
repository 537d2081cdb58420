"""`gltrack schema` validates every shipped spec and every spec example of the README, with
a real JSON Schema validator (issue 12, section 2), and gltrack's own parser agrees."""

from __future__ import annotations

import json
import re
from pathlib import Path

import jsonschema
import pytest
from support.cli import run_cli

from gltrack.spec.build import parse_spec
from gltrack.spec.yamlio import load_yaml

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
SPEC_KEYS = {"name", "version", "model", "reference", "weights", "limits", "solver", "support",
             "error_estimate", "export"}


@pytest.fixture(scope="module")
def validator():
    code, out, err = run_cli("schema")
    assert code == 0, err
    schema = json.loads(out)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _errors(validator, data) -> list[str]:
    return [f"{'.'.join(map(str, e.path)) or '<root>'}: {e.message[:200]}" for e in validator.iter_errors(data)]


@pytest.mark.parametrize("path", SPECS, ids=[p.name for p in SPECS])
def test_shipped_spec_validates(validator, path):
    data, _ = load_yaml(path.read_bytes())
    assert _errors(validator, data) == []


def readme_examples() -> list[tuple[str, dict]]:
    """Every ```yaml block of the README that is (part of) a spec, as a whole spec: the first
    block is one; the others are merged into it key by key (a block listing alternatives of
    one key, like the three `weights:` forms, gives one spec per line)."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", text, re.S)
    base, _ = load_yaml(blocks[0].encode())
    out = [("README block 1", base)]
    for i, block in enumerate(blocks[1:], start=2):
        tops = [ln.split(":")[0] for ln in block.splitlines() if ln and not ln.startswith((" ", "#"))]
        if not set(tops) <= SPEC_KEYS:
            continue  # not a spec (a ROS message, a setpoints.json)
        parts = [ln for ln in block.splitlines() if ln and not ln.startswith("#")] \
            if len(tops) != len(set(tops)) else [block]
        for j, part in enumerate(parts):
            frag, _ = load_yaml(part.encode())
            spec = dict(base)
            spec.update(frag)
            out.append((f"README block {i}" + (f" line {j + 1}" if len(parts) > 1 else ""), spec))
    return out


def test_readme_examples_validate(validator):
    examples = readme_examples()
    assert len(examples) >= 7  # the spec, linear model, limits, three weights forms, export
    assert any(ex.get("weights") == "auto" for _, ex in examples)
    for label, spec in examples:
        assert _errors(validator, spec) == [], label
        parse_spec(json.dumps(spec), label)  # and gltrack itself reads it


def test_schema_rejects_what_the_parser_rejects(validator):
    data, _ = load_yaml((ROOT / "specs" / "paper-crane-limited.yaml").read_bytes())
    for bad in ("manual", {"mode": "auto", "ratio": -1}, {"mu1": 1e-3}):
        data = dict(data, weights=bad)
        assert _errors(validator, data), bad
