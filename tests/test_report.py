"""`pantocat report DIR`: one self-contained HTML page per run, study or sweep folder, checked for
references to anything outside the page and rendered in a real browser (Debian's headless chromium,
`make system-deps`)."""
from __future__ import annotations

import base64
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from pantocat.cli import main
from pantocat.study_runs import STATISTICS

NEAR_SECTION = ["--set", "Pantograph.run.start_position_m=235", "--stop-time", "1.9", "--no-progress"]
CHROMIUM = shutil.which("chromium")


class _References(HTMLParser):
    """Every URL-valued attribute of a page, and its <img> elements."""

    def __init__(self):
        super().__init__()
        self.urls, self.images, self.tags = [], [], set()

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        for name, value in attrs:
            if name in ("src", "href", "action", "srcset", "poster", "data"):
                self.urls.append(value)
        if tag == "img":
            self.images.append(dict(attrs))


def references(page: str) -> _References:
    parser = _References()
    parser.feed(page)
    return parser


def assert_self_contained(page: str) -> None:
    found = references(page)
    assert all(url.startswith("data:image/png;base64,") for url in found.urls), \
        [url[:60] for url in found.urls if not url.startswith("data:")]
    assert not found.tags & {"script", "link", "iframe", "object", "embed"}
    assert "url(" not in page and "@import" not in page


def embedded_pngs(page: str) -> list[bytes]:
    return [base64.b64decode(img["src"].split(",", 1)[1]) for img in references(page).images]


@pytest.fixture(scope="module")
def speed_study(project_tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "speeds"
    assert main(["study", "speeds", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--speeds", "300",
                 "--out", str(out), *NEAR_SECTION]) == 0
    return out


def test_a_run_report_holds_its_statistics_figures_and_parameters(speed_study, capsys):
    run = speed_study / "300kmh"
    assert main(["report", str(run)]) == 0
    page = (run / "report.html").read_text(encoding="utf-8")
    assert_self_contained(page)
    pngs = embedded_pngs(page)
    assert len(pngs) == 2 and all(png.startswith(b"\x89PNG") for png in pngs)  # force along the track, uplift
    assert pngs[0] == (run / "contact_force.png").read_bytes()
    assert "standard deviation [N]" in page and "longest contact loss [s]" in page
    assert "Pantograph.run.start_position_m" in page  # the override, and the scenario's bindings:
    assert "Pantograph.initial.use_contact_force_input" in page


def test_a_speed_study_report_holds_the_speed_plot_and_each_run(speed_study):
    assert main(["report", str(speed_study), "--html", str(speed_study.parent / "page.html")]) == 0
    page = (speed_study.parent / "page.html").read_text(encoding="utf-8")
    assert_self_contained(page)
    assert len(embedded_pngs(page)) == 3  # speeds.png and the run's two figures
    assert "300 km/h" in page and "Pantograph.run.speed_kmh" in page


def test_a_sweep_report_plots_the_statistics_against_the_grid_with_the_spread_over_seeds(tmp_path):
    rows = []
    for tension in (18000.0, 20000.0):
        for seed in (1, 2, 3):
            rows.append({"Catenary.contact_wire.tension_N": tension, "seed": seed,
                         **{key: float(seed) + tension / 1000 for key in STATISTICS},
                         "wall_time_s": 10.0, "status": "complete", "error": None})
    rows.append({"Catenary.contact_wire.tension_N": 22000.0, "seed": 1, "status": "failed",
                 "error": "Catenary: doStep failed <oops>", "wall_time_s": 1.0})
    pd.DataFrame(rows).to_csv(tmp_path / "sweep.csv", index=False)
    assert main(["report", str(tmp_path)]) == 0
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert_self_contained(page)
    assert len(embedded_pngs(page)) == 1
    assert "7 run(s)" in page and "6 complete, 1 failed" in page
    assert "&lt;oops&gt;" in page and "<oops>" not in page  # text is escaped


def test_an_ablation_report_without_statistics_still_renders(project_tree, tmp_path):
    out = tmp_path / "ablation"
    assert main(["study", "ablation", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--speed", "250",
                 "--stop-time", "0.2", "--out", str(out), "--no-progress"]) == 1  # too short to evaluate
    assert main(["report", str(out)]) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    assert_self_contained(page)
    assert "not applicable" in page and "not evaluated" in page and "linear_droppers" in page


@pytest.mark.parametrize("make, named", [
    (lambda path: None, "not a folder"),
    (lambda path: path.mkdir(), "neither summary.json nor sweep.csv"),
])
def test_a_folder_without_results_exits_2(tmp_path, capsys, make, named):
    target = tmp_path / "x"
    make(target)
    assert main(["report", str(target)]) == 2
    assert named in capsys.readouterr().err


def test_a_folder_of_another_command_is_refused(tmp_path, capsys):
    (tmp_path / "summary.json").write_text('{"command": "validate en50318"}')
    assert main(["report", str(tmp_path)]) == 2
    assert "validate en50318" in capsys.readouterr().err


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (make system-deps)")
def test_the_page_renders_in_a_browser(speed_study, tmp_path):
    assert main(["report", str(speed_study)]) == 0
    shot = tmp_path / "page.png"
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1200,1800",
                           f"--screenshot={shot}", (speed_study / "report.html").as_uri()],
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert pixels.shape[:2] == (1800, 1200)
    ink = (pixels < 200).any(axis=2)  # anything but the white page
    assert ink.mean() > 0.02, "the page rendered (nearly) blank"
    # the embedded plots drew: their blue lines (matplotlib's tab:blue, 31 119 180) are on screen
    blue = (np.abs(pixels - [31, 119, 180]).max(axis=2) < 40)
    assert blue.sum() > 500
