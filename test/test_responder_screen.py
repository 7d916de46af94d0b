"""The responder's screen: one geo-referenced mission served live (`mission.sh --rerun serve`),
looked at in a real browser (Debian's Chromium, headless, driven by playwright), then its run
folder's Rerun recording and GIS files read by independent readers (rerun's own CLI,
python-geojson, pyproj's geodesics)."""
from __future__ import annotations

import base64
import json
import re
import signal
import subprocess
import time
import sys
from pathlib import Path

import geojson
import numpy as np
import pytest
from pyproj import Geod

from geojson_rules import rfc7946_problems
from missions import one_agent_per_process
from rosproc import ROOT
from swarm_tools.bag_reader import read_bag

pytestmark = [pytest.mark.integration, pytest.mark.serial]

ORIGIN = (60.3913, 5.3221)  # [deg] the map origin the mission is placed at (Bergen harbour)
CHROMIUM = Path('/usr/bin/chromium')
VIEWER_ENTITIES = ('/map/agents', '/map/cells', '/map/density', '/map/slick_outline',
                   '/geo/uavs', '/geo/slick_outline', '/fleet/table', '/plots/coverage_cost')
RERUN = str(Path(sys.executable).parent / 'rerun')
# What a headless Chromium needs on a machine with no GPU and no outside network: software
# WebGL (SwiftShader), and no lookups or background connections beyond loopback.
CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--disable-quic',
                 '--no-first-run', '--disable-background-networking', '--disable-sync',
                 '--disable-component-update',
                 '--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1']


@pytest.fixture(scope='module')
def served(module_procs, tmp_path_factory):
    """The mission, finished and still served: (its Proc, run folder, page URL)."""
    tmp = tmp_path_factory.mktemp('served')
    ps = module_procs
    out = tmp / 'run'
    args = one_agent_per_process([
        '--agents', '3', '--duration', '4.0', '--seed', '3', '--set', 'spray_deadline=1.0',
        '--set', 'initial_box=[4.0, 3.0, 8.0, 7.0]', '--set', 'reference_from_input=false',
        '--set', f'reference_lat={ORIGIN[0]}', '--set', f'reference_lon={ORIGIN[1]}',
        '--rerun', 'serve'])
    proc = ps.spawn(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out), *args],
                    name='mission-served')
    url = proc.wait_for_line(r'serving the run at (http://127\.0\.0\.1:\d+/\S+) until',
                             400.0).group(1)
    yield proc, out, url


