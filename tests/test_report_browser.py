"""The report as a reader sees it: headless Chromium opens report.html, every figure has loaded
and nothing overflows the page; a screenshot is taken.  Skipped, saying why, where no Chromium
is installed (`.ci/run` installs Debian's chromium)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"]
CHECK = """<script>
window.addEventListener("load", () => {
  const w = document.documentElement.clientWidth;
  const imgs = [...document.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt);
  const wide = [...document.querySelectorAll("body *")]
    .filter(e => e.getBoundingClientRect().right > w + 1)
    .map(e => e.tagName + ":" + (e.alt || e.textContent.slice(0, 40)));
  document.title = "CHECK" + JSON.stringify({images: imgs.length, broken, wide,
    pageWidth: document.documentElement.scrollWidth, viewport: w});
});
</script></body>"""


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no Chromium on this machine (Debian: apt-get install chromium); the report was not opened")


def test_report_opens_with_every_figure_and_no_overflow(quick_report, tmp_path):
    browser = _chromium()
    page = tmp_path / "report.html"
    page.write_text((quick_report / "report.html").read_text().replace("</body>", CHECK))
    common = [browser, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,900",
              "--virtual-time-budget=15000"]
    dom = subprocess.run([*common, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    assert "<title>CHECK" in dom.stdout, dom.stderr[-2000:]
    result = json.loads(dom.stdout.split("<title>CHECK", 1)[1].split("</title>", 1)[0].replace("&quot;", '"'))
    figures = (quick_report / "report.html").read_text().count("data:image/png;base64,")
    assert result["images"] == figures > 0
    assert result["broken"] == []
    assert result["wide"] == [] and result["pageWidth"] <= result["viewport"], result
    shot = tmp_path / "report.png"
    subprocess.run([*common, f"--screenshot={shot}", (quick_report / "report.html").as_uri()],
                   capture_output=True, text=True, timeout=120)
    assert shot.is_file() and shot.stat().st_size > 20_000
    Path(quick_report / "screenshot.png").write_bytes(shot.read_bytes())  # for a person to look at
