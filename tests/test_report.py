"""The HTML report of a validation run, checked in a real browser (headless Chromium).

Two real runs of the harness are rendered: the default one (the paper's arm, with the worked
example) and a deliberately disagreeing pair (two ZRP descriptions of the paper's arm, one link
mass 1% apart). Chromium loads each page from disk; the tests read the DOM it built
(``--dump-dom``) and the pixels it painted (``--screenshot``). Without Chromium the tests fail
(they do not skip): ``.ci/run`` installs it (``apt-get install -y chromium``).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import browser
import numpy as np
import pytest
from zrp.validation.compare import QUANTITIES, ValidationRun
from zrp.validation.report import (
    fmt_error,
    fmt_exact,
    fmt_tolerance,
    model_pages,
    slug,
    write_report,
)

# States of the default `zrp validate` run (its report is the one that must stay small).
DEFAULT_STATES = 10_000
# States of the disagreeing run: a 1% mass change shows on every state.
DISAGREEING_STATES = 100
# The budget for the default run's page.
MAX_PAGE_BYTES = 2_000_000
# A painted area counts as non-blank when the standard deviation of its pixel values (0..1)
# exceeds this: a blank white page gives 0, a page of black text on white about 0.1-0.3, and a
# figure's axes, lines and labels 0.1-0.2.
MIN_PIXEL_STD = 0.03
# A banner colour counts as present when at least this fraction of the verdict area has it
# (the banner is about 6% of the first 500 px of the page).
MIN_BANNER_FRACTION = 0.01
# Pixel colours within this distance (0..1 per channel, Euclidean) count as the same colour:
# antialiasing at the edges does not touch the inside of a filled box.
COLOUR_TOL = 0.02
# The mass of link 3 (row 1: the upper arm, moved by joint 2) is changed by this factor.
MASS_FACTOR = 1.01

# The verdict banners' background colours (zrp.validation.report CSS: --ok-bg, --bad-bg).
OK_BG = np.array([0xDC, 0xF5, 0xE3]) / 255
BAD_BG = np.array([0xFF, 0xE3, 0xE3]) / 255
# Every figure draws at least this many SVG paths (axes, ticks, glyphs, lines).
MIN_PATHS = 30
# Fraction of a figure's area painted in saturated colour (its data lines) at least: a thin
# line across a 1000 x 320 px cell covers about 0.3% of it.
MIN_COLOURED_FRACTION = 1e-3


# -- fixtures: real runs of the harness -----------------------------------------------------------


@pytest.fixture(scope="module")
def default_run() -> ValidationRun:
    """The default `zrp validate`: the paper's arm, 10,000 states, seed 0, tolerance 1e-9."""
    from zrp.validation.run import validate

    return validate([], states=DEFAULT_STATES, progress=False)


@pytest.fixture(scope="module")
def disagreeing_run(tmp_path_factory) -> ValidationRun:
    """Two descriptions of the paper's arm whose link 3 masses differ by 1%."""
    from zrp.validation.run import validate

    import zrp

    arm = zrp.examples.puma_type()
    heavier = arm.mass.copy()
    heavier[1] *= MASS_FACTOR
    folder = tmp_path_factory.mktemp("models")
    a, b = folder / "puma_a.toml", folder / "puma_b.toml"
    zrp.dump(arm, a)
    zrp.dump(arm.replace(mass=heavier), b)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)  # Table 2's link 4
        return validate([a, b], states=DISAGREEING_STATES, progress=False, worked=False,
                        engines=["zrp", "pinocchio", "mujoco"])


@pytest.fixture(scope="module")
def default_report(default_run, tmp_path_factory):
    return write_report(default_run, tmp_path_factory.mktemp("default-report"))


@pytest.fixture(scope="module")
def disagreeing_report(disagreeing_run, tmp_path_factory):
    return write_report(disagreeing_run, tmp_path_factory.mktemp("disagreeing-report"))


# -- helpers --------------------------------------------------------------------------------------


def _require_chromium() -> None:
    """Fail (not skip) the test when there is no Chromium, saying how to install it."""
    try:
        browser.find_chromium()
        return
    except browser.BrowserMissing as exc:
        message = str(exc)
    pytest.fail(message, pytrace=False)


def _rendered(page):
    """(DOM tree, DOM text) of a page as Chromium built it."""
    text = browser.dump_dom(page)
    return browser.parse(text), text


