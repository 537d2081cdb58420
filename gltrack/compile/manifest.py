"""The manifest of an output folder: what ``report.json`` says about every other file.

For each file of ``OUT/<name>/`` that the compile writes (the exports included) the manifest
gives its size in bytes and sha256, and for the sample streams (``setpoints.csv``,
``setpoints.json``, ``trajectory.csv``, ``cam.csv``, ``joint_trajectory.yaml``,
``multi_dof_trajectory.yaml``, ``program.script``) the sample count and the time of the first
and last sample (s).  ``report.json`` itself is the one file it cannot list (a file cannot
hold its own hash).  ``gltrack check`` (:mod:`gltrack.verify.gate`) compares the folder with
it: a changed, missing or extra file is exit 2 naming the file.
"""

from __future__ import annotations

import hashlib

__all__ = ["manifest", "manifest_entry", "stream_entry", "REPORT_FILE"]

REPORT_FILE = "report.json"


def _bytes(content: str | bytes) -> bytes:
    return content.encode("utf-8") if isinstance(content, str) else content


def manifest(files: dict[str, str | bytes], streams: dict[str, tuple[int, float, float]]) -> dict:
    """``{file: {bytes, sha256[, samples, t_first, t_last]}}`` of ``files`` (name -> content,
    ``report.json`` excluded), sorted by name; ``streams``: file -> (samples, first, last)."""
    return {name: manifest_entry(_bytes(files[name]), streams.get(name))
            for name in sorted(files) if name != REPORT_FILE}


def manifest_entry(data: bytes, stream: tuple[int, float, float] | None = None) -> dict:
    """One file's entry: size and sha256 of ``data``, and the stream's (samples, first, last)."""
    return stream_entry(len(data), hashlib.sha256(data).hexdigest(), stream)


def stream_entry(size: int, sha256: str, stream: tuple[int, float, float] | None = None) -> dict:
    """:func:`manifest_entry` of a file written in pieces (its size and digest known)."""
    entry: dict = {"bytes": size, "sha256": sha256}
    if stream is not None:
        n, first, last = stream
        entry.update(samples=int(n), t_first=float(first), t_last=float(last))
    return entry
