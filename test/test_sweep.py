"""The sweep engine (issue 42): ensembles, Parquet rows, keys, refusals, and real Dask clusters.

The cluster tests start Dask's own `dask scheduler` and `dask worker` commands on loopback (as
a user would on a cluster) and the study scripts as a user runs them.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
from pathlib import Path

import numpy as np
import psutil
import pytest

from rosproc import wait_until
from swarm_common.errors import ConfigError
from swarm_mission.cli_args import SECTION_OF
from swarm_mission.ensemble import draw_member, member_seed, parse_ensemble
from swarm_mission.scenario import load_scenario
from swarm_mission.sweep import (ENGINE_COLUMNS, Run, plan, read_rows, read_table, run_key,
                                 scenario_values, with_members, write_row)

ROOT = Path(__file__).resolve().parents[1]
HERE = Path('/tmp/scenario.yaml')
VALUES = {'wind': [3.0, -1.0], 'source_volumes': [10.0], 'forecast_drift_error': 0.3,
          'forcing_files': '', 'agents': 10}


def spec(block):
    return parse_ensemble(block, SECTION_OF, VALUES, HERE)


# --- ensemble draws ---------------------------------------------------------------------------

@pytest.mark.unit
def test_member_is_reproducible_from_its_seed_and_members_differ():
    s = spec({'wind': {'normal': [1.0, 0.5]}, 'source_volumes': {'lognormal': 0.3},
              'forecast_drift_error': {'uniform': [0.0, 0.5]}})
    a = draw_member(s, VALUES, member_seed('lehr', 3), 3)
    b = draw_member(s, VALUES, member_seed('lehr', 3), 3)
    c = draw_member(s, VALUES, member_seed('lehr', 4), 4)
    assert a == b
    assert a['spill_model']['wind'] != c['spill_model']['wind']
    assert member_seed('lehr', 3) != member_seed('lehr', 3, base=1)
    assert member_seed('lehr', 3) != member_seed('paper', 3)


@pytest.mark.unit
def test_draws_follow_their_distributions():
    """4000 members: the sample moments of each perturbation against the distribution's own
    (normal: mean and sd; log-normal: sd of the log ratio; uniform: bounds and mean)."""
    s = spec({'wind': {'normal': [1.0, 0.5]}, 'source_volumes': {'lognormal': 0.3},
              'forecast_drift_error': {'uniform': [0.1, 0.5]}})
    draws = [draw_member(s, VALUES, member_seed('x', m), m)['spill_model'] for m in range(4000)]
    wind = np.array([d['wind'] for d in draws])
    np.testing.assert_allclose(wind.mean(axis=0), [3.0, -1.0], atol=0.05)
    np.testing.assert_allclose(wind.std(axis=0), [1.0, 0.5], rtol=0.05)
    logr = np.log(np.array([d['source_volumes'][0] for d in draws]) / 10.0)
    assert abs(logr.mean()) < 0.02 and abs(logr.std() - 0.3) < 0.015
    u = np.array([d['forecast_drift_error'] for d in draws])
    assert u.min() >= 0.1 and u.max() <= 0.5 and abs(u.mean() - 0.3) < 0.01


@pytest.mark.unit
def test_clipping_integers_and_files(tmp_path):
    for name in ('b.nc', 'a.nc', 'c.nc'):
        (tmp_path / name).write_text('')
    s = parse_ensemble({'forecast_drift_error': {'normal': 5.0, 'min': 0.0, 'max': 0.4},
                        'agents': {'uniform': [3, 7]},
                        'forcing_files': {'files': '*.nc'}}, SECTION_OF, VALUES,
                       tmp_path / 'scenario.yaml')
    got = [draw_member(s, VALUES, member_seed('x', m), m) for m in range(6)]
    errs = [g['spill_model']['forecast_drift_error'] for g in got]
    assert all(0.0 <= e <= 0.4 for e in errs) and {0.0, 0.4} & set(errs)
    assert all(isinstance(g['/**']['agents'], int) and 3 <= g['/**']['agents'] <= 7 for g in got)
    assert [Path(g['spill_model']['forcing_files']).name for g in got] == \
        ['a.nc', 'b.nc', 'c.nc'] * 2


@pytest.mark.unit
@pytest.mark.parametrize('block, words', [
    ({'wnd': {'normal': 1.0}}, "unknown parameter 'wnd'"),
    ({'wind': {'normal': 1.0, 'uniform': [0, 1]}}, 'exactly one of'),
    ({'wind': {'normal': [1.0, 2.0, 3.0]}}, 'one per component'),
    ({'wind': {'normal': -1.0}}, 'sd >= 0'),
    ({'forecast_drift_error': {'uniform': [0.5, 0.1]}}, 'lo <= hi'),
    ({'forcing_files': {'files': '/nonexistent/*.nc'}}, 'no file matches'),
    ({'wind': {'files': '*.nc'}}, 'files needs a glob'),
    ({}, 'non-empty mapping'),
])
def test_bad_ensemble_block_is_refused_naming_it(block, words):
    with pytest.raises(ConfigError, match=words.replace('(', r'\(').replace(')', r'\)')):
        spec(block)


# --- rows and keys ----------------------------------------------------------------------------

@pytest.mark.unit
def test_rows_round_trip_through_parquet(tmp_path):
    a = {'key': 'k1', 'status': 'ok', 'seed': 3, 'x': 0.1, 'none': None, 'flag': True,
         'series': [1.0, 2.5], 'name': 'paper', 'big': 2 ** 62}
    b = dict(a, key='k2', none=7.25, seed=4)
    write_row(tmp_path, a)
    write_row(tmp_path, b)
    rows = {r['key']: r for r in read_rows(tmp_path)}
    assert rows['k1'] == a and rows['k2'] == b
    assert [r['key'] for r in read_rows(tmp_path, ['k2'])] == ['k2']
    t = read_table(tmp_path)  # a null in one row and a number in another: one float column
    assert t.num_rows == 2 and sorted(t.column('none').to_pylist(), key=str) == [7.25, None]
    assert not list(tmp_path.glob('.*.tmp'))


@pytest.mark.unit
def test_key_follows_the_resolved_scenario_labels_and_version():
    r = Run('swarm_mission.radio_study:radio_row', 'paper_table1',
            {'sim_world': {'duration': 2.0}}, {'loss': 'none'})
    sc = load_scenario(r.scenario, r.overrides)
    k = run_key(r, sc, 'v1')
    assert k == run_key(r, load_scenario(r.scenario, r.overrides), 'v1')
    assert k != run_key(r, sc, 'v2')
    assert k != run_key(Run(r.task, r.scenario, r.overrides, {'loss': 'other'}), sc, 'v1')
    r3 = Run(r.task, r.scenario, {'sim_world': {'duration': 3.0}}, r.labels)
    assert k != run_key(r3, load_scenario(r3.scenario, r3.overrides), 'v1')


@pytest.mark.unit
def test_members_are_drawn_about_the_runs_own_scenario():
    base = Run('swarm_mission.study:reference_row', 'lehr1984_realistic',
               {'spill_model': {'wind': [10.0, 0.0]}}, {'condition': 'x'})
    members = with_members([base], 200)
    assert [m.labels['member'] for m in members] == list(range(200))
    wind = np.array([m.overrides['spill_model']['wind'] for m in members])
    assert abs(wind[:, 0].mean() - 10.0) < 0.25  # about the run's 10 m/s, not the scenario's
    sc = load_scenario('lehr1984_realistic')
    from swarm_mission.scenario import ENSEMBLE_KEY
    s = parse_ensemble(sc.raw[ENSEMBLE_KEY], SECTION_OF, scenario_values(
        load_scenario(base.scenario, base.overrides)), sc.path)
    m7 = members[7]
    drawn = draw_member(s, scenario_values(load_scenario(base.scenario, base.overrides)),
                        m7.labels['member_seed'], 7)
    assert all(m7.overrides['spill_model'][k] == v for k, v in drawn['spill_model'].items())


@pytest.mark.unit
def test_bad_sweeps_are_refused_before_anything_runs(tmp_path):
    run = Run('swarm_mission.study:reference_row', 'paper_table1', {}, {'c': 1})
    with pytest.raises(ConfigError, match='empty ensemble'):
        plan('t', [run], tmp_path, members=0)
    with pytest.raises(ConfigError, match="gives no 'ensemble:' block"):
        plan('t', [run], tmp_path, members=2)
    with pytest.raises(ConfigError, match='no runs'):
        plan('t', [], tmp_path)
    with pytest.raises(ConfigError, match="run study=t, c=1: .*'tolerance' = -5.0"):
        plan('t', [Run(run.task, run.scenario, {'/**/uav_agent': {'tolerance': -5.0}},
                       {'c': 1})], tmp_path)
    with pytest.raises(ConfigError, match='no task'):
        plan('t', [Run('swarm_mission.study:nothing', 'paper_table1')], tmp_path)
    assert not any(tmp_path.iterdir())


# --- real clusters ----------------------------------------------------------------------------

def script(name: str) -> list[str]:
    return ['bash', str(ROOT / 'scripts' / name)]


def results(rows: list[dict]) -> dict[str, dict]:
    """Each row's results without what the engine measured (times, worker, version)."""
    return {r['key']: {k: v for k, v in r.items() if k not in ENGINE_COLUMNS and
                       not k.endswith('wall_s')} for r in rows}


