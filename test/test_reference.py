"""The in-process reference simulator on the paper scenario: 10 agents, 90 s of the 312, figures."""
import json

import numpy as np
import pytest

from figure_checks import assert_drawn

from swarm_mission.reference import run_reference
from swarm_mission.reference_cli import write_outputs
from swarm_mission.scenario import load_scenario


@pytest.mark.slow  # a mission in the reference simulator
def test_paper_scenario_converges_and_writes_the_run_folder(tmp_path):
    # 90 s of the paper's 312 (the suite's time budget; the mission script flies all of it):
    # the swarm converges within 30 s, so the last third is steady state.
    sc = load_scenario('paper_table1', {'sim_world': {'duration': 90.0}})
    rec = run_reference(sc)
    assert len(rec.times) == 4500
    tol = sc.agent.tolerance
    final = np.array(rec.errors[-1])
    assert np.all(final < tol), final
    # Every agent's error stays under tolerance for the whole last third of the mission.
    errs = np.array(rec.errors)
    assert np.all(errs[len(errs) * 2 // 3:] < tol)
    # The swarm ends on the slick: the mean agent position is within a metre of the slick centre.
    last = rec.snapshots[-1]
    d = last.field.data
    g = last.field.grid
    xs, ys = np.meshgrid(g.x_centres(), g.y_centres())
    centre = np.array([(d * xs).sum(), (d * ys).sum()]) / d.sum()
    assert np.hypot(*(rec.final_positions.mean(axis=0) - centre)) < 1.0
    data = write_outputs(rec, sc, tmp_path)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    for key in ('scenario', 'agents', 'controller', 'mode', 'seed', 'sim_time_s', 'wall_time_s',
                'real_time_factor', 'steps', 'converged_at_s', 'spray_started_at_s',
                'final_coverage_cost', 'final_max_tracking_error_m', 'dispersant', 'agents_lost'):
        assert key in summary
    assert summary['converged_at_s'] is not None and summary['converged_at_s'] < 60
    assert data['final_max_tracking_error_m'] < tol
    rows = (tmp_path / 'metrics.csv').read_text().splitlines()
    assert len(rows) == 1 + 901  # 10 Hz metrics over 90 s, and the state at the end
    for name in ('fig3_snapshots', 'fig4_centroids', 'fig5_tracking_errors', 'fig6_coverage_cost',
                 'fig7_actuation'):
        png = tmp_path / 'figures' / f'{name}.png'
        assert_drawn(png)
