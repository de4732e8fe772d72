"""A page as a person's browser shows it: Debian's headless Chromium, driven by Playwright for Python.

:func:`check_page` opens a local HTML file and reports what a reader would
meet: console errors, images that did not load, videos that cannot play.
The browser is the system's (``CHROMIUM``, Debian's ``chromium`` package:
``make test`` installs it, ``make browser`` alone), never one Playwright
downloads. Playwright is in the ``test`` extra.

``python -m discretizer.app.browser PAGE.html [SHOT.png]`` prints the report
(and saves a screenshot of the whole page).
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ("--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--autoplay-policy=no-user-gesture-required")
INSTALL_HINT = ("Debian's chromium is needed: run `make browser` (apt-get install -y chromium, with sudo when not "
                "root) and `pip install -e '.[test]'` for Playwright")


def browser_missing() -> str | None:
    """Why the page cannot be checked here (no Chromium, no Playwright), or None."""
    if not Path(CHROMIUM).is_file() and shutil.which("chromium") is None:
        return f"no Chromium at {CHROMIUM}. {INSTALL_HINT}"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return f"Playwright for Python is not installed. {INSTALL_HINT}"
    return None


def check_page(page_path, screenshot=None, play_s: float = 0.5, width: int = 1300, timeout_s: float = 30.0) -> dict:
    """Open ``page_path`` (file://) in headless Chromium: its console errors, each image's natural width, each
    video's ready state before and current time before and after ``play_s`` seconds of play()."""
    from playwright.sync_api import sync_playwright

    missing = browser_missing()
    if missing:
        raise RuntimeError(missing)
    exe = CHROMIUM if Path(CHROMIUM).is_file() else shutil.which("chromium")
    url = Path(page_path).resolve().as_uri()
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=list(CHROMIUM_ARGS), headless=True)
        try:
            page = browser.new_page(viewport={"width": width, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("requestfailed", lambda r: errors.append(f"failed to load {r.url}"))
            page.goto(url, wait_until="load", timeout=timeout_s * 1000)
            images = page.eval_on_selector_all("img", "els => els.map(e => ({src: e.getAttribute('src'), "
                                                       "complete: e.complete, width: e.naturalWidth}))")
            videos = page.eval_on_selector_all("video", "els => els.map(v => v.getAttribute('src'))")
            if videos:
                try:
                    page.wait_for_function("() => [...document.querySelectorAll('video')].every("
                                           "v => v.readyState >= 2 || v.error)", timeout=timeout_s * 1000)
                except Exception as err:  # Playwright's TimeoutError: reported below as not ready
                    errors.append(f"videos not ready after {timeout_s:g} s ({type(err).__name__})")
            # From the start, so a looping video's wrap cannot hide whether it advances.
            before = page.evaluate("""async () => Promise.all([...document.querySelectorAll('video')].map(v => {
                v.pause();
                return new Promise(done => {
                    const report = () => done({ready: v.readyState, t: v.currentTime, error: v.error && v.error.code});
                    if (v.currentTime === 0) { report(); return; }
                    v.addEventListener('seeked', report, {once: true});
                    v.currentTime = 0;
                });
            }))""")
            page.eval_on_selector_all("video", "els => Promise.all(els.map(v => v.play().catch(e => null)))")
            time.sleep(play_s)
            after = page.eval_on_selector_all("video", "els => els.map(v => ({ready: v.readyState, "
                                                       "t: v.currentTime, paused: v.paused}))")
            if screenshot is not None:
                page.eval_on_selector_all("video", "els => els.forEach(v => v.pause())")
                page.screenshot(path=str(screenshot), full_page=True)
        finally:
            browser.close()
    return {"url": url, "console_errors": errors, "images": images,
            "videos": [{"src": s, "ready_before": b["ready"], "t_before": b["t"], "error": b["error"],
                        "ready_after": a["ready"], "t_after": a["t"], "paused": a["paused"]}
                       for s, b, a in zip(videos, before, after)]}


def problems(report: dict) -> list[str]:
    """What a reader would meet that is wrong: console errors, images not loaded, videos that do not play."""
    out = [f"console: {e}" for e in report["console_errors"]]
    out += [f"image {i['src']} did not load" for i in report["images"] if not (i["complete"] and i["width"] > 0)]
    for v in report["videos"]:
        if v["ready_before"] < 2 or v["error"]:
            out.append(f"video {v['src']} not ready (readyState {v['ready_before']}, error {v['error']})")
        elif not v["t_after"] > v["t_before"]:
            out.append(f"video {v['src']} does not advance after play() ({v['t_before']} -> {v['t_after']})")
    return out


def main(argv: list[str]) -> int:
    if not 1 <= len(argv) <= 2:
        print("usage: python -m discretizer.app.browser PAGE.html [SHOT.png]", file=sys.stderr)
        return 2
    report = check_page(argv[0], argv[1] if len(argv) > 1 else None)
    print(json.dumps(report, indent=2))
    bad = problems(report)
    for p in bad:
        print(f"problem: {p}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
