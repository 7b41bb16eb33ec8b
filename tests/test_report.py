"""The QA report: valid, complete, self-contained HTML; combined CSV; a real browser renders it and
prints it on A4; at most about 1 MB a sheet; the PDF complete (issue 19, case 8)."""

import html
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser

import pandas as pd
import pytest

from braillecheck.output import write_result
from braillecheck.report import find_results, write_report


@pytest.fixture(scope="module")
def report_dir(inspected, tmp_path_factory):
    root, truth, results = inspected
    out = tmp_path_factory.mktemp("report")
    for name, res in results.items():
        write_result(res, out / name)
    write_report(find_results([out]), out / "qa.html", out / "qa.csv", title="QA test",
                 meta={"job": "order 4711", "operator": "A. Tester"})
    return out, results


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.stack, self.srcs, self.hrefs = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag not in ("img", "meta", "br", "hr", "link", "input"):
            self.stack.append(tag)
        if "src" in a:
            self.srcs.append(a["src"])
        if "href" in a:
            self.hrefs.append(a["href"])

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-3:])
        self.stack.pop()


def test_html_is_valid_complete_and_self_contained(report_dir):
    out, results = report_dir
    page = (out / "qa.html").read_text()
    p = _Collect()
    p.feed(page)
    assert not p.stack
    assert p.srcs and all(s.startswith(("data:image/png;base64,", "data:image/jpeg;base64,")) for s in p.srcs)
    assert all(h.startswith("#") for h in p.hrefs) and not re.search(r"https?://",
                                                                     page.replace("http://www.daisy.org", ""))
    for name, res in results.items():
        assert f"sheet-{name}" in page
        assert f"Violations ({len(res.violations)})" in page
        assert f"Findings ({len(res.findings)})" in page
        # the findings table comes first in the sheet's section, each finding with its crop
        sec = page[page.index(f"id='sheet-{name}'"):]
        assert sec.index("Findings (") < sec.index("Overlay") < sec.index("Violations (")
        for f in res.findings.itertuples():
            assert f"alt='finding {f.finding}'" in sec.split("</section>")[0]
        # how the dots were found, and how many detections the lattice left out
        light = res.summary["detection"].get("light")  # embossed sheets only
        assert light is None or f"light: {html.escape(light)}" in page
        assert f"{res.summary['detection']['mode']} dots, {res.summary['detection']['detector']} detector" in page
        n = res.summary["counts"]["unassigned_dots"]
        assert f"{n} detection{'' if n == 1 else 's'} off the lattice" in page


def test_combined_csv_lists_every_sheet_and_every_violation(report_dir):
    out, results = report_dir
    combined = pd.read_csv(out / "qa.csv")
    assert list(combined.columns[:4]) == ["sheet", "path", "state", "reason"]
    parts = []
    for folder in find_results([out]):
        v = pd.read_csv(folder / "violations.csv")
        if v.empty:
            v = pd.DataFrame([{}])
        v.insert(0, "sheet", folder.name)
        parts.append(v)
    expect = pd.concat(parts, ignore_index=True)
    pd.testing.assert_frame_equal(combined.drop(columns=["path", "state", "reason"]), expect, check_dtype=False)
    for name, res in results.items():
        rows = combined[combined["sheet"] == name]
        assert set(rows["state"]) == {"pass" if res.passed else "fail"}


def test_report_metadata_size_and_cut_tables(report_dir):
    from braillecheck import __version__

    out, results = report_dir
    page = (out / "qa.html").read_text()
    for text in ("order 4711", "A. Tester", f"braillecheck</dt><dd>{__version__}", "camera.yaml", "marburg-medium",
                 "Calibration and standard"):
        assert text in page, text
    assert re.search(r"<dt>date</dt><dd>\d{4}-\d\d-\d\dT\d\d:\d\d", page)
    for name in results:
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["sheet"] == name
    # at most about 1 MB a sheet (overlays and crops as JPEG)
    assert len(page.encode()) <= 1_000_000 * len(results), len(page)
    # a long violations table is cut with the count of what is left out
    from braillecheck.report import MAX_VIOLATION_ROWS

    big = {n: r for n, r in results.items() if len(r.violations) > MAX_VIOLATION_ROWS}
    for r in big.values():
        assert f"and {len(r.violations) - MAX_VIOLATION_ROWS} more" in page
    # people count from 1: the first violation row of the defects sheet shows line + 1
    assert "counted from 1" in page


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        if os.environ.get("CI") == "true":  # CI installs it (.ci/run): not being able to run this is a failure
            pytest.fail("chromium is not installed: .ci/run must install it (apt-get install chromium)")
        pytest.skip("chromium not installed")
    return exe


def _run_chromium(exe, tmp_path, *args):
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / ('u' + str(len(list(tmp_path.iterdir()))))}"]
    return subprocess.run([exe, *flags, *args], check=True, timeout=180, capture_output=True, text=True)


#: the browser and PDF tests run on one camera's report: both cameras' reports go through the same code with
#: the same branches (a defects sheet with more violations than MAX_VIOLATION_ROWS and its 4 findings, clean
#: sheets passing); the other tests of the report check both
ONE_CAMERA = pytest.mark.parametrize("scene", ["bench"], indirect=True)