@pytest.fixture(scope='module')
def cluster(tmp_path_factory, request):
    """`dask scheduler` and two `dask worker`s (one process, one thread each) on loopback."""
    from rosproc import ProcessSet
    from conftest import _claim_domain
    domain, lock = _claim_domain()
    work = tmp_path_factory.mktemp('dask')
    ps = ProcessSet(domain, work)
    sched_file = work / 'scheduler.json'
    dask = str(Path(os.environ.get('VIRTUAL_ENV', ROOT / '.venv')) / 'bin' / 'dask')
    ps.spawn([dask, 'scheduler', '--host', '127.0.0.1', '--port', '0',
              '--dashboard-address', '127.0.0.1:0', '--scheduler-file', str(sched_file)],
             'scheduler')
    wait_until(lambda: sched_file.is_file() and sched_file.stat().st_size, 30,
               'the scheduler file')
    address = json.loads(sched_file.read_text())['address']
    workers = [ps.spawn([dask, 'worker', address, '--nthreads', '1', '--nworkers', '1',
                         '--host', '127.0.0.1', '--no-dashboard', '--memory-limit', '0'],
                        f'worker-{i}') for i in range(2)]
    from distributed import Client
    with Client(address, timeout=30) as c:
        c.wait_for_workers(2, timeout=60)
    yield {'address': address, 'procs': ps, 'workers': workers}
    # SIGTERM to the `dask worker` alone closes its nanny and worker at once; SIGINT to the
    # whole group (stop_all) makes the nanny wait out its worker for seconds.
    for w in workers:
        w.popen.terminate()
    for w in workers:
        wait_until(lambda: w.popen.poll() is not None, 15, f'{w.name} to close on SIGTERM')
    problems = ps.stop_all()
    lock.close()
    if problems:
        pytest.fail('teardown: ' + '; '.join(problems))


