"""A self-contained HTML report: figures embedded as base64 PNG, tables, conclusions.

The page needs nothing but itself: no external style sheet, script or image. A small
inline script counts the figures that decoded (``data-figures-loaded`` on ``<body>``
against ``data-figures``), which the browser test reads back.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import NamedTuple, Sequence

from shoefem.atomic import write_text_atomically


class Figure(NamedTuple):
    """A PNG file shown with a caption."""

    path: Path
    caption: str


class Table(NamedTuple):
    """A table: column headers, rows of cells (numbers are formatted to 4 digits)."""

    header: Sequence[str]
    rows: Sequence[Sequence]
    caption: str = ""


class Paragraph(NamedTuple):
    text: str


class Section(NamedTuple):
    title: str
    blocks: Sequence[Figure | Table | Paragraph]


class Conclusion(NamedTuple):
    """One finding of the study and whether this run reproduces it.

    ``reproduced`` is True, False, or None when this run cannot decide it; ``evidence``
    states the computed numbers behind the verdict.
    """

    where: str
    claim: str
    test: str
    reproduced: bool | None
    evidence: str


_STYLE = """
body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:1100px;
color:#222;line-height:1.45;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}
.yes{background:#dff5df}.no{background:#fbe0e0}.na{background:#eee}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption,.caption{color:#555;font-size:.9em}code{font-size:.9em}
"""

_SCRIPT = """
window.addEventListener('load',function(){var n=0;var imgs=document.images;
for(var i=0;i<imgs.length;i++){if(imgs[i].complete&&imgs[i].naturalWidth>0){n++;}}
document.body.setAttribute('data-figures-loaded',String(n));});
"""


def _cell(value) -> str:
    if isinstance(value, bool):
        return f"<td>{'yes' if value else 'no'}</td>"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        return f'<td class="num">{html.escape(text)}</td>'
    return f"<td>{html.escape(str(value))}</td>"


def _table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(str(name))}</th>" for name in table.header)
    body = "".join("<tr>" + "".join(_cell(value) for value in row) + "</tr>" for row in table.rows)
    caption = f'<p class="caption">{html.escape(table.caption)}</p>' if table.caption else ""
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>{caption}"


def _figure(figure: Figure) -> str:
    data = base64.b64encode(Path(figure.path).read_bytes()).decode("ascii")
    caption = html.escape(figure.caption)
    return (f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
            f"<figcaption>{caption}</figcaption></figure>")


def _block(block) -> str:
    if isinstance(block, Figure):
        return _figure(block)
    if isinstance(block, Table):
        return _table(block)
    return f"<p>{html.escape(block.text)}</p>"


def _conclusions(conclusions: Sequence[Conclusion]) -> str:
    rows = []
    for item in conclusions:
        verdict, css = {True: ("reproduced", "yes"), False: ("not reproduced", "no"),
                        None: ("not decided", "na")}[item.reproduced]
        rows.append(f"<tr><td>{html.escape(item.where)}</td><td>{html.escape(item.claim)}</td>"
                    f"<td>{html.escape(item.test)}</td><td class=\"{css}\">{verdict}</td>"
                    f"<td>{html.escape(item.evidence)}</td></tr>")
    return ("<table><thead><tr><th>where</th><th>the study says</th><th>computed test</th><th>this run</th>"
            "<th>evidence</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>")


def render_report(*, title: str, intro: str, conclusions: Sequence[Conclusion],
                  sections: Sequence[Section]) -> str:
    """The whole HTML page as a string."""
    figures = sum(isinstance(block, Figure) for section in sections for block in section.blocks)
    parts = [f"<h1>{html.escape(title)}</h1>", f"<p>{html.escape(intro)}</p>",
             "<h2>Conclusions of the study</h2>", _conclusions(conclusions)]
    for section in sections:
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        parts.extend(_block(block) for block in section.blocks)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>"
            f"<body data-figures=\"{figures}\" data-figures-loaded=\"0\">\n" + "\n".join(parts)
            + f"\n<script>{_SCRIPT}</script>\n</body></html>\n")


def write_report(path: str | Path, **content) -> Path:
    """Render (see :func:`render_report`) and write atomically."""
    return write_text_atomically(path, render_report(**content))


_CONTROL_LABELS = {"gain_si": "gain", "gain_unit": "unit", "pp_max_m_s2": "pp max (m/s²)", "a95_m_s2": "A95 (m/s²)",
                   "wd_rms_m_s2": "Wd rms (m/s²)", "actuator_force_rms_n": "force rms (N)",
                   "actuator_force_peak_n": "force peak (N)", "actuator_power_mean_w": "power (W)",
                   "actuator_power_abs_mean_w": "|power| (W)", "pp_ratio_to_passive": "pp / passive",
                   "a95_ratio_to_passive": "A95 / passive"}


def build_control_section(header: Sequence[str], rows: Sequence[Sequence], figures: Sequence[Path],
                          control) -> Section:
    """The active-roller-guide section: the gain-sweep table and its two figures.

    ``header``/``rows`` are those of ``control_study.csv`` (the passive car first),
    ``figures`` the gain-sweep and side-by-side ride PNGs, ``control`` the shared
    :class:`shoefem.dynamics.control.ControlParams` (force limit, lag, filter corner).
    """
    limit = control.actuator_force_limit_n
    settings = (f"Actuator lag tau = {control.actuator_time_constant_s:g} s, force limit "
                f"{'none' if limit == float('inf') else f'{limit:g} N'}, accelerometer high-pass "
                f"{control.highpass_frequency_hz:g} Hz, skyhook on the {control.skyhook_body}, LQR state "
                f"{control.lqr_state}. Ratios are to the passive shoe on the same rails; the power is that "
                f"of all four actuators, its mean and the mean of its magnitude (docs/control.md).")
    captions = ("Ride figures, actuator force and power against the controller gain",
                "Floor acceleration, passive and at each controller's highest gain")
    return Section("Active roller guides", [
        Paragraph(settings),
        Table([_CONTROL_LABELS.get(name, name) for name in header], [list(row) for row in rows],
              caption="One row per ride; gain 0 is the passive car with idle actuators."),
        *(Figure(Path(path), caption) for path, caption in zip(figures, captions))])


def build_control_conclusion(header: Sequence[str], rows: Sequence[Sequence]) -> Conclusion:
    """The study's closing expectation of active control, judged on the gain sweep's rows.

    Reproduced when the best active ride halves both the maximum peak-to-peak value and
    A95 of the passive shoe (ratios in the ``pp_ratio_to_passive``/``a95_ratio_to_passive``
    columns of ``control_study.csv``).
    """
    column = {name: k for k, name in enumerate(header)}
    active = [row for row in rows if row[column["controller"]] != "none" and row[column["gain_si"]] > 0]
    test = "the best active ride halves both pp max and A95 of the passive shoe"
    claim = "implementing active vibration control is expected to achieve good results"
    if not active:
        return Conclusion("closing remarks", claim, test, None, "no active case was run")
    best = min(active, key=lambda row: row[column["pp_ratio_to_passive"]])
    pp, a95 = best[column["pp_ratio_to_passive"]], best[column["a95_ratio_to_passive"]]
    evidence = (f"best: {best[column['controller']]} at {best[column['gain_si']]:g} {best[column['gain_unit']]}, "
                f"pp {pp:.2f} and A95 {a95:.2f} of passive, force peak {best[column['actuator_force_peak_n']]:.3g} N")
    return Conclusion("closing remarks", claim, test, bool(pp <= 0.5 and a95 <= 0.5), evidence)
