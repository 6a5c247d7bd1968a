"""The Rerun view of thesis 6.4 on the replica: its blueprint read back (a
panel per quantity, one unit each, no bookkeeping series plotted, a panel
per agent and axis), and the web viewer in a real headless Chromium with
WebGL (it does not crash, it draws the curves); the screenshot is kept in
docs/figures/ for the tutorial."""
import io
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from netsim.cli import main
from netsim.views.panels import BOOKKEEPING_FIELDS, COLORS, PANELS_ATTACHMENT, Layout

ROOT = Path(__file__).resolve().parents[1]
REPLICA = ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"
SCREENSHOT = ROOT / "docs/figures/rerun_6_4_replica.png"
CRASH = re.compile(r"crash|panick|out of memory|webgpu", re.I)


@pytest.fixture(scope="module")
def replica_rrd(tmp_path_factory):
    out = tmp_path_factory.mktemp("replica")
    assert main(["run", str(REPLICA), "--out", str(out / "run"), "--quiet", "--set",
                 "duration_s=12", "--set", "outputs.figures=false"]) == 0
    rrd = out / "run.rrd"
    assert main(["replay", str(out / "run" / "run.mcap"), "--rrd", str(rrd)]) == 0
    return out / "run" / "run.mcap", rrd


def _views(container, tab=None):
    """(tab name, view) of every view under ``container``."""
    import rerun.blueprint as rrb

    for item in container.contents:
        if isinstance(item, rrb.View):
            yield tab, item
        else:
            inner = item.name if isinstance(container, rrb.Tabs) else tab
            yield from _views(item, inner)


def _unit(title):
    return re.search(r"\(([^()]*)\)$", title).group(1)


def test_blueprint_plots_one_unit_per_panel_and_no_bookkeeping(replica_rrd):
    import rerun.blueprint as rrb

    from netsim.logs import read_log
    from netsim.logs.reader import read_attachments
    from netsim.views.replay import converter_of, mcap_to_rrd, wall_clock_rows

    log, _ = replica_rrd
    rows = mcap_to_rrd(log, log.with_name("check.rrd"))     # what the .rrd holds
    conv = converter_of(log)
    conv.add_records(read_log(log))
    conv.add_records(wall_clock_rows(log))
    sources = {c.path: c for c in conv.plots.curves}
    views = list(_views(conv.blueprint().root_container))
    series = [(tab, v) for tab, v in views if isinstance(v, rrb.TimeSeriesView)]
    tabs = {tab for tab, _ in series}
    assert {"position (mm)", "velocity (mm/s)", "force (mN)", "tube (mm)", "QP",
            "network (ms, count)"} <= tabs
    # the 2-D arena and the event log beside them, nothing else unplotted
    assert {type(v) for _, v in views} == {rrb.TimeSeriesView, rrb.Spatial2DView,
                                           rrb.TextLogView}
    shown = set()
    for tab, view in series:
        origin = str(view.origin)
        assert origin.startswith("/plots/"), origin      # never a raw entity subtree
        assert str(view.contents) == "$origin/**"
        entities = [e for e in rows if e.startswith(origin + "/")]
        assert entities, f"{view.name}: empty"
        unit = _unit(str(view.name))
        for e in entities:
            curve = sources[e]
            assert curve.panel.unit == unit, (view.name, e)
            assert curve.series.reduce == "count" or curve.series.field not in \
                BOOKKEEPING_FIELDS, (view.name, e)
            shown.add(curve.source)
        # no legend over the curves: each title names its curves
        assert view.properties["PlotLegend"].visible.as_arrow_array().to_pylist() == [False]
    # every bookkeeping series is still logged as data, none is plotted
    bookkeeping = {e for e in rows if e.rsplit("/", 1)[1] in BOOKKEEPING_FIELDS}
    assert {"/robot1/meas/sent_s", "/net/uwb/packets/delivered/seq",
            "/ctrl1/plan/state_time_s", "/ctrl1/meas/stale/newest_sent_s"} & bookkeeping
    plotted = {s for s in shown if not s.endswith("/seq")}     # seq is only counted
    assert not plotted & bookkeeping
    # a panel per agent and axis, with the limits and the tube's half-widths
    titles = {str(v.name) for _, v in series}
    for robot in ("robot1", "robot2"):
        for axis in "xy":
            assert f"{robot} v_{axis}, limit ±80 (mm/s)" in titles
            assert any(t.startswith(f"{robot} u_{axis}:") and "±160" in t for t in titles)
            assert any(t.startswith(f"{robot} e_{axis} = x - x̂, tube ±") for t in titles)
    layout = Layout.from_json(read_attachments(log)[PANELS_ATTACHMENT])
    velocity = next(t for t in layout.tabs if t.key == "velocity")
    assert {lv.values[0] for p in velocity.panels for lv in p.levels} == {80.0, -80.0}


