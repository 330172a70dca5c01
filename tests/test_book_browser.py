"""The book as a reader sees it: every page rendered in headless Chromium (selenium) and checked.

The checks themselves (:mod:`book_browser`) are first shown to fail on pages made broken on purpose
(static checks on the DOM, then layout checks in the browser); then the book is checked: the one at
``$SHIMMYLIB_BOOK_HTML`` if set, else a small book built here
(:func:`book_browser.build_small_book`: every chapter with its committed outputs, the model page, the
first chapter and the reproduction page freshly executed at test quality), so ``make test`` needs no book build first.
The full book is checked after ``make book`` with ``python tests/book_browser.py check _build/html``.
Screenshots go to ``$SHIMMYLIB_SCREENSHOTS`` or ``_build/screenshots``. Without Chromium,
chromedriver or selenium (``make browser-deps`` installs the first two) the rendering tests are
skipped; the static checks still run.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import matplotlib as mpl
import pytest
from matplotlib.font_manager import FontProperties
from PIL import Image

sys.path.insert(0, str(Path(__file__).parent))
import book_browser as bb  # noqa: E402  (a tool next to this file, not a package)
sys.path.insert(0, str(bb.ROOT / "book" / "_ext"))
import toc_files_exist  # noqa: E402  (the book's Sphinx extension)

ROOT = bb.ROOT
NO_BROWSER = bb.browser_missing()
needs_browser = pytest.mark.skipif(NO_BROWSER is not None, reason=f"{NO_BROWSER}; the static page checks still ran")

GOOD_BODY = """<p>A typeset formula <span class="math"><mjx-container class="MathJax">x</mjx-container>
</span>, a <a href="other.html#sec">link</a> and a figure:</p>
<div class="cell_output"><figure id="fig-a"><img src="fig.png"><figcaption><p>Fig. 1</p></figcaption></figure>
<div class="output text_plain"><pre>42</pre></div></div>"""


def _page(tmp_path: Path, body: str) -> Path:
    (tmp_path / "fig.png").write_bytes(b"\x89PNG not empty")
    (tmp_path / "other.html").write_text('<html><body><h1 id="sec">S</h1></body></html>')
    page = tmp_path / "page.html"
    page.write_text(f"<html><body>{body}</body></html>")
    return page


def _problems(tmp_path: Path, body: str) -> list[str]:
    page = _page(tmp_path, body)
    return bb.page_problems(page.read_text(), page, tmp_path)


def test_a_sound_page_has_no_problems(tmp_path):
    assert _problems(tmp_path, GOOD_BODY) == []


@pytest.mark.parametrize("body, expected", [
    ('<img src="missing.png">', "missing image: missing.png"),
    ('<div class="cell_output"><div class="output text_plain">&lt;Figure size 640x480 with 1 Axes&gt;'
     "</div></div>", "figure printed as text"),
    ('<a href="nowhere.html">x</a>', "broken link: nowhere.html"),
    ('<a href="other.html#gone">x</a>', "no anchor #gone"),
    ('<link rel="stylesheet" href="_static/missing.css">', "broken link: _static/missing.css"),
    ("<p>the speed $$V_{cr}$$</p>", "raw TeX $$"),
    ("<p>inline \\(k_a\\) left</p>", r"raw TeX \( \)"),
    ("<p>softening $k_\\mathrm{nl}$ left</p>", "raw TeX $...\\cmd...$"),
    ("<p>Largest $|V_{end} - V_{Hopf}|$ over the branches</p>", "raw TeX $..._{...}...$"),
    ("<p>unstable for $0.7467 &lt; V &lt; 5.4833$ whatever</p>", "raw TeX $a < V$"),
    ("<p>the torus at $V = 3.7$ persists</p>", "raw TeX $V = a$"),
    ('<div class="math">\\[x\\]</div>', "not typeset"),
    ('<div class="cell_output"><div class="output traceback"><pre>ValueError Traceback (most recent call '
     "last)</pre></div></div>", "notebook error cell"),
    ('<div class="cell_output"><pre>&lt;shimmylib.x.Flow object at 0x7f3a2c&gt;</pre></div>', "object repr"),
    ("<div class=\"cell_output\"><pre>Claim(section='4.3', quantity='V')</pre></div>", "dataclass repr"),
    ('<div class="cell_output"><pre>array([1., nan])</pre></div>', "NumPy array repr"),
    ('<p><img src="fig.png"></p>', "figure without a caption: image fig.png"),
    ('<figure><img src="fig.png"></figure>', "figure without a caption: image fig.png"),
    ('<div class="cell_output"><figure><div class="plotly-graph-div"></div></figure></div>',
     "figure without a caption: interactive plot"),
])
def test_each_kind_of_breakage_is_reported(tmp_path, body, expected):
    problems = _problems(tmp_path, GOOD_BODY + body)
    assert any(expected in p for p in problems), problems


def test_dollars_in_prose_and_code_are_not_tex(tmp_path):
    assert _problems(tmp_path, GOOD_BODY + "<p>it costs $5 or $6, $5 = 5 dollars$</p><pre>echo $$ \\(</pre>") == []


def test_reprs_in_code_and_prose_and_call_like_names_are_not_flagged(tmp_path):
    body = ("<p>Claim(section=1, note=2) in prose</p><pre>x = Params(k_a=0.4, e=1)</pre>"
            '<div class="cell_output"><table><tr><td>LIM(k_nl=-0.15) below the best</td></tr></table></div>')
    assert _problems(tmp_path, GOOD_BODY + body) == []


# --------------------------------------------------------------------------- figure legibility
def _png(dpi: float | None, width: int = 40) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (width, 10), "white").save(buf, format="PNG", **({"dpi": (dpi, dpi)} if dpi else {}))
    return buf.getvalue()


def test_png_dpi_reads_the_phys_chunk():
    assert bb.png_dpi(_png(200)) == pytest.approx(200, abs=0.05)  # stored as whole dots per metre
    assert bb.png_dpi(_png(None)) is None and bb.png_dpi(b"GIF89a") is None


@pytest.mark.parametrize("style", [{"font.size": 12, "xtick.labelsize": "small", "legend.fontsize": 11},
                                   {"font.size": 9}, {"font.size": 14, "ytick.labelsize": 8.5}])
def test_smallest_font_is_matplotlibs_own_resolution(style):
    with mpl.rc_context(style):  # matplotlib resolves every size key itself: the independent answer
        expected = min(FontProperties(size=mpl.rcParams[k]).get_size_in_points() for k in bb.FONT_SIZE_KEYS)
    assert bb.style_smallest_font_pt(style) == pytest.approx(expected)


def test_the_books_style_is_read():
    from shimmylib.compendium.plotting import STYLE

    assert bb.style_smallest_font_pt() == bb.style_smallest_font_pt(STYLE) <= STYLE["font.size"]
    assert bb.style_dpi({"savefig.dpi": "figure", "figure.dpi": 150}) == 150 == bb.style_dpi({"savefig.dpi": 150})


def _measure(images: list[dict], body_px: float = 16.0) -> dict:
    return {"body_font_px": body_px, "scrolls": [], "blocks": [], "images": images}


def test_displayed_figure_text_against_the_body_text(tmp_path):
    (tmp_path / "f.png").write_bytes(_png(200, width=1400))
    (tmp_path / "nodpi.png").write_bytes(_png(None, width=1400))
    page = tmp_path / "page.html"
    img = {"src": "f.png", "natural_width": 1400, "element": "img", "where": "", "text": "", "figure": "fig-x"}
    # 10 pt at 200 dpi is 27.8 px in the image; shown at half width 13.9 px, above 0.8 * 16 = 12.8 px
    assert bb.layout_problems(_measure([dict(img, shown_width=700)]), page, 1000, 10, 100) == []
    small = bb.layout_problems(_measure([dict(img, shown_width=600)]), page, 1000, 10, 100)
    assert len(small) == 1 and "figure #fig-x" in small[0] and "11.9 px < 80% of body text 16.0 px" in small[0]
    # without pHYs the default resolution is used: 100 dpi makes the same image twice as small
    assert bb.layout_problems(_measure([dict(img, src="nodpi.png", shown_width=1000)]), page, 1000, 10, 200) == []
    assert bb.layout_problems(_measure([dict(img, src="nodpi.png", shown_width=1000)]), page, 1000, 10, 100)


# --------------------------------------------------------------------------- in the browser
@pytest.fixture(scope="module")
def browser():
    with bb.Browser() as b:
        yield b


@needs_browser
def test_the_browser_runs_scripts_before_the_checks(tmp_path, browser):
    script = "<script>document.getElementById('t').textContent = 'typeset'</script>"
    page = _page(tmp_path, '<p id="t">\\(x\\)</p><p>\\[y\\]</p>' + script)
    browser.load(page, 1000)
    problems = bb.page_problems(browser.dom(), page, tmp_path)
    assert any(r"\[ \]" in p for p in problems) and not any(r"\( \)" in p for p in problems), problems


def _layout(tmp_path: Path, browser, body: str, width: int = 1000, article: str = "width:800px") -> list[str]:
    (tmp_path / "f.png").write_bytes(_png(200, width=1400))
    page = tmp_path / "layout.html"
    page.write_text(f'<html><head><style>figure {{margin:0}}</style></head><body style="margin:0;font-size:16px">'
                    f'<article class="bd-article" style="{article}"><p>Body text.</p>{body}</article></body></html>')
    browser.load(page, width)
    assert browser.driver.execute_script("return window.innerWidth") == width
    return bb.layout_problems(browser.measure(), page, width, 10, 200)


SOUND_LAYOUT = """<pre style="overflow:auto">short code</pre>
<div class="cell_output"><div class="output" style="overflow-x:auto"><table><tr><td>1</td></tr></table></div></div>
<figure id="fig-ok"><img src="f.png" style="width:700px"><figcaption>ok</figcaption></figure>
<p>math <span style="display:inline-flex;overflow:hidden">x<mjx-assistive-mml style="position:absolute;
left:40px;width:200px;clip:rect(1px,1px,1px,1px)">x</mjx-assistive-mml></span> with hidden MathML</p>
<div style="width:5000px" hidden>collapsed, not measured</div>"""


@needs_browser
def test_a_sound_layout_has_no_problems(tmp_path, browser):
    assert _layout(tmp_path, browser, SOUND_LAYOUT) == []


@needs_browser
@pytest.mark.parametrize("body, expected", [
    ('<pre id="long" style="overflow:auto">' + "x = 1  " * 200 + "</pre>",
     "overflows its box (cut off or scrolls): pre#long"),
    ('<div class="output" id="tab" style="overflow-x:auto"><table><tr>' + "<td>column_value</td>" * 80
     + "</tr></table></div>", "overflows its box (cut off or scrolls): div#tab.output"),
    ('<p id="word" style="width:200px">' + "a" * 300 + "</p>", "wider than its container: p#word"),
    ('<div id="box"><div style="width:1200px">wide</div></div>', "wider than its container: div#box"),
    ('<figure id="fig-small"><img src="f.png" style="width:300px"><figcaption>c</figcaption></figure>',
     "figure text too small: figure #fig-small"),
])
def test_each_kind_of_layout_problem_is_reported(tmp_path, browser, body, expected):
    # a block wider than the window also widens the page (tested on its own below)
    problems = [p for p in _layout(tmp_path, browser, SOUND_LAYOUT + body) if "page is wider" not in p]
    assert len(problems) == 1 and expected in problems[0], problems
    assert problems[0].startswith("[1000 px]")


@needs_browser
def test_layout_is_measured_at_the_window_width(tmp_path, browser):
    # half the window: 500 px at 1000 px shows 10 pt (27.8 px at 200 dpi) at 9.9 px, 700 px at 13.9 px
    body = '<figure id="fig-w"><img src="f.png" style="width:50vw"><figcaption>c</figcaption></figure>'
    narrow, wide = (_layout(tmp_path, browser, body, w, article="") for w in (1000, 1400))
    assert len(narrow) == 1 and "shown 500 px wide = 9.9 px" in narrow[0] and wide == []


# --------------------------------------------------------------------------- the table of contents
def test_missing_toc_documents():
    found = {"intro", "notebooks/00_model"}
    assert toc_files_exist.missing_toc_documents(["intro", "notebooks/00_model.ipynb", "notebooks/08_x"], found,
                                                 [".md", ".ipynb"]) == ["notebooks/08_x"]


def test_a_chapter_missing_from_the_book_fails_a_plain_build(tmp_path):
    (tmp_path / "book").mkdir()
    (tmp_path / "_config.yml").write_text((ROOT / "_config.yml").read_text())
    (tmp_path / "book" / "_ext").symlink_to(ROOT / "book" / "_ext")
    (tmp_path / "book" / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n- file: notebooks/gone\n")
    (tmp_path / "book" / "intro.md").write_text("# Intro\n\nText.\n")
    (tmp_path / "shimmylib").mkdir()  # a stand-in package for the API reference (_config.yml's autoapi_dirs)
    (tmp_path / "shimmylib" / "__init__.py").write_text('"""A stand-in."""\n')
    jb = Path(sys.executable).parent / "jupyter-book"
    res = subprocess.run([str(jb), "build", "book"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode != 0 and "notebooks/gone" in res.stdout + res.stderr, res.stdout[-2000:]


# --------------------------------------------------------------------------- the book
def _book_html(tmp_path_factory) -> Path:
    explicit = os.environ.get("SHIMMYLIB_BOOK_HTML")
    if explicit:
        return Path(explicit)
    dest = Path(os.environ.get("SHIMMYLIB_SMALL_BOOK", tmp_path_factory.mktemp("small-book")))
    return bb.build_small_book(dest)


def test_the_api_pages_outside_the_sample_are_measured_at_one_width_and_every_other_page_at_all(tmp_path):
    sizes = {"intro.html": 5, "notebooks/04_x.html": 9, "api/a/index.html": 30, "api/b/index.html": 10,
             "api/c/index.html": 20, "api/a/b/index.html": 1}
    for rel, size in sizes.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("x" * size)
    pages = sorted(tmp_path / rel for rel in sizes)
    assert bb.page_widths(pages, tmp_path) == {rel: bb.WIDTHS for rel in sorted(sizes)}
    plan = bb.page_widths(pages, tmp_path, api_sample=2)
    assert set(plan) == set(sizes)  # every page is loaded: its DOM is checked
    assert {rel for rel, w in plan.items() if w == bb.WIDTHS} == {"intro.html", "notebooks/04_x.html",
                                                                   "api/a/index.html", "api/c/index.html"}
    assert plan["api/b/index.html"] == plan["api/a/b/index.html"] == (bb.API_WIDTH,)
    with pytest.raises(ValueError, match="widths"):
        bb.page_widths(pages, tmp_path, widths=(400, 1400), api_sample=2)


@needs_browser
def test_every_page_of_the_book_renders_cleanly(tmp_path_factory):
    """Every page's DOM, and its layout at every width -- but for the API pages outside the sample
    of the largest (:data:`book_browser.API_SAMPLE`), measured at :data:`book_browser.API_WIDTH` only
    (``python tests/book_browser.py check`` after ``make book`` measures every page at every width)."""
    html = _book_html(tmp_path_factory)
    shots = Path(os.environ.get("SHIMMYLIB_SCREENSHOTS", ROOT / "_build" / "screenshots"))
    report = bb.check_book(html, shots, api_sample=bb.API_SAMPLE)
    assert "intro.html" in report and any(p.startswith("notebooks/") for p in report), sorted(report)
    bad = {page: problems for page, problems in report.items() if problems}
    assert not bad, f"problems in the book at {html}:\n" + "\n".join(
        f"  {page}: {p}" for page, problems in bad.items() for p in problems)
    plan = bb.page_widths(bb.book_pages(html), html, api_sample=bb.API_SAMPLE)
    assert set(plan) == set(report) and sum(w == (bb.API_WIDTH,) for w in plan.values()) > bb.API_SAMPLE
    for page, widths in plan.items():
        if widths == bb.WIDTHS:  # a page, not a blank image
            assert (shots / f"{Path(page).stem}.png").stat().st_size > 10_000
    # the landing page lists the chapters by part, and the API reference as one entry, not its pages
    parts = bb.landing_contents(html / "intro.html")
    links = [href for hrefs in parts.values() for href in hrefs]
    chapters = [f"notebooks/{stem}.html" for stem in bb._toc_chapters(ROOT / "book" / "_toc.yml")]
    assert len(parts) >= 2 and set(chapters) <= set(links), parts
    assert [href for href in links if href.startswith("api/")] == ["api/shimmylib/index.html"], parts


# --------------------------------------------------------------------------- phone width
PHONE_CSS = (bb.ROOT / "book" / "_static" / "phone.css").read_text()
PHONE_LAYOUT = ('<pre style="overflow:auto">' + "x = 1  " * 30 + "</pre>"
                '<div class="cell_output"><div class="output"><table><tr>' + "<td>column_value</td>" * 12
                + "</tr></table></div></div>"
                '<mjx-container display="true" style="display:block">' + '<span style="display:inline-block;'
                'width:900px">a wide equation</span></mjx-container>'
                '<figure id="fig-phone"><img src="f.png" style="width:100%"><figcaption>a caption that wraps'
                ' inside the figure box at phone width</figcaption></figure>')


def _phone(tmp_path, browser, body: str, css: str = PHONE_CSS) -> list[str]:
    return _layout(tmp_path, browser, f"<style>{css}</style>{body}", width=400, article="")


@needs_browser
def test_at_phone_width_code_math_tables_and_figures_scroll_in_their_own_box(tmp_path, browser):
    assert _phone(tmp_path, browser, PHONE_LAYOUT) == []
    # without the book's phone style sheet the same page is cut and its figure illegible
    bare = _phone(tmp_path, browser, PHONE_LAYOUT, css="")
    assert any("figure text too small: figure #fig-phone" in p for p in bare), bare
    assert all(p.startswith("[400 px]") for p in bare)


@needs_browser
@pytest.mark.parametrize("body, expected", [
    ('<div id="wide" style="width:900px">a block wider than the window</div>', "the page is wider than the window"),
    ('<div id="clip" style="overflow:hidden"><div style="width:900px">cut</div></div>',
     "overflows its box (cut off or scrolls): div#clip"),  # not code, math, a table or a figure
])
def test_at_phone_width_the_page_itself_never_scrolls_sideways(tmp_path, browser, body, expected):
    problems = _phone(tmp_path, browser, PHONE_LAYOUT + body)
    assert any(expected in p for p in problems), problems


@needs_browser
def test_wider_than_the_window_is_a_problem_at_every_width(tmp_path, browser):
    problems = _layout(tmp_path, browser, '<div style="width:1300px">wide</div>', width=1000, article="")
    assert any("the page is wider than the window by" in p for p in problems), problems


# --------------------------------------------------------------------------- the book's own extensions
import chapter_figures  # noqa: E402  (book/_ext, on the path above)
import landing_summary  # noqa: E402


def test_figures_are_numbered_per_chapter_in_the_order_sphinx_found_them():
    numbers = {"notebooks/03_nltva_tuning": {"figure": {"fig-03-b": (9,), "fig-03-a": (8,), "fig-03-c": (10,)}},
               "notebooks/00_model": {"figure": {"fig-00-sketch": (1,)}},
               "notebooks/reproduction": {"figure": {"x": (11,)}}, "intro": {}}
    out = chapter_figures.per_chapter(numbers)
    assert out["notebooks/03_nltva_tuning"]["figure"] == {"fig-03-a": (3, 1), "fig-03-b": (3, 2), "fig-03-c": (3, 3)}
    assert out["notebooks/00_model"]["figure"] == {"fig-00-sketch": (0, 1)}
    assert out["notebooks/reproduction"] == numbers["notebooks/reproduction"] and out["intro"] == {}
    assert [chapter_figures.chapter_of(d) for d in ("notebooks/09_robust_design", "intro")] == [9, None]


def test_the_landing_summary_is_the_reproduction_notebooks_tagged_output(tmp_path):
    import nbformat
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("x"), nbformat.v4.new_code_cell("page.landing_html()")]
    nb.cells[1].metadata["tags"] = ["remove-cell", landing_summary.TAG]
    path = tmp_path / "reproduction.ipynb"
    nbformat.write(nb, path)
    assert landing_summary.summary_html(path) is None  # not executed yet
    assert "make book" in landing_summary.block(None)
    nb.cells[1].outputs = [nbformat.v4.new_output("execute_result", data={"text/html": "<table>tally</table>"})]
    nbformat.write(nb, path)
    assert landing_summary.summary_html(path) == "<table>tally</table>"
    assert landing_summary.block("<table>tally</table>") == "```{raw} html\n<table>tally</table>\n```"
    assert landing_summary.summary_html(tmp_path / "missing.ipynb") is None
    # the committed reproduction notebook has the tagged cell the landing page reads
    committed = nbformat.read(ROOT / landing_summary.NOTEBOOK, as_version=4)
    assert any(landing_summary.TAG in c.metadata.get("tags", []) for c in committed.cells)