def _svg_size(svg: browser.Element) -> tuple[float, float]:
    """Width and height of an <svg> from its viewBox (the parser lower-cases names)."""
    box = [float(x) for x in svg.attrs.get("viewbox", "").split()]
    return (box[2], box[3]) if len(box) == 4 else (0.0, 0.0)


def _assert_figures(root: browser.Element, ids: list[str]) -> None:
    """Every expected figure is in the DOM with a drawn, non-empty SVG."""
    for fid in ids:
        fig = root.find("figure", id=fid)
        assert fig is not None, f"figure {fid} missing from the rendered page"
        svg = fig.find("svg")
        assert svg is not None, f"figure {fid} has no <svg>"
        w, h = _svg_size(svg)
        assert w > 0 and h > 0, f"figure {fid} has an empty viewBox"
        paths = len(svg.find_all("path")) + len(svg.find_all("use"))
        assert paths >= MIN_PATHS, f"figure {fid} draws only {paths} paths"


def _assert_self_contained(root: browser.Element) -> None:
    assert not root.find_all("script"), "the report must work without scripts"
    assert not root.find_all("link"), "the report must not load stylesheets"
    for e in root.iter():
        for attr in ("src", "href", "xlink:href"):
            value = e.attrs.get(attr, "")
            assert not re.match(r"(https?:)?//", value), f"<{e.tag} {attr}={value!r}> is remote"
    for style in root.find_all("style"):
        css = "".join(c for c in style.children if isinstance(c, str))
        assert "@import" not in css and "url(" not in css, "CSS fetches a resource"


def _colour_fraction(pixels: np.ndarray, colour: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(pixels - colour, axis=-1) < COLOUR_TOL))


def _first_row(pixels: np.ndarray, colour: np.ndarray) -> int:
    """The topmost pixel row showing a colour (the image height when none does)."""
    rows = np.flatnonzero((np.linalg.norm(pixels - colour, axis=-1) < COLOUR_TOL).any(axis=1))
    return int(rows[0]) if rows.size else pixels.shape[0]


def _figure_markup(dom: str, fid: str) -> str:
    """The <svg> of figure ``fid`` as the browser serialised it."""
    start = dom.index(f'id="{fid}"')
    return dom[dom.index("<svg", start):dom.index("</svg>", start) + len("</svg>")]


def _assert_figures_paint(dom: str, figure_ids: list[str], tmp_path,
                          width: int = 1000) -> None:
    """Each figure, as the browser built it, paints a non-blank picture with coloured lines.

    The figures are laid out one per cell on a sheet, each cell ``width`` wide and as tall as
    its figure's own aspect ratio makes it (a figure of six engine pairs is taller than one of
    three: squeezed into a fixed cell its lines would be too thin to count), so that each one's
    pixels are known to be in its own band of the screenshot.
    """
    heights = []
    for fid in figure_ids:
        box = re.search(r'viewBox="0 0 ([0-9.]+) ([0-9.]+)"', _figure_markup(dom, fid))
        heights.append(int(round(width * float(box[2]) / float(box[1]))) if box else 320)
    cells = "".join(f'<div style="width:{width}px;height:{h}px;overflow:hidden">'
                    f"{_figure_markup(dom, fid)}</div>"
                    for fid, h in zip(figure_ids, heights, strict=True))
    sheet = tmp_path / "figures.html"
    sheet.write_text('<!DOCTYPE html><html><head><meta charset="utf-8"><style>'
                     "body{margin:0;background:#fff}svg{width:100%;height:100%}</style></head>"
                     f"<body>{cells}</body></html>")
    pixels = browser.screenshot(sheet, tmp_path / "figures.png", window=(width, sum(heights)))
    top = 0
    for fid, h in zip(figure_ids, heights, strict=True):
        area = pixels[top:top + h]
        top += h
        assert area.std() > MIN_PIXEL_STD, f"figure {fid} paints a blank area"
        spread = area.max(axis=-1) - area.min(axis=-1)  # saturated pixels: coloured lines
        assert np.mean(spread > 0.3) > MIN_COLOURED_FRACTION, f"figure {fid} paints no lines"


def _expected_error_figures(run: ValidationRun, model: str | None = None) -> list[str]:
    """Ids of the error-distribution figures: one per quantity and group of comparisons (a
    model, or two models "a vs b"), only the groups involving ``model`` if given."""
    groups = {c.model for c in run.comparisons}
    if model is not None:
        groups = {g for g in groups if model in g.split(" vs ")}
    return [f"errors-{slug(g)}-{q}" for g in sorted(groups) for q in QUANTITIES
            if any(c.model == g and c.quantity == q for c in run.comparisons)]