def test_the_blueprint_has_a_panel_per_agent_and_axis_for_five_agents(tmp_path):
    """The same layout, generated for M agents: the chain of five carts gets
    its position, velocity, force and tube panels for each of its 5 x 2
    axes and QP panels for each of its 5 controllers."""
    import rerun.blueprint as rrb

    from netsim.views.replay import loaded_converter

    chain = ROOT / "experiments/agents/chain_5.yaml"
    assert main(["run", str(chain), "--out", str(tmp_path / "run"), "--quiet", "--set",
                 "duration_s=2", "--set", "outputs.figures=false"]) == 0
    conv = loaded_converter(tmp_path / "run" / "run.mcap")
    series = [(tab, v) for tab, v in _views(conv.blueprint().root_container)
              if isinstance(v, rrb.TimeSeriesView)]
    by_tab: dict = {}
    for tab, view in series:
        by_tab.setdefault(tab, []).append(str(view.name))
    for tab, prefix in (("position (mm)", "p"), ("velocity (mm/s)", "v"),
                        ("force (mN)", "u"), ("tube (mm)", "e")):
        expected = {f"robot{i} {prefix}_{axis}" for i in range(1, 6) for axis in "xy"}
        assert {t.split(",")[0].split(":")[0].split(" =")[0] for t in by_tab[tab]} == expected
        assert len(by_tab[tab]) == 10
    assert len(by_tab["QP"]) == 5 * 3      # infeasible, iterations, solve time per agent
    for titles in by_tab.values():
        assert all(_unit(t) for t in titles)


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _near(img: np.ndarray, rgb, tol: int = 40) -> int:
    return int((np.abs(img.astype(int) - np.array(rgb)).sum(axis=2) < tol).sum())


def _browser_or_skip():
    from browser import find_browser

    if find_browser() is None:
        if shutil.which("apt-get") is None:
            pytest.skip("no Chromium and no apt-get to install chromium-headless-shell with")
        pytest.fail("no Chromium: apt-get install -y chromium-headless-shell (.ci/run does)")


def test_the_web_viewer_draws_the_view_in_chromium_with_webgl(replica_rrd):
    """Served with ``rerun --serve-web``, opened in headless Chromium on WebGL:
    the viewer stays up and draws the position panels' curves; the
    screenshot goes to docs/figures/."""
    from browser import Chromium, RerunWeb

    _browser_or_skip()
    _, rrd = replica_rrd
    server = RerunWeb(rrd)
    browser = Chromium(1280, 800)
    try:
        browser.open(server.url)
        # the WASM viewer loads, connects and draws; poll until two screenshots
        # in a row are the same and show curves (the deadline only bounds a hang)
        previous, img, png = None, None, b""
        for _ in range(60):
            time.sleep(2.0)
            png = browser.screenshot()
            img = _pixels(png)
            if previous is not None and np.array_equal(img, previous) and \
                    _near(img, COLORS["first"]) > 500:
                break
            previous = img
        text, console, context = browser.text(), browser.console(), browser.canvas_context()
    finally:
        browser.close()
        server.close()
    SCREENSHOT.write_bytes(png)
    assert not CRASH.search(text), text
    assert not [m for m in console if "panicked" in m or "RuntimeError" in m]
    assert context == "webgl2", "the viewer did not draw with WebGL"
    # not blank: many colours, the curves (blue) and the goal lines (grey) drawn
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    assert _near(img, COLORS["first"]) > 500
    assert _near(img, COLORS["goal"], 10) > 200
