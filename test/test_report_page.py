"""A run's report.html and its figures, read back against summary.json and metrics.csv (issue 44).

One reference run of the paper scenario with tanks small enough that the UAVs leave for the
refill base mid-run (test_payload's), removal and the aircraft's sorties. Every figure is read
back from its artists; the page from headless Chromium.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Polygon
from shapely.ops import unary_union

from swarm_mission.reference import run_reference
from swarm_mission.reference_cli import write_outputs
from swarm_mission.scenario import load_scenario
from swarm_tools import figures
from swarm_tools.html_report import get
from swarm_tools.run_folder import aircraft_sorties, read_metrics_csv
from test_payload import SHORT

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path('/usr/bin/chromium')
# test_payload's tanks: the UAVs leave for the refill base and come back within 8.5 s.
SCENARIO = SHORT


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    sc = load_scenario('paper_table1', SCENARIO)
    rec = run_reference(sc)
    out = tmp_path_factory.mktemp('run')
    summary = write_outputs(rec, sc, out)
    return {'sc': sc, 'rec': rec, 'out': out, 'summary': summary,
            'info': sc.run_info('reference'), 'metrics': read_metrics_csv(out / 'metrics.csv')}


def workspace(sc) -> np.ndarray:
    return np.asarray(sc.mission.workspace, float).reshape(-1, 2)


@pytest.mark.unit
@pytest.mark.slow
def test_snapshot_cells_tile_the_workspace_and_away_agents_are_marked(run):
    """In every snapshot the covering agents' cells tile the workspace (their union is the
    workspace and their areas sum to it: no overlap); the UAVs away for a refill have no cell
    and are drawn as their own markers at their positions."""
    snaps = run['rec'].snapshots
    ws = Polygon(workspace(run['sc']))
    fig = figures.fig3_figure(snaps, workspace(run['sc']))
    mixed = 0
    for ax, s in zip(fig.axes, snaps):
        cov = s.covering_mask()
        cells = [Polygon(line.get_xydata()[:-1]) for line in ax.get_lines()
                 if line.get_gid() == 'cell']
        assert len(cells) == int(cov.sum())
        if cells:
            assert sum(c.area for c in cells) == pytest.approx(ws.area, rel=1e-9)
            assert unary_union(cells).symmetric_difference(ws).area < 1e-9 * ws.area
        away = [line for line in ax.get_lines() if line.get_gid() == 'away']
        if (~cov).any():
            np.testing.assert_array_equal(away[0].get_xydata(), s.positions[~cov])
        else:
            assert not away
        mixed += bool(cov.any() and (~cov).any())
    assert mixed >= 1  # the run has an instant with UAVs both covering and away


@pytest.mark.unit
@pytest.mark.slow
def test_cleaning_curves_end_at_the_summary_totals_and_share_the_instants(run):
    s, rec = run['summary'], run['rec']
    sorties = aircraft_sorties(run['info'], rec.spray_started_at, run['sc'].world.duration,
                               [t for t, _ in rec.cleaning])
    fig = figures.cleaning_figure(rec.cleaning, sorties[1], None, workspace(run['sc']))
    lines = {line.get_gid(): line.get_xydata() for line in fig.axes[0].get_lines()
             if line.get_gid()}
    c, a = s['cleaning'], s['aircraft_sorties']
    assert lines['swarm'][-1, 1] == pytest.approx(c['released_m3'] - c['dispersed_m3'],
                                                  rel=1e-12)
    assert lines['aircraft'][-1, 1] == pytest.approx(a['released_m3'] - a['dispersed_m3'],
                                                     rel=1e-12)
    # The swarm's curve is the metrics' budget; the aircraft's is sampled at every one of the
    # swarm's instants after its first sortie, not only at sorties and the end.
    by_t = {r['t']: r for r in run['metrics'] if r.get('dispersed_m3') is not None}
    for t, y in lines['swarm']:
        if t in by_t:
            assert y == pytest.approx(c['released_m3'] - by_t[t]['dispersed_m3'], rel=1e-12)
    start = rec.spray_started_at
    swarm_t = {t for t in lines['swarm'][:, 0] if start < t < run['sc'].world.duration}
    assert swarm_t and swarm_t <= set(lines['aircraft'][:, 0])
    assert a['sorties'] >= 1 and 'full-hopper sorties' in a['what']
    assert "swarm's own total dispersant volume" in s['aircraft_same_volume']['what']
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert figures.SORTIES in labels and figures.SWARM in labels


@pytest.mark.unit
@pytest.mark.slow
def test_oil_budget_bands_sum_to_the_release_and_the_aircraft_treats(run):
    """The stacked fates' top is the release at every sample, in both panels, and the
    aircraft's treated band is drawn (it dispersed oil: summary's budget says so)."""
    rec, s = run['rec'], run['summary']
    sorties = aircraft_sorties(run['info'], rec.spray_started_at, run['sc'].world.duration,
                               [t for t, _ in rec.cleaning])
    fig = figures.budget_figure(rec.cleaning, sorties[1])
    treated = [k for k, *_ in figures.BUDGET_FATES].index('dispersed_treated')
    for ax, series in zip(fig.axes, (rec.cleaning, sorties[1])):
        t = np.array([p for p, c in series if c.budget_kg is not None])
        released = np.array([c.budget_kg['released'] for _, c in series
                             if c.budget_kg is not None]) / 1e3
        bands = [coll for coll in ax.collections]
        assert len(bands) == len(figures.BUDGET_FATES)
        top = bands[-1].get_paths()[0].vertices
        upper = top[1:len(t) + 1]  # fill_between: the upper curve forward, then back
        np.testing.assert_allclose(upper[:, 0], t)
        np.testing.assert_allclose(upper[:, 1], released, rtol=1e-9)
        band = bands[treated].get_paths()[0].vertices
        lo, hi = band[1:len(t) + 1, 1], band[len(t) + 1:-1][::-1, 1]
        height = (hi - lo) if len(hi) == len(lo) else hi
        assert float(np.max(np.abs(height))) > 0.0
    assert s['aircraft_sorties']['budget_kg']['dispersed_treated'] > 0.0


@pytest.mark.unit
@pytest.mark.slow
def test_coverage_cost_figure_draws_the_metrics(run):
    fig = figures.fig6_figure(np.array([r['t'] for r in run['metrics']]),
                              np.array([r['coverage_cost'] for r in run['metrics']]))
    line = next(x for x in fig.axes[0].get_lines() if x.get_gid() == 'cost')
    xy = line.get_xydata()
    assert len(xy) == len(run['metrics'])
    assert xy[-1, 1] == pytest.approx(max(run['summary']['final_coverage_cost'], 1e-12))


def _numbers(text: str) -> float | None:
    m = re.match(r'\s*(-?[0-9.]+(?:e[-+]?\d+)?)', text)
    return float(m.group(1)) if m else None


@pytest.mark.integration
@pytest.mark.serial
def test_the_page_reads_back_as_the_summary_in_chromium(run):
    """report.html in headless Chromium: every number in a data-key cell is the summary's
    value there (to the 4 digits printed), nothing is fetched from outside the file, and every
    figure of the folder is embedded."""
    if not CHROMIUM.is_file():
        pytest.skip('no /usr/bin/chromium: scripts/setup.sh installs Debian chromium when it '
                    'runs as root with apt-get; elsewhere install it to run this test')
    playwright = pytest.importorskip('playwright.sync_api')
    page_path, s = run['out'] / 'report.html', run['summary']
    requested: list[str] = []
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                    args=['--no-sandbox', '--disable-gpu'])
        try:
            page = browser.new_page()

            def only_this_file(route) -> None:
                requested.append(route.request.url)
                if route.request.url.startswith(('file://', 'data:')):
                    route.continue_()
                else:
                    route.abort()
            page.route('**/*', only_this_file)
            page.goto(page_path.as_uri())
            cells = page.eval_on_selector_all(
                '[data-key]', 'els => els.map(e => [e.dataset.key, e.textContent])')
            images = page.eval_on_selector_all('img', 'els => els.map(e => [e.src, '
                                               'e.naturalWidth])')
            heads = page.eval_on_selector_all('th', 'els => els.map(e => e.textContent)')
            incomplete = page.query_selector('#incomplete')
        finally:
            browser.close()
    assert all(u.startswith(('file://', 'data:')) for u in requested), requested
    assert incomplete is None
    keys = {k for k, _ in cells}
    for want in ('cleaning.dispersed_m3', 'dispersant.sprayed_m3', 'cleaning.refills',
                 'aircraft_same_volume.wasted_fraction', 'aircraft_sorties.dispersed_m3',
                 'aircraft_sorties.dispersant_used_m3', 'agents_lost.count'):
        assert want in keys, want
    checked = 0
    for key, text in cells:
        want = len(s.get('agents_lost') or []) if key == 'agents_lost.count' else get(s, key)
        got = _numbers(text)
        assert got is not None and want is not None, (key, text)
        assert got == pytest.approx(want, rel=5e-4, abs=1e-12), (key, text, want)
        checked += 1
    assert checked >= 25
    assert {'aircraft, same volume', 'aircraft, full-hopper sorties', 'UAV swarm'} <= set(heads)
    drawn = {p.name for p in (run['out'] / 'figures').glob('*.png')}
    assert len(images) == len(drawn) >= 6
    assert all(src.startswith('data:image/png;base64,') and w > 100 for src, w in images)


@pytest.mark.unit
def test_report_refuses_a_folder_that_is_not_a_run_and_pages_a_bagless_one(run, tmp_path):
    def report(path: Path) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, '-c', 'from swarm_tools.report_cli import main; '
                               'main()', str(path)], capture_output=True, text=True, timeout=120)
    empty = tmp_path / 'empty'
    empty.mkdir()
    r = report(empty)
    assert r.returncode == 2 and 'no bag/metadata.yaml' in r.stderr and \
        'no summary.json' in r.stderr
    assert not (empty / 'report.html').exists()
    # A run folder whose bag is gone: the page of its summary, marked incomplete, naming it.
    bagless = tmp_path / 'bagless'
    bagless.mkdir()
    for name in ('summary.json',):
        (bagless / name).write_text((run['out'] / name).read_text())
    r = report(bagless)
    assert r.returncode == 1 and 'bag/metadata.yaml is missing' in r.stderr
    page = (bagless / 'report.html').read_text()
    assert 'id="incomplete"' in page and 'bag/metadata.yaml is missing' in page
    assert f'data-key="cleaning.dispersed_m3">{run["summary"]["cleaning"]["dispersed_m3"]:.4g}' \
        in page
    assert json.loads((bagless / 'summary.json').read_text()) == run['summary']
    assert math.isfinite(run['summary']['cleaning']['dispersed_m3'])
