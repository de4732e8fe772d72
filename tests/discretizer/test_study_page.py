"""The study's report page in a real browser: Debian's headless Chromium, driven by Playwright.

``make test`` installs Chromium (the Makefile's ``browser`` target); without
it this test fails and says how to get it. A broken page is checked too, so
the check itself is known to catch what it looks for.
"""

from __future__ import annotations

import shutil

import pytest

from discretizer.app.browser import browser_missing, check_page, problems
from discretizer.app.cli import main


@pytest.fixture(scope="module")
def browser():
    missing = browser_missing()
    if missing:
        pytest.fail(missing)


@pytest.mark.slow
def test_the_report_page_loads_its_plots_and_plays_every_video(browser, tmp_path):
    out = tmp_path / "study"
    assert main(["study", "--rooms", "empty_room,furnished", "--controllers", "fixed,wall", "--seeds", "2",
                 "--seconds", "24", "--bootstrap", "200", "--quiet", "--workers", "1", "--out", str(out)]) == 0
    # Relative links: the folder works anywhere, as a zip would unpack it.
    moved = tmp_path / "moved"
    shutil.move(out, moved)
    report = check_page(moved / "report.html", screenshot=tmp_path / "page.png")
    assert problems(report) == []
    assert report["console_errors"] == []
    assert [i["src"] for i in report["images"]] == ["coverage_empty_room.png", "coverage_furnished.png"]
    assert all(i["width"] > 0 for i in report["images"])
    assert sorted(v["src"] for v in report["videos"]) == sorted(
        f"videos/{room}/{c}.mp4" for room in ("empty_room", "furnished") for c in ("fixed", "wall"))
    for v in report["videos"]:
        assert v["ready_before"] >= 2 and v["t_after"] > v["t_before"]
    assert (tmp_path / "page.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_the_check_catches_a_broken_page(browser, tmp_path):
    page = tmp_path / "broken.html"
    page.write_text("<!DOCTYPE html><html><body><img src='missing.png'>"
                    "<video src='missing.mp4' muted></video><script>console.error('boom')</script></body></html>")
    found = problems(check_page(page, timeout_s=5))
    assert any("boom" in p for p in found)
    assert any("missing.png" in p and "did not load" in p for p in found)
    assert any("missing.mp4" in p and "not ready" in p for p in found)
