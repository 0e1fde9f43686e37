"""The pages as a person sees them: the whole-thesis page, the chapter pages and a study's report rendered
in headless Chromium.

At a 1,280 px wide viewport every image decodes, every inline SVG has a size, nothing scrolls sideways,
the console shows no error and no resource fails to load; a full-page screenshot is saved beside each
page (``index.png``, ``chapter3.png``, ``chapter4.png``, ``report.png``) for a person to look at.

Chromium is driven through Selenium and the ChromeDriver of Debian's ``chromium-driver`` package, which
is built from the same source as the browser, so the two always match and nothing is downloaded.
"""

import base64
import json
import shutil
import struct
from pathlib import Path

import pytest
from records import write_study

from reports.chapter import CHAPTER_3, CHAPTER_4, build_chapter
from reports.thesis import build_thesis
from study.protocol.files import load
from study.running import simulate

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                reason="needs Chromium (apt-get install chromium chromium-driver)")

PROTOCOLS = Path(__file__).parents[1] / "protocols"
STUDY = "ch3-fig3-4a-mountaincar-keyboard"
WIDTH, HEIGHT = 1280, 900

#: What a page shows, measured once it has loaded and every image has been decoded (or failed to).
MEASURE = """
const done = arguments[arguments.length - 1];
document.querySelectorAll("details").forEach(d => { d.open = true; });  // what a reader can unfold, unfolded
const images = [...document.images];
Promise.all(images.map(i => i.decode().catch(() => null))).then(() => {
  const root = document.documentElement, visible = root.clientWidth;
  const name = e => e.tagName.toLowerCase() + (e.id ? "#" + e.id : "") +
    (e.className && typeof e.className === "string" ? "." + e.className.trim().split(/\\s+/).join(".") : "");
  const wide = e => e.getBoundingClientRect().right > visible + 0.5;
  // The outermost elements that reach past the right edge: their parent does not.
  const overflowing = [...document.body.querySelectorAll("*")]
    .filter(e => wide(e) && !(e.parentElement !== document.body && wide(e.parentElement)))
    .map(e => `${name(e)} (${Math.round(e.getBoundingClientRect().width)} px wide, right edge at ` +
              `${Math.round(e.getBoundingClientRect().right)} px): ${(e.textContent || "").trim().slice(0, 80)}`);
  done({
    innerWidth: window.innerWidth, clientWidth: visible, scrollWidth: root.scrollWidth, scrollHeight: root.scrollHeight,
    images: images.map(i => ({src: i.getAttribute("src").slice(0, 80), alt: i.alt,
                              complete: i.complete, naturalWidth: i.naturalWidth})),
    svgs: [...document.querySelectorAll("svg")].filter(s => !s.parentElement.closest("svg")).map(s => {
      const r = s.getBoundingClientRect();
      return {name: name(s), width: r.width, height: r.height};
    }),
    overflowing: overflowing,
  });
});
"""


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (pip install '.[test]')")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    # Root in a container: no sandbox; /dev/shm may be small there.
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                 f"--window-size={WIDTH},{HEIGHT}"):
        options.add_argument(flag)
    # The console (errors, uncaught exceptions, failed loads) and DevTools' network events.
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        driver.set_page_load_timeout(120)
        driver.set_script_timeout(120)
        # Exactly 1,280 CSS pixels wide, whatever the headless window adds or takes away.
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
        yield driver
    finally:
        driver.quit()