# -- the default run -------------------------------------------------------------------------------


def test_default_report_verdict_first_and_every_figure_rendered(
        default_run, default_report, tmp_path):
    _require_chromium()
    assert default_run.passed, [f"{c.quantity} {c.pair}" for c in default_run.failures]
    root, dom = _rendered(default_report)
    _assert_self_contained(root)

    sections = root.find_all("section")
    verdict = sections[0]
    assert verdict.attrs.get("id") == "verdict"
    words = verdict.text()
    assert "AGREE" in words and "DISAGREE" not in words
    # every quantity and engine pair has its cell, in words as well as in colour
    cells = verdict.find_all("td", class_="cell")
    assert len(cells) == len(default_run.comparisons)
    assert all("agree" in c.text() for c in cells)
    for q in {c.quantity for c in default_run.comparisons}:
        assert q in words
    assert f"tolerance {fmt_tolerance(default_run.tolerance)}" in words

    # the required sections, in order, the worked example with its checks
    ids = [s.attrs.get("id") for s in sections]
    assert ids == ["verdict", "setup", "errors", "worst-states", "worked-example",
                   "round-trips", "throughput"]
    setup = root.find("section", id="setup").text()
    assert default_run.command in setup and str(default_run.seed) in setup
    for e in default_run.engines:
        assert e.version in setup
    checks = root.find("section", id="worked-example").text()
    for c in default_run.worked_example["checks"]:
        assert c["name"] in checks
    throughput = root.find("section", id="throughput")
    assert len(throughput.find("tbody").find_all("tr")) == len(
        {t.quantity for t in default_run.throughput})

    figure_ids = _expected_error_figures(default_run) + [
        "worked-q", "worked-qd", "worked-qdd", "worked-tau"]
    _assert_figures(root, figure_ids)
    assert len(root.find_all("figure")) == len(figure_ids)

    # what the browser paints: the verdict at the top in green, then every figure non-blank
    top = browser.screenshot(default_report, tmp_path / "top.png", window=(1280, 900))
    assert top.std() > MIN_PIXEL_STD
    assert _colour_fraction(top[:500], OK_BG) > MIN_BANNER_FRACTION
    assert _colour_fraction(top, BAD_BG) == 0.0
    _assert_figures_paint(dom, figure_ids, tmp_path)


def test_default_report_is_one_small_page(default_run, default_report):
    """The default run (10,000 states, the worked example) gives one page, under 2 MB."""
    assert default_run.states == DEFAULT_STATES and default_run.worked_example is not None
    size = default_report.stat().st_size
    assert size < MAX_PAGE_BYTES, f"{default_report} is {size} bytes"
    assert sorted(p.name for p in default_report.parent.iterdir()) == ["index.html", "run.json"]


def test_report_from_saved_json_is_the_same_page(default_run, default_report, tmp_path):
    """A run read back from its JSON renders the same sections, verdict and figures."""
    again = write_report(ValidationRun.from_json(default_run.to_json()), tmp_path)
    ids = re.compile(r'<(?:section|figure)[^>]* id="([^"]+)"')
    first, second = default_report.read_text(), again.read_text()
    assert ids.findall(first) == ids.findall(second)
    verdict = re.compile(r'<section id="verdict".*?</section>', re.S)
    assert verdict.search(first).group(0) == verdict.search(second).group(0)


# -- a disagreeing pair ----------------------------------------------------------------------------