def run_script(argv: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout)


# 4 runs of 3 s: 2 controllers x 2 seeds of the paper scenario.
SMALL = ['study.sh', '--seeds', '2', '--duration', '3', '--agents', '4', '--controllers',
         'smc,lloyd', '--conditions', 'paper', '--no-progress']


@pytest.mark.integration
def test_cluster_rows_equal_local_rows_and_a_rerun_computes_nothing(cluster, tmp_path):
    # The same sweep run locally: planned and executed in this process, task by task, by the
    # very function the workers run (no Dask at all).
    from swarm_mission.study import runs as study_runs
    from swarm_mission.sweep import execute
    local = plan('study', study_runs('paper_table1', ['paper'], ['smc', 'lloyd'], [1, 2], 3.0, 4,
                                     'reference', {}), tmp_path / 'local')
    a = [execute(r.as_dict(), k, str(tmp_path / 'local' / 'runs'), local.version)
         for r, k in zip(local.runs, local.keys)]
    remote = run_script(script(SMALL[0]) + SMALL[1:] + ['--out', str(tmp_path / 'remote'),
                                                        '--scheduler', cluster['address']])
    assert remote.returncode == 0, remote.stderr
    assert cluster['address'] in remote.stdout
    b = read_rows(tmp_path / 'remote' / 'study_rows')
    assert len(a) == 4 and all(r['status'] == 'ok' for r in a + b)
    # The Parquet round trip is part of what must be equal: compare the local rows as read back.
    for row in a:
        write_row(tmp_path / 'local' / 'rows', row)
    a = read_rows(tmp_path / 'local' / 'rows')
    assert results(a) == results(b)  # every value to the bit
    workers = {r['worker'] for r in b}
    assert len(workers) == 2  # both of the cluster's workers ran some
    # The markdown table is made from the Parquet rows; report.sh --study remakes it.
    table = tmp_path / 'remote' / 'study.md'
    first = table.read_text()
    table.unlink()
    rep = run_script(script('report.sh') + ['--study', str(tmp_path / 'remote')])
    assert rep.returncode == 0, rep.stderr
    assert table.read_text() == first
    # The same command again: every row is there, nothing is computed, no cluster is asked.
    rows_dir = tmp_path / 'remote' / 'study_rows'
    before = {p.name: p.stat().st_mtime_ns for p in rows_dir.iterdir()}
    again = run_script(script(SMALL[0]) + SMALL[1:] + ['--out', str(tmp_path / 'remote'),
                                                       '--scheduler', 'tcp://127.0.0.1:9'])
    assert again.returncode == 0, again.stderr
    assert '0 run(s) computed (0 failed), 4 already there' in again.stdout
    after = {p.name: p.stat().st_mtime_ns for p in rows_dir.iterdir()}
    assert after == before


