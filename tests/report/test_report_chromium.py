"""The report in a real headless Chromium: screenshot, DOM text, one graph node per variable."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from iswhm_dsl.loader import load

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "specs" / "examples" / "modules_demo.yaml"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install chromium)")


def chromium(*args, timeout=120):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_page_renders_in_chromium(tmp_path):
    from iswhm_dsl.io import atomic_write
    from iswhm_dsl.report import build_report

    page = tmp_path / "report.html"
    atomic_write(page, build_report(str(DEMO), bits=("q31",)).html)
    png = tmp_path / "out.png"
    chromium(f"--screenshot={png}", "--window-size=1200,2000", page.as_uri())
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    dom = chromium("--dump-dom", page.as_uri()).stdout
    text = re.sub(r"<[^>]+>", " ", dom)
    for heading in ("Model graph", "Findings", "Fixed-point bounds", "Diagnosability"):
        assert heading in text
    nodes = re.findall(r'<g[^>]*class="node"[^>]*>\s*<title>([^<]*)</title>', dom)
    assert sorted(nodes) == sorted(load(str(DEMO)).names)
