"""Safe YAML reading with YAML 1.2 numbers and the line of every key.

``yaml.safe_load`` semantics (no object construction), with three changes:

* scalars are resolved as the YAML 1.2 core schema does: ``1e6``, ``1.0e-3``, ``.5`` are
  floats, ``true/false`` (any case) are the only booleans, ``yes/no/on/off`` are strings;
* every mapping key path gets the line it stands on (for error messages);
* bounded: file size, nesting depth and the number of nodes reached through aliases
  (the "billion laughs" bomb) are limited.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from ..errors import YamlError

__all__ = ["YamlError", "load_yaml", "MAX_BYTES", "MAX_NODES", "MAX_DEPTH"]

MAX_BYTES = 5 * 1024 * 1024
MAX_NODES = 200_000
MAX_DEPTH = 64

_INT = re.compile(r"^[-+]?[0-9]+$")
_INT_BASE = re.compile(r"^0o[0-7]+$|^0x[0-9a-fA-F]+$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
_SPECIAL = {".inf": float("inf"), "+.inf": float("inf"), "-.inf": float("-inf"), ".nan": float("nan")}


_COLLECTION_TAGS = {yaml.SequenceNode: ("tag:yaml.org,2002:seq",), yaml.MappingNode: ("tag:yaml.org,2002:map",)}


def _scalar(node: yaml.ScalarNode) -> Any:
    value = node.value
    if node.style in ("'", '"', "|", ">"):
        return value
    if not node.tag.startswith("tag:yaml.org,2002:"):
        raise YamlError(f"unsupported YAML tag {node.tag!r}", node.start_mark.line + 1)
    low = value.lower()
    if value in ("", "~") or low == "null":
        return None
    if low in ("true", "false"):
        return low == "true"
    if _INT.match(value):
        return int(value)
    if _INT_BASE.match(value):
        return int(value, 0)
    if _FLOAT.match(value):
        return float(value)
    if low in _SPECIAL:
        return _SPECIAL[low]
    return value


#: libyaml's composer where PyYAML has it (the same nodes and marks, ~10x faster on the long
#: waypoint lists of long programs); the pure-Python one for text it would reject anyway and
#: whenever libyaml finds an error, so every message is PyYAML's
_FAST_LOADER = getattr(yaml, "CSafeLoader", None)


def _compose(text: str) -> list:
    if _FAST_LOADER is not None and not yaml.reader.Reader.NON_PRINTABLE.search(text):
        try:
            return list(yaml.compose_all(text, Loader=_FAST_LOADER))
        except (yaml.YAMLError, RecursionError):
            pass
    return list(yaml.compose_all(text, Loader=yaml.SafeLoader))


def load_yaml(text: str | bytes) -> tuple[Any, dict[tuple, int]]:
    """Parse one YAML document; return ``(data, lines)`` where ``lines`` maps key paths
    (tuples of keys and list indices) to 1-based line numbers."""
    if isinstance(text, bytes):
        if len(text) > MAX_BYTES:
            raise YamlError(f"file is larger than {MAX_BYTES // (1024 * 1024)} MiB")
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise YamlError(f"file is not valid UTF-8 (byte {exc.start})") from None
    if len(text) > MAX_BYTES:
        raise YamlError(f"file is larger than {MAX_BYTES // (1024 * 1024)} MiB")
    try:
        nodes = _compose(text)
    except yaml.MarkedYAMLError as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark else None
        raise YamlError(f"invalid YAML: {exc.problem or exc.context}", line) from None
    except yaml.reader.ReaderError as exc:  # its str() is several lines
        ch = f"#x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character)
        raise YamlError(f"invalid YAML: {exc.reason} (character {ch} at position {exc.position})") from None
    except yaml.YAMLError as exc:
        raise YamlError("invalid YAML: " + " ".join(str(exc).split())) from None
    except RecursionError:
        raise YamlError("YAML nested too deeply") from None
    if len(nodes) != 1:
        raise YamlError("expected exactly one YAML document" if nodes else "the file is empty")
    lines: dict[tuple, int] = {}
    count = [0]
    data = _build(nodes[0], (), lines, count, 0)
    return data, lines


def _build(node: yaml.Node, path: tuple, lines: dict, count: list, depth: int) -> Any:
    count[0] += 1
    if count[0] > MAX_NODES:
        raise YamlError(f"document has more than {MAX_NODES} values (alias expansion?)")
    if depth > MAX_DEPTH:
        raise YamlError(f"YAML nested deeper than {MAX_DEPTH} levels", node.start_mark.line + 1)
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.ScalarNode):
        return _scalar(node)
    if node.tag not in _COLLECTION_TAGS.get(type(node), (node.tag,)):
        # e.g. `reference: !!python/object:os.system`: never constructed, but never silently ignored
        raise YamlError(f"unsupported YAML tag {node.tag!r}", node.start_mark.line + 1)
    if isinstance(node, yaml.SequenceNode):
        return [_build(item, path + (i,), lines, count, depth + 1) for i, item in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for knode, vnode in node.value:
            if knode.tag == "tag:yaml.org,2002:merge":
                raise YamlError("YAML merge keys (<<) are not supported", knode.start_mark.line + 1)
            key = _build(knode, path, {}, count, depth + 1)
            if not isinstance(key, (str, int, float, bool)) or key is None:
                raise YamlError("mapping keys must be plain scalars", knode.start_mark.line + 1)
            if key in out:
                raise YamlError(f"duplicate key {key!r}", knode.start_mark.line + 1)
            lines[path + (key,)] = knode.start_mark.line + 1
            out[key] = _build(vnode, path + (key,), lines, count, depth + 1)
        return out
    raise YamlError("unsupported YAML node")