@pytest.mark.integration
def test_worker_killed_mid_run_loses_only_that_run(procs, tmp_path):
    """SIGKILL a worker process of the study's own LocalCluster (the default) while it flies a
    run: its nanny starts a new one, the run is given to a worker again and the study ends
    with every row."""
    out = tmp_path / 'study'
    argv = script('study.sh') + ['--seeds', '1', '--duration', '30', '--agents', '4',
                                 '--controllers', 'smc,lloyd', '--conditions', 'paper',
                                 '--no-progress', '--out', str(out)]
    study = procs.spawn(argv, 'study')
    running = wait_until(lambda: next((out / 'study_runs').glob('*/running'), None)
                         if (out / 'study_runs').is_dir() else None, 120, 'a run in progress')
    key = running.parent.name
    pid = json.loads(running.read_text())['pid']
    ours = {c.pid for c in psutil.Process(study.popen.pid).children(recursive=True)}
    assert pid in ours  # a worker process of this test's study, nothing else
    os.kill(pid, signal.SIGKILL)
    assert wait_until(lambda: study.popen.poll() is not None, 240, 'the study to end') is not None
    assert study.popen.returncode == 0, study.output()
    rows = read_rows(out / 'study_rows')
    assert len(rows) == 2 and all(r['status'] == 'ok' for r in rows), rows
    killed = next(r for r in rows if r['key'] == key)
    assert killed['worker'].split(':')[-1] != str(pid)


@pytest.mark.integration
def test_bad_sweeps_are_refused_by_the_scripts_before_any_run(tmp_path):
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    cases = [
        (['--set', 'tolerence=0.1'], "unknown parameter 'tolerence'"),
        (['--ensemble', '0'], 'empty ensemble'),
        (['--ensemble', '3'], "gives no 'ensemble:' block"),
        (['--scheduler', f'tcp://127.0.0.1:{port}', '--scheduler-timeout', '2'],
         'no Dask scheduler answered in 2 s'),
    ]
    for extra, words in cases:
        out = tmp_path / extra[0].strip('-')
        done = run_script(script('study.sh') + ['--seeds', '1', '--duration', '5', '--out',
                                               str(out), '--no-progress'] + extra, 120)
        assert done.returncode == 2, (extra, done.stdout, done.stderr)
        assert words in done.stderr, (extra, done.stderr)
        assert not (out / 'study_rows').exists()