def test_disagreeing_report_shows_the_disagreement_at_the_top(
        disagreeing_run, disagreeing_report, tmp_path):
    _require_chromium()
    run = disagreeing_run
    assert not run.passed
    failed = {c.quantity for c in run.failures}
    # a heavier upper arm changes every dynamic quantity and no kinematic one
    assert failed == {"inverse_dynamics", "forward_dynamics", "mass_matrix", "bias_forces",
                      "inverse_dynamics_derivatives", "forward_dynamics_derivatives"}
    worst = max(run.failures, key=lambda c: c.max_rel / c.tolerance)

    pages = model_pages(run)
    assert sorted(pages) == sorted(m.name for m in run.models)
    for page in ("index.html", *pages.values()):
        root, dom = _rendered(disagreeing_report.parent / page)
        _assert_self_contained(root)
        verdict = root.find_all("section")[0]
        assert verdict.attrs.get("id") == "verdict"
        words = verdict.text()
        assert "DISAGREE" in words
        for q in failed:
            assert q in words, f"{page}: {q} not named in the verdict"
        # the worst disagreement with its state, seed and index, values in full
        first = verdict.find("div", class_="failure").text()
        assert worst.quantity in first and worst.engine_a in first and worst.engine_b in first
        assert f"seed {worst.seed}, index {worst.worst_index}" in first
        for values in worst.worst_state.values():
            assert fmt_exact(values) in first
        assert fmt_error(worst.max_rel) in first and fmt_tolerance(worst.tolerance) in first
        if page == "index.html":
            links = {a.attrs.get("href") for a in root.find_all("a")}
            assert set(pages.values()) <= links, "index must link every model's page"
        else:
            model = next(m for m, p in pages.items() if p == page)
            figure_ids = _expected_error_figures(run, model)
            assert sorted(f.attrs["id"] for f in root.find_all("figure")) == sorted(figure_ids)
            _assert_figures(root, figure_ids)

    top = browser.screenshot(disagreeing_report, tmp_path / "top.png", window=(1280, 900))
    assert top.std() > MIN_PIXEL_STD
    assert _colour_fraction(top[:500], BAD_BG) > MIN_BANNER_FRACTION
    # the red banner comes before any green (agreeing) cell
    assert _first_row(top, BAD_BG) < _first_row(top, OK_BG)


# -- an incomplete run -----------------------------------------------------------------------------

# The verdict banner's background colour of an incomplete run (zrp.validation.report CSS:
# --warn-bg).
WARN_BG = np.array([0xFF, 0xF4, 0xD6]) / 255


def test_incomplete_report_says_incomplete_never_ok(tmp_path):
    """MuJoCo refuses the file's <mujoco> extension element: zrp and Pinocchio agree, the page says
    INCOMPLETE (in words and in colour, above any green cell) and names the engine left out and
    why."""
    from zrp.validation.run import validate

    _require_chromium()
    path = Path(__file__).parent / "data" / "mujoco_extension.urdf"
    run = validate([path], states=50, progress=False, engines=["zrp", "pinocchio", "mujoco"])
    assert run.verdict == "incomplete" and not run.failures and run.comparisons
    index = write_report(run, tmp_path / "report")
    root, dom = _rendered(index)
    assert "INCOMPLETE" in root.find("title").text()
    verdict = root.find_all("section")[0]
    banner = verdict.find("p", class_="banner")
    assert banner.attrs["class"] == "banner incomplete" and "INCOMPLETE" in banner.text()
    assert "AGREE" not in banner.text().replace("agree", "")
    gap = verdict.find("li", class_="gap").text()
    assert gap.startswith("INCOMPLETE: mujoco[mujoco_extension.urdf] was not compared on any "
                          "quantity: MuJoCo refuses mujoco_extension.urdf: ")
    table = verdict.find("table", class_="coverage")
    heads = [th.text() for th in table.find("thead").find_all("th")]
    assert heads == ["quantity", "zrp[mujoco_extension.urdf]", "pinocchio[mujoco_extension.urdf]",
                     "mujoco[mujoco_extension.urdf]", "engines"]
    rows = table.find("tbody").find_all("tr")
    assert [r.find("code").text() for r in rows] == list(QUANTITIES)
    for r in rows:
        assert [td.text() for td in r.find_all("td")] == [
            "\u2713 compared", "\u2713 compared", "\u2717 not compared", "2"]
    top = browser.screenshot(index, tmp_path / "top.png", window=(1280, 900))
    assert _colour_fraction(top[:500], WARN_BG) > MIN_BANNER_FRACTION
    assert _colour_fraction(top[:500], BAD_BG) == 0
    assert _first_row(top, WARN_BG) < _first_row(top, OK_BG)


def test_a_model_page_holds_its_own_round_trips_only(disagreeing_run):
    """One model's failed round trip is not the other model's verdict on its page."""
    from dataclasses import replace

    from zrp.validation.report import model_view

    run = disagreeing_run
    first, second = (m.name for m in run.models)
    trips = [replace(t, passed=False, max_error=1.0) if t.name.startswith(f"{first}: ") else t
             for t in run.round_trips]
    assert {t.name.split(":")[0] for t in trips} == {first, second}
    run = replace(run, round_trips=trips)
    mine = model_view(run, second).round_trips
    assert mine and all(t.name.startswith(f"{second}: ") and t.passed for t in mine)
    assert not any(t.passed for t in model_view(run, first).round_trips)
