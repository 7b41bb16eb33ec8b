"""The QA report: valid, complete, self-contained HTML; combined CSV; a real browser renders it."""

import html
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
    write_report(find_results([out]), out / "qa.html", out / "qa.csv", title="QA test")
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
    assert p.srcs and all(s.startswith("data:image/png;base64,") for s in p.srcs)
    assert not p.hrefs and not re.search(r"https?://", page.replace("http://www.daisy.org", ""))
    for name, res in results.items():
        assert f"sheet-{name}" in page
        assert f"Violations ({len(res.violations)})" in page
        # how the dots were found, and how many detections the lattice left out
        light = res.summary["detection"].get("light")  # embossed sheets only
        assert light is None or f"light: {html.escape(light)}" in page
        assert f"{res.summary['detection']['mode']} dots, {res.summary['detection']['detector']} detector" in page
        assert f"{res.summary['counts']['unassigned_dots']} detection(s) off the lattice" in page


def test_combined_csv_is_the_concatenation(report_dir):
    out, results = report_dir
    combined = pd.read_csv(out / "qa.csv")
    parts = []
    for folder in find_results([out]):
        v = pd.read_csv(folder / "violations.csv")
        v.insert(0, "sheet", folder.name)
        parts.append(v)
    pd.testing.assert_frame_equal(combined, pd.concat(parts, ignore_index=True), check_dtype=False)


def test_chromium_renders_the_report(report_dir, tmp_path):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        pytest.skip("chromium not installed")
    out, _ = report_dir
    shot = tmp_path / "shot.png"
    subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'u'}",
                    f"--screenshot={shot}", "--window-size=1200,2000", f"file://{out / 'qa.html'}"],
                   check=True, timeout=120, capture_output=True)
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.std() > 10


@pytest.mark.slow
def test_pdf_report(report_dir, tmp_path, capsys):
    from braillecheck.cli import main

    out, results = report_dir
    with pytest.raises(SystemExit) as e:
        main(["report", str(out), "--html", str(tmp_path / "r.html"), "--pdf", str(tmp_path / "r.pdf")])
    assert e.value.code == 0
    data = (tmp_path / "r.pdf").read_bytes()
    assert data.startswith(b"%PDF") and data.count(b"/Type /Page") >= 1 + len(results)