@ONE_CAMERA
def test_chromium_renders_the_report_and_it_fits_a4(report_dir, tmp_path):
    exe = _chromium()
    out, results = report_dir
    shot = tmp_path / "shot.png"
    _run_chromium(exe, tmp_path, f"--screenshot={shot}", "--window-size=1200,2000", f"file://{out / 'qa.html'}")
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.std() > 10
    # A4 less 12 mm margins is 186 mm = 703 CSS px: the print rules apply there too, and nothing may stick out
    probe = tmp_path / "probe.html"
    page = (out / "qa.html").read_text()
    script = ("<script>window.addEventListener('load',function(){var w=0;document.querySelectorAll('table,img,dl')"
              ".forEach(function(e){w=Math.max(w,e.getBoundingClientRect().right)});document.body.setAttribute("
              "'data-fit',JSON.stringify({scroll:document.documentElement.scrollWidth,view:window.innerWidth,"
              "right:Math.ceil(w)}))});</script>")
    probe.write_text(page.replace("</body>", script + "</body>"))
    dom = _run_chromium(exe, tmp_path, "--window-size=703,1000", "--dump-dom", "--virtual-time-budget=5000",
                        f"file://{probe}").stdout
    m = re.search(r'data-fit="([^"]+)"', dom)
    assert m, dom[-500:]
    fit = json.loads(html.unescape(m.group(1)))
    assert fit["scroll"] <= fit["view"] and fit["right"] <= fit["view"], fit
    # and it prints: a PDF with the summary and a page (at least) per sheet
    pdf = tmp_path / "r.pdf"
    _run_chromium(exe, tmp_path, f"--print-to-pdf={pdf}", "--no-pdf-header-footer", f"file://{out / 'qa.html'}")
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page[^s]", data)) >= 1 + len(results)


@pytest.mark.slow
@ONE_CAMERA
def test_pdf_report(report_dir, tmp_path, capsys):
    from braillecheck.cli import main
    from braillecheck.report import MAX_VIOLATION_ROWS, pdf_pages, write_pdf

    out, results = report_dir
    # every sheet's PDF as `report --pdf` writes it (write_report's write_pdf); the command itself (its exit code,
    # --pdf, --job, --operator) on the one-sheet report below: its HTML of every sheet, which report_dir has
    # written, was ~3 s of CPU again here (#17)
    write_pdf(find_results([out]), tmp_path / "r.pdf", meta={"job": "order 4711", "operator": "A. Tester"})
    data = (tmp_path / "r.pdf").read_bytes()
    assert data.startswith(b"%PDF") and data.count(b"/Type /Page") >= 1 + len(results)
    # what the pages say: every finding, the violation count with what was cut, calibration and standard
    pages = pdf_pages(find_results([out]), meta={"job": "order 4711", "operator": "A. Tester"})
    text = "\n".join(h + "\n" + "\n".join(lines) for h, lines, _ in pages)
    for head in ("Calibration", "Standard", "job: order 4711", "operator: A. Tester", "date: ", "braillecheck "):
        assert head in text, head
    for name, res in results.items():
        assert f"{name}: {'PASS' if res.passed else 'FAIL'} ({len(res.violations)} violations" in text
        for f in res.findings.itertuples():
            assert f.description in text
        if len(res.violations) > MAX_VIOLATION_ROWS:
            assert f"and {len(res.violations) - MAX_VIOLATION_ROWS} more" in text
    # the sheet's warnings and its uncertain and withheld counts, as the HTML report has them (a new user:
    # the PDF had none of them, the scale check's "is the scanner's resolution right?" among them)
    name = next(iter(results))
    shutil.copytree(out / name, tmp_path / "warned" / name)
    summary_path = tmp_path / "warned" / name / "summary.json"
    sm = json.loads(summary_path.read_text())
    sm["warnings"] = ["scale check: the dot pitches are 12 % over the standard's: is the scanner's resolution right?"]
    sm["counts"].update(uncertain=3, withheld=2)
    summary_path.write_text(json.dumps(sm))
    pages = pdf_pages(find_results([tmp_path / "warned"]))
    text = "\n".join(h + "\n" + "\n".join(lines) for h, lines, _ in pages)
    assert "warning: scale check: the dot pitches are 12 % over the standard's" in text, text
    assert "3 measurement(s) uncertain" in text and "2 dot diameter(s) withheld" in text
    # text beyond Latin-1 (the PDF's core fonts): drawn in a TrueType font, and what no font has is said; on a
    # report of one sheet (the font is chosen for the whole document, its sheet pages too: every sheet's pages
    # laid out in TrueType again were a third of this test's CPU)
    one = tmp_path / "one"
    shutil.copytree(out / name, one / name)
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["report", str(one), "--html", str(tmp_path / "u.html"), "--pdf", str(tmp_path / "u.pdf"),
              "--job", "Auftrag Łódź → 作業",
              "--operator", "Łukasz"])
    assert e.value.code == 0
    err = capsys.readouterr().err
    assert "have no glyph in the PDF's fonts" in err and "作業" in err and "Ł" not in err.split("(")[-1], err
    data = (tmp_path / "u.pdf").read_bytes()
    assert b"DejaVu" in data and b"/Helvetica" not in data
    assert data.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page[^s]", data)) >= 2  # the summary, the sheet
    assert (tmp_path / "u.html").is_file()
    if shutil.which("pdftotext"):
        shown = subprocess.run(["pdftotext", str(tmp_path / "u.pdf"), "-"], capture_output=True, text=True).stdout
        assert "Auftrag Łódź →" in shown and "operator: Łukasz" in shown, shown[:400]