def problems(driver, page: Path) -> list[str]:
    """Everything wrong with ``page`` as Chromium shows it; saves its full-page screenshot beside it."""
    for log in ("browser", "performance"):  # forget the previous page's
        driver.get_log(log)
    driver.get(page.as_uri())
    seen = driver.execute_async_script(MEASURE)
    found = []
    if seen["innerWidth"] != WIDTH:
        found.append(f"the viewport is {seen['innerWidth']} px wide, not {WIDTH}")
    if not seen["images"] and not seen["svgs"]:
        found.append("no figure on the page")
    found += [f"image {i['alt']!r} ({i['src']}) did not decode" for i in seen["images"]
              if not (i["complete"] and i["naturalWidth"] > 0)]
    found += [f"inline {s['name']} is {s['width']:g} × {s['height']:g} px" for s in seen["svgs"]
              if not (s["width"] > 0 and s["height"] > 0)]
    if seen["scrollWidth"] > seen["clientWidth"]:
        found.append(f"the page is {seen['scrollWidth']} px wide, the window shows {seen['clientWidth']} px: "
                     + "; ".join(seen["overflowing"]))
    found += [f"console: {e['message']}" for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    events = (json.loads(e["message"])["message"] for e in driver.get_log("performance"))
    found += [f"failed load: {e['params'].get('errorText')}" for e in events
              if e["method"] == "Network.loadingFailed"]
    shot = page.with_suffix(".png")
    screenshot(driver, shot)
    # The whole page, not one screen of it: as wide as the window less its scroll bar, as tall as the page
    # (to a pixel: the page's size may be fractional).
    width, height = png_size(shot)
    if abs(width - seen["scrollWidth"]) > 1 or abs(height - seen["scrollHeight"]) > 1:
        found.append(f"the screenshot is {width} × {height} px, "
                     f"the page {seen['scrollWidth']} × {seen['scrollHeight']} px")
    return found


def screenshot(driver, path: Path) -> None:
    """The whole page, not only the viewport, as a PNG at ``path``."""
    size = driver.execute_cdp_cmd("Page.getLayoutMetrics", {})["cssContentSize"]
    clip = {"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1}
    shot = driver.execute_cdp_cmd("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True,
                                                             "clip": clip})
    path.write_bytes(base64.b64decode(shot["data"]))


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """The chapter page and the study report it links to, from one quick study with one participant, in a
    folder with a long name that has no place to break a line: the pages print the study file's path."""
    out = tmp_path_factory.mktemp("browser") / ("thesis_replication_studies_" * 6)
    out.mkdir()
    path = simulate(load(PROTOCOLS / f"{STUDY}.toml"), out, participants=1, progress=False, scale="quick")
    chapter = build_chapter(CHAPTER_3, [path], out / "report")
    # Chapter 4's widest parts, its parameter table and Table 4.2, with a figure carrying P_pt, from made-up records
    made_up = [write_study("ch4-fig4-4-hybrids-eta0", out, lambda job, e: e + job.run),
               write_study("ch4-table4-2-cartpole", out, lambda job, e: 100 * job.condition_index + e, scale="full")]
    chapter_4 = build_chapter(CHAPTER_4, made_up, out / "report")
    thesis = build_thesis([chapter, chapter_4], out / "report")
    return {"thesis": thesis, "chapter": chapter.page, "chapter4": chapter_4.page,
            "report": chapter.page.parent / STUDY / "report.html"}


@pytest.mark.parametrize("name", ["thesis", "chapter", "chapter4", "report"])
def test_the_page_renders_whole_at_1280_px(browser, pages, name):
    page = pages[name]
    assert problems(browser, page) == []
    assert page.with_suffix(".png").stat().st_size > 10_000  # a picture of the page, not an empty one


def test_the_checks_see_what_is_wrong(browser, tmp_path):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "fine.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40pt" height="30pt">'
                                                   '<rect width="10" height="10"/></svg>')
    page = tmp_path / "bad.html"
    page.write_text('<!doctype html><html><body><img alt="fine" src="figures/fine.svg">'
                    '<img alt="lost" src="figures/lost.svg"><svg width="20" height="10"></svg>'
                    '<svg width="0" height="0"></svg><div class="wide" style="width: 1500px">a wide thing</div>'
                    '<script>console.error("something broke")</script></body></html>')
    found = problems(browser, page)
    assert not any("fine" in p for p in found)  # an SVG file beside the page loads over file://
    assert sum("inline svg" in p for p in found) == 1
    assert any("'lost' (figures/lost.svg) did not decode" in p for p in found)
    assert any("inline svg is 0 × 0 px" in p for p in found)
    assert any("div.wide (1500 px wide" in p and "a wide thing" in p for p in found)
    assert any("console:" in p and "something broke" in p for p in found)
    assert any("console:" in p and "lost.svg" in p for p in found)
    assert any("failed load: net::ERR_FILE_NOT_FOUND" in p for p in found)
    assert png_size(page.with_suffix(".png"))[0] >= 1500
