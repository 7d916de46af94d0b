"""report.html: one self-contained page per run that a responder reads in a minute. Pure.

What was flown, the outcome, the swarm beside each aircraft baseline with the same quantities,
and the run's figures embedded (base64 PNG): no network, no other file. Every number is the
summary.json value named by its cell's `data-key` (a dotted path), printed to 4 significant
digits, so a reader (or a test) can check the page against the JSON. A run whose folder or bag
is short is marked incomplete, naming what is missing.
"""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any, Sequence

FIGURES = (('cleaning.png', 'Treatment of the spill: oil not dispersed, swarm against the '
                            'aircraft sorties, and the oil left at the end'),
           ('oil_budget.png', 'Oil budget by fate (OpenOil), swarm and aircraft sorties'),
           ('dose_map.png', 'Where the dispersant landed, over the final slick'),
           ('fig3_snapshots.png', 'The partition the covering UAVs flew, at four instants'),
           ('sensing.png', 'What the swarm knew of the oil'),
           ('fig6_coverage_cost.png', 'Coverage cost'),
           ('fig5_tracking_errors.png', 'Tracking errors'),
           ('fig4_centroids.png', 'Cell centroids'),
           ('fig7_actuation.png', 'Actuation regions at the end'),
           ('locator.png', 'Where: the workspace on the coast (GSHHG landmask)'))

