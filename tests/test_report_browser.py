"""The HTML report works as a page: opened from its folder in headless Chromium (no server),
every image loads, no console errors, the tables are real tables; a screenshot is kept."""

import shutil

import pytest

pytestmark = pytest.mark.xdist_group("study")  # one worker builds the study fixture


def _browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not (binary and driver):
        pytest.fail("Debian's chromium and chromium-driver are needed for the report test "
                    "(tools/test.sh installs them when run as root: apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1366,768",
                "--allow-file-access-from-files"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver), options=opts)


def test_report_opens_from_its_folder_with_every_image_and_no_console_error(study):
    page = (study.out / "report.html").resolve()
    browser = _browser()
    try:
        browser.get(page.as_uri())
        browser.execute_script("return new Promise(r => { if (document.readyState === 'complete') r(); else window.onload = r; })")
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth, i.naturalHeight]);")
        assert len(images) >= 15  # Figs. 2-14, the error figure and the animations
        broken = [src for src, done, w, h in images if not (done and w > 0 and h > 0)]
        assert not broken, broken
        assert any(src.endswith(".gif") for src, *_ in images)
        tables = browser.execute_script(
            "return Array.from(document.querySelectorAll('table')).map(t => [t.querySelectorAll('th').length, t.rows.length]);")
        assert len(tables) >= 6 and all(th > 0 and rows > 1 for th, rows in tables)
        # the tool-space error figure and the section on the paper's partial claims are there and visible
        for element_id in ("fig-fig08b-tracking-tool-error", "where-the-paper-s-claims-hold-only-in-part"):
            shown = browser.execute_script(
                "const e = document.getElementById(arguments[0]); if (!e) return null; e.scrollIntoView();"
                "const r = e.getBoundingClientRect(); const s = getComputedStyle(e);"
                "return [r.width, r.height, s.visibility, s.display];", element_id)
            assert shown is not None, f"no #{element_id} in the report"
            width, height, visibility, display = shown
            assert width > 100 and height > 10 and visibility == "visible" and display != "none", (element_id, shown)
        tool = browser.execute_script("const i = document.querySelector('#fig-fig08b-tracking-tool-error img');"
                                      "return [i.complete, i.naturalWidth];")
        assert tool[0] and tool[1] > 300
        section = browser.execute_script(
            "const h = document.getElementById('where-the-paper-s-claims-hold-only-in-part'); let n = h.nextElementSibling, t = '';"
            "while (n && n.tagName !== 'H2') { t += n.innerText + ' '; n = n.nextElementSibling; } return t;")
        import re

        for finding in (r"tilts rotor \d to \+1\d\d deg", r"asks 1\d\d\d rad/s", r"jumps at t = 2\.500 s",
                        r"meets the relaxed condition \(33\)"):
            assert re.search(finding, section), finding
        # navigation at a laptop's width (issue 23): a contents list linking every section, no page wider
        # than the window (wide tables scroll in their own box), every figure a link to itself at full size
        nav = browser.execute_script(
            "const links = Array.from(document.querySelectorAll('nav.toc a')).map(a => a.getAttribute('href'));"
            "const heads = Array.from(document.querySelectorAll('h2')).map(h => '#' + h.id);"
            "const figs = Array.from(document.querySelectorAll('figure'));"
            "return [links, heads, document.documentElement.scrollWidth, window.innerWidth,"
            " figs.length, figs.filter(f => f.querySelector('a > img') &&"
            "  f.querySelector('a').getAttribute('href') === f.querySelector('img').getAttribute('src')).length];")
        links, heads, width, window_width, n_figs, linked = nav
        assert links == heads and len(links) >= 8, (links, heads)
        assert width <= window_width, (width, window_width)
        assert n_figs >= 15 and linked == n_figs
        errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        shot = study.out / "report-screenshot.png"
        assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    finally:
        browser.quit()
