"""report.html: one self-contained page (images inline, nothing to fetch)."""

from __future__ import annotations

import json
import re

import pytest


@pytest.mark.slow
def test_report_html_is_self_contained(verified):
    folder, _ = verified
    html = (folder / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    imgs = re.findall(r'<img[^>]*src="([^"]+)"', html)
    doc = json.loads((folder / "verify.json").read_text())
    assert len(imgs) == len(doc["plots"]) >= 4
    assert all(src.startswith("data:image/png;base64,") for src in imgs)
    # nothing to fetch: no external URLs in src/href, no scripts, no stylesheets by link
    assert not re.search(r'(src|href)\s*=\s*"(https?:|//)', html)
    assert "<script" not in html and "<link" not in html
    # the limit table and the metrics are there
    assert "acceleration" in html and "max dev ref" in html and "ZV" in html
