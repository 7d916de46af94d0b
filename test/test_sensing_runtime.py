"""Sensing runs over DDS: the agents fly on a forecast and their own sensors, never the truth,
and lockstep equals the in-process reference to the bit, the beliefs' scores included."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from missions import odom_trajectories, run_mission
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from swarm_tools.bag_reader import read_bag
from swarm_tools.run_folder import read_metrics_csv

pytestmark = pytest.mark.integration

ON_SLICK = [4.0, 3.0, 8.0, 7.0]  # [m] inside the paper slick


def _sets(sets: dict) -> list[str]:
    return [a for k, v in sets.items() for a in ('--set', f'{k}={v}')]


@pytest.mark.parametrize('knowledge,extra', [
    # The forecast, with removal (the paper scenario's), the spray phase from 1 s and the nozzle
    # on what the sensor sees.
    ('forecast', {'nozzle_threshold': 0.5}),
    # No forecast: a flat prior, a radio range on tiles and a lossy radio, so the samples shared
    # in the beacons are range-limited and lost like them.
    ('none', {'radio_range': 8.0, 'radio_drop_fraction': 0.2})])
def test_a_sensing_mission_over_dds_equals_the_reference_to_the_bit(procs, tmp_path, knowledge,
                                                                     extra):
    out = tmp_path / knowledge
    sets = {'knowledge': knowledge, 'spray_deadline': 1.0, 'initial_box': ON_SLICK,
            'belief_period': 1.0, **extra}
    rerun = ('--rerun', 'save') if knowledge == 'forecast' else ()
    run_mission(procs, out, '--agents', '4', '--duration', '3.0', '--seed', '7', *rerun,
                *_sets(sets))
    mission = {k: v for k, v in extra.items() if k == 'radio_range'}
    agent = {k: v for k, v in extra.items() if k != 'radio_range'}
    sc = load_scenario('paper_table1', {
        '/**': {'agents': 4, 'knowledge': knowledge, **mission},
        'sim_world': {'duration': 3.0, 'seed': 7, 'initial_box': ON_SLICK},
        '/**/uav_agent': {'spray_deadline': 1.0, 'belief_period': 1.0, **agent}})
    rec = run_reference(sc)
    ref = np.array(rec.positions)
    got = odom_trajectories(out / 'bag')
    for i in range(4):
        np.testing.assert_array_equal(got[i][:150, 1:], ref[:, i, :])
    # The reference's agents never see the truth; the same trajectories say the nodes' do not.
    oracle = run_reference(load_scenario('paper_table1', {
        '/**': {'agents': 4, **mission}, 'sim_world': {'duration': 3.0, 'seed': 7,
                                                       'initial_box': ON_SLICK},
        '/**/uav_agent': {'spray_deadline': 1.0, 'belief_period': 1.0, **agent}}))
    assert np.max(np.abs(np.array(oracle.positions) - ref)) > 1e-3
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['sensing'] == rec.sensing  # scored from the bag = scored in process
    assert [row[0] for row in summary['sensing']['belief_series']] == [0.0, 1.0, 2.0]
    assert 0.0 < summary['sensing']['belief_iou'] <= 1.0
    rows = read_metrics_csv(out / 'metrics.csv')  # the newest belief scores at each row
    series = {t: (iou, rmse) for t, iou, rmse in summary['sensing']['belief_series']}
    for row in rows:
        held = max(t for t in series if t <= row['t'] + 1e-9)
        assert (row['belief_iou'], row['belief_rmse_m']) == pytest.approx(series[held],
                                                                          rel=1e-12)
    c = read_bag(out / 'bag')
    for i in range(4):  # a sample per radio step (10 Hz for 3 s; a copy sent again is booked
        # once), a belief per second
        assert sorted(t for t, j, _, _ in c.samples if j == i) == \
            pytest.approx([k / 10 for k in range(30)], abs=1e-12)
        assert sorted(c.beliefs[i]) == [0.0, 1.0, 2.0]
    assert c.counts.get('/spill/forecast') == 4  # a frame per density period, 0 to 3 s
    dose = summary['dispersant']
    assert dose['sprayed_m3'] > 0.0
    if 'nozzle_threshold' in extra:
        # Sprayed only where the sensor saw oil thicker than the threshold: all on oil.
        assert dose['on_oil_m3'] == pytest.approx(dose['sprayed_m3'], rel=1e-12)
    if rerun:  # the belief beside the truth, the forecast's outline, each UAV's footprint
        exe = str(Path(sys.executable).parent / 'rerun')
        r = subprocess.run([exe, 'rrd', 'print', str(out / 'mission.rrd')], capture_output=True,
                           text=True, timeout=120)
        for entity in ('/map/density', '/map/belief', '/map/forecast_outline',
                       '/map/belief_outlines', '/map/footprints'):
            assert entity in r.stdout, entity
