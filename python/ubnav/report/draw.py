"""``ubnav scenario draw``: a scenario as a picture before it is flown."""

from __future__ import annotations

import html
import tempfile
from pathlib import Path

from ubnav._core import Scenario
from ubnav.files import make_dir, write_text
from ubnav.report.data import ReportError, Scene

FORMATS = (".png", ".html")


def draw_scenario(scenario: Scenario, out: Path | None = None) -> Path:
    """Draws ``scenario`` (room, obstacles, AR tags, start, target locations and priors) into
    ``out``: a PNG, or an HTML page holding the drawing and the scenario's TOML with every
    default filled in. Default: ``NAME.png`` in the current directory.

    >>> import tempfile, ubnav
    >>> with tempfile.TemporaryDirectory() as d:
    ...     draw_scenario(ubnav.load_scenario("paper-five-obstacles"), Path(d) / "room.png").name
    'room.png'
    """
    from ubnav.report import figures
    from ubnav.report import html as html_page

    out = out if out is not None else Path(f"{scenario.name}.png")
    if out.suffix not in FORMATS:
        raise ReportError(f"{out}: the drawing is a .png or an .html file")
    make_dir(out.parent if str(out.parent) else Path("."), "drawing's directory", ReportError)
    scene = Scene.of(scenario)
    if out.suffix == ".png":
        return figures.scenario_figure(scene, out)
    with tempfile.TemporaryDirectory() as tmp:
        png = figures.scenario_figure(scene, Path(tmp) / f"{scenario.name}.png")
        image = html_page.data_uri(png)
    page = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(scenario.name)}</title></head>"
        f"<body style='font-family: sans-serif'><h1>{html.escape(scenario.name)}</h1><p>{html.escape(scenario.description)}</p>"
        f"<img alt='the scenario from the side and from above' style='max-width: 100%' src='{image}'>"
        f"<h2>Scenario (every default filled in)</h2><pre>{html.escape(scenario.to_toml())}</pre></body></html>"
    )
    return write_text(out, page, "drawing", ReportError)
