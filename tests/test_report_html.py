"""The HTML report: self-contained, figures embedded, opens in headless Chromium."""

import base64
import re
import shutil
import subprocess

import numpy as np
import pytest

from shoefem.report import Conclusion, Figure, Paragraph, Section, Table, render_report, write_report

MAGENTA = (1.0, 0.0, 1.0)


def _png(path, colour=MAGENTA):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(4, 3))
    axis.fill_between([0, 1], [0, 0], [1, 1], color=colour)
    figure.savefig(path, dpi=80)
    plt.close(figure)
    return path


def _content(tmp_path, figures=2):
    sections = [Section("Figures <&>", [Figure(_png(tmp_path / f"f{i}.png"), f"figure {i}") for i in range(figures)]),
                Section("Tables", [Table(["x (m)", "ok"], [[0.1234567, True], ["a<b", False]], "caption"),
                                   Paragraph("text & more")])]
    conclusions = [Conclusion("§1", "a claim", "a test", True, "1 > 0"),
                   Conclusion("§2", "another", "test", False, "0 > 1 is false"),
                   Conclusion("§3", "third", "test", None, "no data")]
    return dict(title="t", intro="intro", conclusions=conclusions, sections=sections)


def test_report_is_self_contained_and_escaped(tmp_path):
    page = render_report(**_content(tmp_path))
    sources = re.findall(r'src="([^"]*)"', page)
    assert len(sources) == 2 and all(s.startswith("data:image/png;base64,") for s in sources)
    assert base64.b64decode(sources[0].split(",", 1)[1]) == (tmp_path / "f0.png").read_bytes()
    assert "http" not in page and "<link" not in page and 'data-figures="2"' in page
    assert "Figures &lt;&amp;&gt;" in page and "a&lt;b" in page and "0.1235" in page
    assert page.count('class="yes"') == 1 and page.count('class="no"') == 1 and "not decided" in page


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.skip("chromium is not installed (Debian: apt-get install chromium); .ci/run installs it")


def _browse(tmp_path, page, *mode):
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--enable-logging=stderr", "--v=0", f"--user-data-dir={tmp_path / 'profile'}"]
    (tmp_path / "profile").mkdir(exist_ok=True)
    return subprocess.run([_chromium(), *flags, *mode, page.as_uri()], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)


def _console_messages(stderr):
    # the report logs nothing: any console line (an uncaught error, a failed load) is a fault
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def test_report_opens_in_headless_chromium_and_shows_its_figures(tmp_path):
    page = write_report(tmp_path / "report.html", **_content(tmp_path))
    dom = _browse(tmp_path, page, "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert 'data-figures="2"' in dom.stdout and 'data-figures-loaded="2"' in dom.stdout
    assert _console_messages(dom.stderr) == []
    shot = tmp_path / "shot.png"
    run = _browse(tmp_path, page, f"--screenshot={shot}", "--window-size=900,1400", "--hide-scrollbars")
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    magenta = np.all(np.abs(pixels - np.array(MAGENTA)) < 0.05, axis=-1)
    assert pixels.shape[:2] == (1400, 900)
    assert magenta.sum() > 20000, "the embedded figures are not on the screenshot"


def test_browser_check_sees_a_broken_figure(tmp_path):
    # negative control: a corrupt image is not counted as shown
    content = _content(tmp_path, figures=1)
    (tmp_path / "f0.png").write_bytes(b"\x89PNG not really")
    page = write_report(tmp_path / "report.html", **content)
    dom = _browse(tmp_path, page, "--dump-dom")
    assert 'data-figures="1"' in dom.stdout and 'data-figures-loaded="0"' in dom.stdout


def test_report_shows_the_studys_tables_1_and_2_in_chromium(tmp_path):
    """The verification tables as ``reproduce`` builds them (a synthetic FE curve for
    Table 1), rendered by Chromium: both are in the page it shows, with every row."""
    from shoefem.dynamics.car import CarParams
    from shoefem.reproduce.tables import build_frequency_check_table, build_theory_table
    from shoefem.study.cases import FECase

    d = np.linspace(0.0, 1e-3, 11)
    curve = {"deflection_m": d, "force_n": 243.1 * (d / 1e-3) ** 1.4, "max_deformation_m": d}
    theory, _, first = build_theory_table([(FECase(), curve)])
    frequencies, _, second = build_frequency_check_table(CarParams())
    page = write_report(tmp_path / "report.html", title="t", intro="intro", conclusions=[first, second],
                        sections=[Section("Verification", [theory, frequencies])])
    dom = _browse(tmp_path, page, "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert _console_messages(dom.stderr) == []
    for table in (theory, frequencies):
        assert table.caption.split(":")[0] in dom.stdout
        assert all(name.replace("&", "&amp;") in dom.stdout for name in table.header)
    assert "Table 1 (study §2.1)" in dom.stdout and "Table 2 (study §3.1" in dom.stdout
    assert dom.stdout.count("<tr>") == 1 + 2 + 1 + 2 + 1 + 8    # conclusions, Table 1, Table 2 (heads + rows)
    shot = tmp_path / "shot.png"
    run = _browse(tmp_path, page, f"--screenshot={shot}", "--window-size=1200,1600", "--hide-scrollbars")
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)[..., :3]
    header_grey = np.all(np.abs(pixels - 0xF2 / 255) < 0.01, axis=-1)   # the th background
    assert header_grey.sum() > 5000, "no table headers on the screenshot"