def rrd_entities(path: Path, verbosity: str = '-v') -> str:
    """rerun's own print of the file: entity paths (-v), or the data too (-vvv)."""
    r = subprocess.run([RERUN, 'rrd', 'print', verbosity, str(path)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_the_browser_viewer_receives_the_run(served, tmp_path):
    """The web viewer page, loaded in Chromium, connects to the served run: the recording it
    holds (its own save, read back by the rerun CLI) has the swarm, the world map and the table."""
    if not CHROMIUM.is_file():
        pytest.skip('no /usr/bin/chromium: scripts/setup.sh installs Debian chromium when it '
                    'runs as root with apt-get; elsewhere install it to run this test')
    playwright = pytest.importorskip('playwright.sync_api')
    _, _, url = served
    outside: list[str] = []

    def only_loopback(route) -> None:
        if route.request.url.startswith('http://127.0.0.1:'):
            route.continue_()
        else:  # map tiles, fonts, telemetry: never off the machine
            outside.append(route.request.url)
            route.abort()

    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                                    args=CHROMIUM_ARGS)
        try:
            ctx = browser.new_context()
            ctx.route('**/*', only_loopback)
            page = ctx.new_page()
            page.goto(url + '&renderer=webgl')
            page.wait_for_function('window._handle !== undefined', timeout=120_000)
            assert not page.evaluate('window._handle.has_panicked()')
            # The viewer's recording grows as the proxy replays the run into it: read it back
            # until every entity has arrived (a size alone was reached before the swarm's
            # entities once, on a loaded host), with a deadline.
            got = tmp_path / 'from_browser.rrd'
            deadline = time.monotonic() + 120.0
            while True:
                data = page.evaluate(
                    '(() => { try { const a = window._handle.save_recording(); '
                    'let s = ""; for (let i = 0; i < a.length; i++) '
                    's += String.fromCharCode(a[i]); return btoa(s); } catch (e) '
                    '{ return ""; } })()')
                got.write_bytes(base64.b64decode(data))
                text = rrd_entities(got) if data else ''
                missing = [e for e in VIEWER_ENTITIES if f' - {e} ' not in text]
                if not missing or time.monotonic() > deadline:
                    break
                page.wait_for_timeout(1000)  # the viewer's next chunks, then look again
        finally:
            browser.close()
    assert not missing, missing


def test_the_mission_ends_cleanly_when_the_user_stops_serving(served):
    proc, out, _ = served
    proc.signal(signal.SIGINT)
    assert proc.wait_exit(60.0) == 0, proc.output()[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['agents_lost'] == [] and summary['steps'] == 200
    # the live bridge and the web viewer were the run's own processes, stopped with it
    assert (out / 'logs' / 'rerun_server.log').is_file()
    assert 'rerun_bridge ready' in (out / 'logs' / 'rerun_bridge.log').read_text()


def test_the_recording_carries_the_layout_and_the_map(served):
    _, out, _ = served
    text = rrd_entities(out / 'mission.rrd')
    for entity in ('/geo/uavs', '/geo/slick_outline', '/map/slick_outline', '/fleet/table',
                   '/plots/radio_components'):
        assert f' - {entity} ' in text, entity
    # The blueprint travels in the file: the named views, whatever viewer opens it.
    text = rrd_entities(out / 'mission.rrd', '-vvv')
    for view in ('Map (ENU metres)', 'World map', 'Agents', 'Coverage cost', 'Oil budget'):
        assert view in text, view


def test_gis_files_are_valid_rfc7946_and_where_the_uavs_flew(served):
    _, out, _ = served
    gis = out / 'gis'
    for name in ('slick_final', 'treated_area', 'dose_contours', 'tracks'):
        text = (gis / f'{name}.geojson').read_text()
        obj = geojson.loads(text)
        assert obj.is_valid, (name, obj.errors())
        assert rfc7946_problems(json.loads(text)) == [], name
    slick = json.loads((gis / 'slick_final.geojson').read_text())['features']
    assert slick, 'the paper slick is on the grid at the end'
    tracks = json.loads((gis / 'tracks.geojson').read_text())['features']
    assert [f['properties']['uav'] for f in tracks] == [0, 1, 2]
    # Each track starts where the bag says the UAV was: the geodesic distance from the origin
    # equals the map distance (a local tangent plane to well under a millimetre over metres).
    content = read_bag(out / 'bag', keep_fields=False)
    geod = Geod(ellps='WGS84')
    for f in tracks:
        series = content.agents[f['properties']['uav']]
        x, y = series.positions[0]
        lon, lat = f['geometry']['coordinates'][0]
        assert f['properties']['times'][0] == pytest.approx(series.times[0])
        az, _, dist = geod.inv(ORIGIN[1], ORIGIN[0], lon, lat)
        assert dist == pytest.approx(np.hypot(x, y), abs=2e-3)
        assert np.sin(np.radians(az)) * dist == pytest.approx(x, abs=0.02)  # east
    assert 'PROJCS' in (gis / 'dose.prj').read_text()


def layout_topics(node) -> set[str]:
    """Every topic a Foxglove layout names (topics keys, topicPath and plot values)."""
    out: set[str] = set()
    if isinstance(node, dict):
        for k, v in node.items():
            if k == 'topics' and isinstance(v, dict):
                out |= set(v)
            elif k in ('topicPath', 'value', 'followTopic') and isinstance(v, str):
                out.add(v.split('.', 1)[0])
            else:
                out |= layout_topics(v)
    elif isinstance(node, list):
        for v in node:
            out |= layout_topics(v)
    return out


def test_foxglove_file_holds_what_its_layout_shows(served, tmp_path):
    """foxglove.mcap, read by the mcap library: Foxglove's schemas, one scene and one table
    per status stamp, a fix per UAV and stamp; the last table is the bag's last statuses; and
    every topic the layout names is in the file or in the bag."""
    from mcap.reader import make_reader

    from swarm_tools.foxglove_export import export_foxglove, layout
    _, out, _ = served
    info = json.loads((out / 'run_info.json').read_text())
    path = export_foxglove(out / 'bag', tmp_path / 'foxglove.mcap', info)
    content = read_bag(out / 'bag', keep_fields=False)
    stamps = sorted({t for s in content.agents.values() for t in s.times})
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schema = {ch.topic: summary.schemas[ch.schema_id].name
                  for ch in summary.channels.values()}
        count = {summary.channels[c].topic: n
                 for c, n in summary.statistics.channel_message_counts.items()}
        last = None
        for _, channel, message in reader.iter_messages(topics=['/foxglove/agents']):
            last = json.loads(message.data)
    assert schema['/foxglove/swarm'] == 'foxglove.SceneUpdate'
    assert schema['/foxglove/density'] == 'foxglove.Grid'
    assert schema['/foxglove/geo'] == 'foxglove.GeoJSON'
    assert schema['/foxglove/fix'] == 'foxglove.LocationFix'
    assert count['/foxglove/swarm'] == count['/foxglove/agents'] == len(stamps)
    assert count['/foxglove/fix'] == 3 * len(stamps)
    for row in last['agents']:
        s = content.agents[row['uav']]
        assert (row['x'], row['y']) == pytest.approx(s.positions[-1])
    lay = json.loads((tmp_path / 'foxglove_layout.json').read_text())
    bag_topics = {*content.counts}
    assert layout_topics(lay) <= set(schema) | bag_topics, layout_topics(lay)
    # The layouts shipped in docs/ are this function's (regenerate them with it if not).
    for name, geo in (('layout.json', False), ('layout_geo.json', True)):
        shipped = json.loads((ROOT / 'docs' / 'foxglove' / name).read_text())
        assert shipped == json.loads(layout(geo).to_json()), name


def copy_with(bag: Path, out: Path, extra) -> Path:
    """A copy of the run folder's bag (params.yaml and key beside it) with extra messages
    (topic, raw bytes) appended after the last one: what a process on the domain recorded
    after the run's end."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from swarm_tools.bag_reader import open_bag
    out.mkdir()
    for name in ('params.yaml', 'auth.key', 'run_info.json'):
        if (bag.parent / name).is_file():
            (out / name).write_bytes((bag.parent / name).read_bytes())
    (out / 'params.yaml').write_text((bag.parent / 'params.yaml').read_text().replace(
        str(bag.parent / 'auth.key'), str(out / 'auth.key')))
    with open_bag(bag) as reader, Writer(out / 'bag', version=9,
                                         storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for c in reader.connections:
            conns[c.topic] = w.add_connection(
                c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                offered_qos_profiles=c.ext.offered_qos_profiles)
        last = 0
        for c, ts, raw in reader.messages():
            w.write(conns[c.topic], ts, raw)
            last = max(last, ts)
        for k, (topic, raw) in enumerate(extra):
            w.write(conns[topic], last + 1000 * (k + 1), raw)
    return out / 'bag'


def test_junk_and_replays_after_the_end_change_nothing_in_the_report(served, tmp_path):
    """An undecodable /clock, and the world's own sealed clock and metrics of t = 0 sent again,
    recorded after the end: the report and both exports read the same run, and count them."""
    from swarm_tools.bag_reader import open_bag
    from swarm_tools.foxglove_export import export_foxglove
    from swarm_tools.report import build_report
    from swarm_tools.rerun_export import export_rrd
    _, out, _ = served
    with open_bag(out / 'bag') as reader:
        first = {}
        for c, _, raw in reader.messages():
            first.setdefault(c.topic, bytes(raw))
    hostile = copy_with(out / 'bag', tmp_path / 'hostile', [
        ('/clock', b'\x00\x01\x00\x00junk'), ('/world/clock', first['/world/clock']),
        ('/world/metrics', first['/world/metrics'])])
    info = json.loads((out / 'run_info.json').read_text())
    clean = build_report(out / 'bag', tmp_path / 'clean', info, figures=False)
    got = build_report(hostile, tmp_path / 'hostile', info, figures=False)
    for key in ('sim_time_s', 'steps', 'final_coverage_cost', 'final_max_tracking_error_m',
                'agents_lost', 'dispersant'):
        assert got[key] == clean[key], key
    assert got['bag_skipped'] == {'/clock': 1, '/world/metrics': 1}
    # Both exports of the hostile bag hold what those of the clean bag hold: the junk and the
    # replays are skipped by the rules the report reads by. Foxglove's file read back by the
    # mcap library (messages per topic), Rerun's by its own CLI (rows per entity).
    for name, bag in (('clean', out / 'bag'), ('hostile', hostile)):
        export_rrd(bag, tmp_path / f'{name}.rrd', info)
        export_foxglove(bag, tmp_path / f'{name}.mcap', info)
    assert 'ERROR' not in rrd_entities(tmp_path / 'hostile.rrd')
    rows = {n: entity_rows(rrd_entities(tmp_path / f'{n}.rrd')) for n in ('clean', 'hostile')}
    assert rows['hostile'] == rows['clean'] and rows['clean'].get('/plots/coverage_cost', 0) > 0
    counts = {n: mcap_counts(tmp_path / f'{n}.mcap') for n in ('clean', 'hostile')}
    assert counts['hostile'] == counts['clean'] and sum(counts['clean'].values()) > 0


def entity_rows(printed: str) -> dict[str, int]:
    """Rows per entity of a recording, from `rerun rrd print -v` (its chunk lines), without
    the blueprint's entities (their ids are new at every export)."""
    out: dict[str, int] = {}
    for m in re.finditer(r'^Chunk\(\S+\) with (\d+) rows \([^)]*\) - (\S+) - ', printed, re.M):
        if not m.group(2).startswith(('/view', '/container', '/viewport', '/time_panel',
                                      '/__properties')):
            out[m.group(2)] = out.get(m.group(2), 0) + int(m.group(1))
    return out


def mcap_counts(path: Path) -> dict[str, int]:
    """Messages per topic of an MCAP file, read by the mcap library."""
    from mcap.reader import make_reader
    out: dict[str, int] = {}
    with open(path, 'rb') as fh:
        for _, channel, _ in make_reader(fh).iter_messages():
            out[channel.topic] = out.get(channel.topic, 0) + 1
    return out
