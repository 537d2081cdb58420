"""libyaml's composer (where PyYAML has it) against the pure-Python one: the same values, key
lines and error messages on valid, tricky and invalid documents."""

import pytest
import yaml

from gltrack.errors import YamlError
from gltrack.spec import yamlio

DOCS = [
    "a: 1\nb: [1, 2.5, .5, 1e6, -3]\nc: {d: yes, e: True, f: null, g: ~}\n",
    "x: &a [1, 2]\ny: *a\nz:\n  <<: {p: 1}\n  q: 2\n",
    "s: 'quoted: 1'\nt: \"1.5\"\nu: |\n  block\n  text\nv: >\n  folded\n",
    "w: .inf\nx: -.inf\ny: .nan\nz: 0x1F\no: 0o17\n",
    "- 1\n- - 2\n  - [3, {a: b}]\n",
    "a: !!python/object:os.system x\n",
    "a: !custom 1\n",
    "a: [1, 2\n",
    "a: b: c\n",
    "a:\n\t- 1\n",
    "a: 1\n---\nb: 2\n",
    "",
    "a: \x07bell\n",
    "key: value\nkey2: [" + ", ".join(str(i * 0.1) for i in range(2000)) + "]\n",
    "a: " + "[" * 70 + "]" * 70 + "\n",
]


def _load(text, fast):
    old = yamlio._FAST_LOADER
    yamlio._FAST_LOADER = getattr(yaml, "CSafeLoader", None) if fast else None
    try:
        return yamlio.load_yaml(text)
    except YamlError as exc:
        return ("error", str(exc))
    finally:
        yamlio._FAST_LOADER = old


@pytest.mark.skipif(not getattr(yaml, "__with_libyaml__", False), reason="PyYAML without libyaml")
@pytest.mark.parametrize("text", DOCS)
def test_fast_composer_gives_the_same_result(text):
    assert _load(text, True) == _load(text, False)