STYLE = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em auto;max-width:70em;color:#222}
h1{font-size:1.5em;margin-bottom:.2em} h2{font-size:1.15em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5em 0} td,th{border:1px solid #ccc;padding:.25em .6em;
text-align:left} th{background:#f3f3f3} td.num{text-align:right;font-variant-numeric:tabular-nums}
.incomplete{background:#fff3cd;border:1px solid #d39e00;padding:.6em;margin:.8em 0}
figure{margin:1em 0} figure img{max-width:100%} figcaption{color:#555}
"""


def get(data: dict[str, Any], key: str) -> Any:
    """The value at a dotted key of summary.json (None where any part is missing)."""
    v: Any = data
    for part in key.split('.'):
        if not isinstance(v, dict) or part not in v:
            return None
        v = v[part]
    return v


def number(v: Any) -> str:
    """A value as the page prints it: 4 significant digits, integers whole, '-' for none."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '-'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f'{v:.4g}'
    return html.escape(str(v))


def _cell(data: dict[str, Any], key: str | None, unit: str = '') -> str:
    if key is None:
        return '<td>-</td>'
    v = get(data, key)
    shown = number(v)
    if v is not None and unit and shown != '-':
        shown += f' {unit}'
    return f'<td class="num" data-key="{html.escape(key)}">{shown}</td>'


def _rows(data: dict[str, Any], rows: Sequence[tuple[str, str | None, str]]) -> str:
    return ''.join(f'<tr><th>{html.escape(label)}</th>{_cell(data, key, unit)}</tr>'
                   for label, key, unit in rows if key is None or get(data, key) is not None)


def _flown(data: dict[str, Any], info: dict[str, Any]) -> str:
    spill = info.get('spill') or {}
    geo = info.get('geo_reference') or {}
    items = [('scenario', html.escape(str(data.get('scenario', '')))),
             ('spill source', html.escape(str(spill.get('source', '')))),
             ('controller', html.escape(str(data.get('controller', '')))),
             ('mode', html.escape(str(data.get('mode', '')))),
             ('knowledge', html.escape(str(info.get('knowledge', 'oracle'))))]
    if spill.get('source') == 'openoil' and spill.get('oil_type'):
        items.append(('oil', html.escape(str(spill['oil_type']))))
    forcing = spill.get('forcing_files') or ''
    items.append(('forcing', html.escape(forcing) if forcing else
                  f"constant wind {number_list(spill.get('wind'))} m/s, current "
                  f"{number_list(spill.get('current'))} m/s (map frame)"))
    if geo:
        items.append(('place', f"{float(geo['lat']):.5f}&deg; N, {float(geo['lon']):.5f}&deg; E "
                               '(the map origin)'))
    out = ''.join(f'<tr><th>{k}</th><td>{v}</td></tr>' for k, v in items)
    out += _rows(data, [('UAVs', 'agents', ''), ('seed', 'seed', ''),
                        ('simulated', 'sim_time_s', 's'), ('steps', 'steps', '')])
    return f'<table>{out}</table>'


def number_list(v: Any) -> str:
    if not isinstance(v, (list, tuple)):
        return '-'
    return '[' + ', '.join(f'{float(x):.3g}' for x in v) + ']'


def _outcome(data: dict[str, Any]) -> str:
    c = data.get('cleaning') or {}
    rows = [('oil released', 'cleaning.released_m3', 'm³'),
            ('oil dispersed', 'cleaning.dispersed_m3', 'm³'),
            ('dispersant sprayed', 'dispersant.sprayed_m3', 'm³'),
            ('dispersant on oil', 'dispersant.on_oil_m3', 'm³'),
            ('dispersant off oil', 'dispersant.off_oil_m3', 'm³'),
            ('dispersant useful', 'dispersant.useful_m3', 'm³'),
            ('share of dispersant wasted', 'dispersant.wasted_fraction', ''),
            ('time to 50 % dispersed', 'cleaning.time_to_50_s', 's'),
            ('time to 90 % dispersed', 'cleaning.time_to_90_s', 's'),
            ('refills', 'cleaning.refills', ''),
            ('spraying started at', 'spray_started_at_s', 's'),
            ('converged at', 'converged_at_s', 's'),
            ('safety filter interventions', 'safety_filter.interventions', ''),
            ('separation violations', 'separation_violations', '')]
    body = _rows(data, rows)
    lost = data.get('agents_lost') or []
    body += (f'<tr><th>UAVs lost</th><td class="num" data-key="agents_lost.count">{len(lost)}'
             f"{' (' + ', '.join(map(str, lost)) + ')' if lost else ''}</td></tr>")
    if c.get('removal') and c.get('released_m3'):
        share = c['dispersed_m3'] / c['released_m3']
        for frac, key in ((0.5, 'time_to_50_s'), (0.9, 'time_to_90_s')):
            if c.get(key) is None:
                body += (f'<tr><th>{100 * frac:.0f} % not reached</th><td>'
                         f'{100 * share:.1f} % of the release dispersed at the end</td></tr>')
    return f'<table>{body}</table>'


def _side_by_side(data: dict[str, Any]) -> str:
    """The swarm beside each aircraft, one quantity per row."""
    cols = [('UAV swarm', 'dispersant', 'cleaning'),
            ('aircraft, same volume', 'aircraft_same_volume', None),
            ('aircraft, full-hopper sorties', None, 'aircraft_sorties')]
    if data.get('aircraft_same_volume_on_forecast'):
        cols.insert(2, ('aircraft, same volume, aimed at the forecast',
                        'aircraft_same_volume_on_forecast', None))
    quantities = [('dispersant used', 'sprayed_m3', 'dispersant_used_m3', 'm³'),
                  ('dispersant on oil', 'on_oil_m3', None, 'm³'),
                  ('dispersant off oil', 'off_oil_m3', None, 'm³'),
                  ('share of dispersant wasted', 'wasted_fraction', None, ''),
                  ('oil dispersed', None, 'dispersed_m3', 'm³'),
                  ('time to 50 % dispersed', None, 'time_to_50_s', 's'),
                  ('time to 90 % dispersed', None, 'time_to_90_s', 's'),
                  ('dispersant per m³ dispersed', None, 'dispersant_per_dispersed', ''),
                  ('sorties', None, 'sorties', '')]
    head = '<tr><th></th>' + ''.join(f'<th>{html.escape(n)}</th>' for n, _, _ in cols) + '</tr>'
    body = ''
    for label, dkey, ckey, unit in quantities:
        cells = []
        for _, dsec, csec in cols:
            key = None
            if dkey and dsec and get(data, f'{dsec}.{dkey}') is not None:
                key = f'{dsec}.{dkey}'
            elif ckey and csec and get(data, f'{csec}.{ckey}') is not None:
                key = f'{csec}.{ckey}'
            cells.append(_cell(data, key, unit))
        if any('data-key' in c for c in cells):
            body += f'<tr><th>{html.escape(label)}</th>{"".join(cells)}</tr>'
    notes = ''
    for name, dsec, csec in cols[1:]:
        what = get(data, f'{dsec or csec}.what')
        if what:
            notes += f'<li><b>{html.escape(name)}</b>: {html.escape(str(what))}</li>'
    return f'<table>{head}{body}</table><ul>{notes}</ul>'


def _figures(folder: Path) -> str:
    out = []
    for name, caption in FIGURES:
        p = folder / 'figures' / name
        if p.is_file():
            b64 = base64.b64encode(p.read_bytes()).decode()
            out.append(f'<figure id="{name[:-4]}"><img alt="{html.escape(caption)}" '
                       f'src="data:image/png;base64,{b64}"><figcaption>{html.escape(caption)}'
                       '</figcaption></figure>')
    if not out:
        return ('<p>No figures in this folder (the mission ran with <code>--figures off</code>):'
                ' <code>scripts/report.sh RUN_DIR</code> draws them and rewrites this page.</p>')
    return ''.join(out)


def report_html(folder: Path, data: dict[str, Any], info: dict[str, Any],
                problems: Sequence[str] = ()) -> str:
    """The page's HTML."""
    title = f"Run report: {data.get('scenario', folder.name)}"
    warn = ''
    if problems:
        warn = ('<div class="incomplete" id="incomplete"><b>Incomplete run.</b> This page shows '
                'what is there:<ul>' + ''.join(f'<li>{html.escape(p)}</li>' for p in problems)
                + '</ul></div>')
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>'
            f'{html.escape(title)}</title><style>{STYLE}</style></head><body>'
            f'<h1>{html.escape(title)}</h1><p>{html.escape(str(folder))}</p>{warn}'
            f'<h2>What was flown</h2>{_flown(data, info)}'
            f'<h2>Outcome</h2>{_outcome(data)}'
            f'<h2>The swarm against the aircraft</h2>{_side_by_side(data)}'
            f'<h2>Figures</h2>{_figures(folder)}</body></html>\n')


def write_report_html(folder: Path, data: dict[str, Any], info: dict[str, Any],
                      problems: Sequence[str] = ()) -> Path:
    """folder/report.html (written aside and renamed)."""
    path = folder / 'report.html'
    tmp = folder / '.report.html.tmp'
    tmp.write_text(report_html(folder, data, info, problems))
    tmp.replace(path)
    return path


def locator_figure(geo: dict[str, Any], workspace: Sequence[float], path: Path,
                   span_deg: float = 0.6) -> None:
    """The workspace's outline in latitude and longitude over GSHHG land (roaring-landmask,
    offline), span_deg around the map origin: where the run was."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from roaring_landmask import RoaringLandmask
    from swarm_tools.gis import Coordinates
    lat0, lon0 = float(geo['lat']), float(geo['lon'])
    half = 0.5 * span_deg
    lon, lat = np.meshgrid(np.linspace(lon0 - half, lon0 + half, 240),
                           np.linspace(lat0 - half * 0.8, lat0 + half * 0.8, 200))
    land = RoaringLandmask.new().contains_many(lon.ravel(), lat.ravel()).reshape(lon.shape)
    ws = np.asarray(workspace, float).reshape(-1, 2)
    ll = Coordinates(geo).lat_lon(np.vstack([ws, ws[:1]]))
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.pcolormesh(lon, lat, land, cmap='Greys', vmin=0, vmax=2.5, shading='auto')
    ax.plot(ll[:, 1], ll[:, 0], 'r-', lw=1.5, label='workspace')
    ax.plot([lon0], [lat0], 'k+', ms=10, label='map origin')
    ax.set_xlabel('longitude [deg]')
    ax.set_ylabel('latitude [deg]')
    ax.set_aspect(1.0 / max(0.1, math.cos(math.radians(lat0))))
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
