"""bench_sweep: issue 42's targets for the sweep engine, measured as a user runs study.sh.

- a 64-run reference study on the local cluster: the cores-busy fraction the study prints
  (its runs' CPU over wall time x worker threads; target >= 90 %);
- the same study's command again: what it recomputes (target nothing) and how long it takes;
- a 16-run study with one worker process SIGKILLed mid-run: rows that had landed before the
  kill are all still there, and the study completes with every row.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import psutil

from swarm_mission.launch import wait_for
from swarm_mission.sweep import read_rows

CONDITIONS = 'paper,no disturbance,drift x2,vehicle limits'


def _study(out: Path, seeds: int, duration: float) -> list[str]:
    root = Path(os.environ['SPILL_ROOT'])
    return ['bash', str(root / 'scripts' / 'study.sh'), '--seeds', str(seeds), '--duration',
            f'{duration:g}', '--agents', '4', '--controllers', 'smc,lloyd', '--conditions',
            CONDITIONS, '--no-progress', '--out', str(out)]


def _run(argv: list[str], log: Path) -> tuple[float, str]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    start = time.perf_counter()
    with log.open('w') as fh:
        subprocess.run(argv, env=env, stdout=fh, stderr=subprocess.STDOUT, check=True,
                       start_new_session=True)
    return time.perf_counter() - start, log.read_text()


def sweep_lines(work: Path) -> dict[str, float]:
    """Print the three lines; return their numbers."""
    out = work / 'sweep64'
    wall, text = _run(_study(out, 8, 40.0), work / 'sweep64.log')
    m = re.search(r'(\d+) run\(s\) computed \((\d+) failed\).*?([\d.]+) s, CPU ([\d.]+) s on '
                  r'(\d+) worker thread\(s\), cores busy (\d+)%', text)
    assert m, text[-2000:]
    busy = int(m.group(6)) / 100.0
    print(f'sweep, 64 reference runs (study.sh, paper_table1 N = 4, 40 s, local cluster of '
          f'{m.group(5)} workers): {m.group(1)} computed, {m.group(2)} failed, sweep '
          f'{float(m.group(3)):.1f} s of {wall:.1f} s in all, CPU {float(m.group(4)):.1f} s: '
          f'cores busy {busy:.0%} (target >= 90 %)', flush=True)
    again, text2 = _run(_study(out, 8, 40.0), work / 'sweep64-again.log')
    m2 = re.search(r'(\d+) run\(s\) computed .*?, (\d+) already there', text2)
    assert m2, text2[-2000:]
    print(f'sweep, the same command again: {m2.group(1)} computed, {m2.group(2)} already there, '
          f'{again:.1f} s (first run {wall:.1f} s): again / first {again / wall:.3f}x',
          flush=True)

    kill_out = work / 'sweep-kill'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    log = (work / 'sweep-kill.log').open('w')
    study = subprocess.Popen(_study(kill_out, 2, 40.0), env=env, stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
    rows_dir = kill_out / 'study_rows'
    try:
        # Kill once some rows have landed, so there is something to lose.
        assert wait_for(lambda: rows_dir.is_dir() and len(list(rows_dir.glob('*.parquet'))) >= 3
                        and next((kill_out / 'study_runs').glob('*/running'), None), 300)
        landed = {p.name: p.stat().st_mtime_ns for p in rows_dir.glob('*.parquet')}
        marker = next((kill_out / 'study_runs').glob('*/running'))
        pid = json.loads(marker.read_text())['pid']
        assert pid in {c.pid for c in psutil.Process(study.pid).children(recursive=True)}
        os.kill(pid, signal.SIGKILL)
        rc = study.wait(600)
    finally:
        if study.poll() is None:
            os.killpg(study.pid, signal.SIGKILL)
        log.close()
    rows = read_rows(rows_dir)
    kept = all(rows_dir.joinpath(n).stat().st_mtime_ns == t for n, t in landed.items())
    ok = sum(r['status'] == 'ok' for r in rows)
    print(f'sweep, 16 runs with a worker SIGKILLed mid-run (after {len(landed)} rows): exit '
          f'{rc}, {ok} of 16 rows ok, every landed row kept: {kept}', flush=True)
    return {'busy': busy, 'again_s': again, 'first_s': wall, 'kill_ok': ok, 'kept': kept}
