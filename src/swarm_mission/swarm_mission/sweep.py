"""sweep: the engine under every study script; a study is a table of runs on dask.distributed.

A study module (study.py, radio_study.py, ...) lists its runs as `Run`s: a scenario, its
overrides, the labels that name the run (condition, controller, seed, ...) and the task, a
`module:function` that turns one resolved scenario into one row. The engine
- expands each run into `--ensemble N` members (ensemble.py) and resolves every scenario on the
  client, so a bad sweep is refused before anything starts;
- keys each run by a hash of its resolved scenario, task, runtime and the code's version;
- skips the keys whose rows the study folder already has, and submits the rest to a
  `LocalCluster` (one single-threaded worker process per core) or to `--scheduler ADDRESS`;
- writes each row the moment its run finishes, as one Parquet file (`<name>_rows/<key>.parquet`,
  written aside and renamed, so a killed study leaves only whole rows), with the run's folder
  beside it (`<name>_runs/<key>/`);
- draws a live bar (done, failed, running, time left) and prints Dask's dashboard link;
- renders the study's table and figures from the Parquet rows (`render(rows, meta, out)`), as
  `scripts/report.sh --study DIR` does again later.
A run that raises is a row with its error; a worker that dies mid-run loses that run only, which
the scheduler gives to another worker.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import hashlib
import importlib
import json
import os
import resource
import socket
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

from swarm_common.errors import ConfigError

MANIFEST = '{name}_sweep.json'
ROWS = '{name}_rows'
RUNS = '{name}_runs'
# Columns the engine writes on every row (the task's own follow).
ENGINE_COLUMNS = ('key', 'study', 'status', 'error', 'wall_s', 'cpu_s', 'worker', 'finished_at',
                  'code_version')


@dataclass(frozen=True)
class Run:
    """One run of a sweep, before it is keyed."""

    task: str  # 'module:function', called as function(scenario, ctx) -> dict on a worker
    scenario: str
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    labels: dict[str, Any] = field(default_factory=dict)
    runtime: str = 'reference'  # or 'nodes': the task flies mission.sh on the worker

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class RunContext:
    """What a task gets beside its scenario: its labels, its folder, its DDS domain (nodes)."""

    labels: dict[str, Any]
    overrides: dict[str, dict[str, Any]]
    folder: Path
    domain: int | None = None


def _source_root() -> Path:
    return Path(os.environ.get('SPILL_ROOT', Path(__file__).resolve().parents[3]))


def code_version(root: Path | None = None) -> str:
    """The release (CHANGELOG.md's first entry) and a hash of every source file under src/: a
    change to any of them keys every run anew."""
    root = root or _source_root()
    h = hashlib.sha256()
    for p in sorted((root / 'src').rglob('*')):
        if p.is_file() and '__pycache__' not in p.parts and p.suffix in (
                '.py', '.cpp', '.hpp', '.h', '.msg', '.yaml', '.txt', '.xml', '.cfg'):
            h.update(str(p.relative_to(root)).encode() + b'\0' + p.read_bytes() + b'\0')
    release = 'unreleased'
    log = root / 'CHANGELOG.md'
    if log.is_file():
        for line in log.read_text().splitlines():
            if line.startswith('- ') and ':' in line:
                release = line[2:].split(':', 1)[0].strip()
                break
    return f'{release}+{h.hexdigest()[:12]}'


def resolve(run: Run):
    """The run's resolved scenario; ConfigError names the run and what is wrong."""
    from swarm_mission.scenario import load_scenario
    try:
        return load_scenario(run.scenario, run.overrides)
    except ConfigError as exc:
        raise ConfigError(f'run {_describe(run.labels)}: {exc}') from None


def _describe(labels: dict[str, Any]) -> str:
    return ', '.join(f'{k}={v}' for k, v in labels.items()) or '(no labels)'


def scenario_values(sc) -> dict[str, Any]:
    """Every resolved parameter of a scenario, by name (sections merged)."""
    return {**sc.mission.as_dict(), **sc.world.as_dict(), **sc.agent.as_dict(), **sc.spill}


def run_key(run: Run, sc, version: str) -> str:
    """A run's key: SHA-256 of its task, runtime, labels, resolved scenario and the code's
    version (the labels too: two runs of one scenario under two names are two rows)."""
    doc = {'task': run.task, 'runtime': run.runtime, 'scenario': sc.name, 'labels': run.labels,
           'params': scenario_values(sc), 'version': version}
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def with_members(runs: list[Run], members: int | None, base_seed: int = 0) -> list[Run]:
    """Each run times `members` ensemble members drawn about its own resolved scenario
    (labels member, member_seed); None keeps the runs as they are."""
    if members is None:
        return runs
    if members < 1:
        raise ConfigError(f'--ensemble {members}: an empty ensemble; need N >= 1 members')
    from swarm_mission.cli_args import SECTION_OF
    from swarm_mission.ensemble import draw_member, member_seed, parse_ensemble
    from swarm_mission.scenario import ENSEMBLE_KEY
    out = []
    for run in runs:
        sc = resolve(run)
        spec = parse_ensemble(sc.raw.get(ENSEMBLE_KEY), SECTION_OF, scenario_values(sc),
                              sc.path)
        if not spec:
            raise ConfigError(f'--ensemble {members}: scenario {sc.name} ({sc.path}) gives no '
                              f"'ensemble:' block to draw members from")
        values = scenario_values(sc)
        for m in range(members):
            seed = member_seed(sc.name, m, base_seed)
            over = {k: dict(v) for k, v in run.overrides.items()}
            for sec, vals in draw_member(spec, values, seed, m).items():
                over.setdefault(sec, {}).update(vals)
            out.append(dataclasses.replace(run, overrides=over, labels={
                **run.labels, 'member': m, 'member_seed': seed}))
    return out


# --- the rows ---------------------------------------------------------------------------------

def _column(value: Any) -> tuple[str, Any]:
    """(kind, value) of a row value for Parquet: integers as int64, other numbers as float64
    (None is a null float), bools, strings, and anything else as JSON text."""
    if isinstance(value, bool) or isinstance(value, str):
        return 'plain', value
    if isinstance(value, int):
        return 'int', value
    if value is None or isinstance(value, float):
        return 'float', None if value is None else float(value)
    if hasattr(value, 'item') and getattr(value, 'ndim', 1) == 0:  # a numpy scalar
        return _column(value.item())
    return 'json', json.dumps(value, default=float)


def write_row(folder: Path, row: dict[str, Any]) -> Path:
    """One row as `<key>.parquet` in folder, written aside and renamed (never half a row)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    folder.mkdir(parents=True, exist_ok=True)
    cols: dict[str, Any] = {}
    types: dict[str, Any] = {}
    json_cols = []
    for k, v in row.items():
        kind, x = _column(v)
        if kind == 'int':
            cols[k], types[k] = [x], pa.int64()
        elif kind == 'float':
            cols[k], types[k] = [x], pa.float64()
        elif kind == 'json':
            cols[k], types[k] = [x], pa.string()
            json_cols.append(k)
        else:
            cols[k], types[k] = [x], pa.bool_() if isinstance(x, bool) else pa.string()
    cols['_json'], types['_json'] = [','.join(json_cols)], pa.string()
    table = pa.table({k: pa.array(v, type=types[k]) for k, v in cols.items()})
    path = folder / f"{row['key']}.parquet"
    tmp = folder / f".{row['key']}.{os.getpid()}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_rows(folder: Path, keys: Iterable[str] | None = None) -> list[dict[str, Any]]:
    """The rows in folder (those of `keys` only, if given), JSON columns decoded."""
    import pyarrow.parquet as pq
    want = None if keys is None else set(keys)
    rows = []
    for p in sorted(folder.glob('*.parquet')) if folder.is_dir() else []:
        if want is not None and p.stem not in want:
            continue
        rec = pq.read_table(p).to_pylist()[0]
        for k in filter(None, (rec.pop('_json', '') or '').split(',')):
            rec[k] = json.loads(rec[k]) if rec[k] is not None else None
        rows.append(rec)
    return rows


def read_table(folder: Path):
    """The rows as one pyarrow Table (schemas unified: a column null in one row and a number in
    another is a float64 column)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    parts = [pq.read_table(p) for p in sorted(folder.glob('*.parquet'))]
    if not parts:
        return pa.table({})
    return pa.concat_tables(parts, promote_options='permissive')


# --- on a worker ------------------------------------------------------------------------------

def execute(run: dict[str, Any], key: str, runs_dir: str, version: str) -> dict[str, Any]:
    """One run on a worker: its task's row, or its error; timed in wall and CPU seconds (the
    worker's and its children's). The run folder holds `running` (pid, host) while it runs."""
    r = Run(**run)
    folder = Path(runs_dir) / key
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'run.json').write_text(json.dumps({'key': key, **r.as_dict()}, indent=1,
                                                default=str) + '\n')
    running = folder / 'running'
    running.write_text(json.dumps({'pid': os.getpid(), 'host': socket.gethostname()}) + '\n')
    wall0, cpu0 = time.perf_counter(), time.process_time()
    kids0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    lock = None
    row: dict[str, Any] = {}
    status, error = 'ok', ''
    try:
        domain = None
        if r.runtime == 'nodes':
            from swarm_mission.launch import claim_free_domain
            domain, lock = claim_free_domain()
        module, _, name = r.task.partition(':')
        task: Callable[..., dict[str, Any]] = getattr(importlib.import_module(module), name)
        row = task(resolve(r), RunContext(dict(r.labels), r.overrides, folder, domain))
    except Exception as exc:  # a failed run is a row with its error, not a failed study
        status = 'failed'
        error = f'{type(exc).__name__}: {exc}'
        (folder / 'error.txt').write_text(traceback.format_exc())
    finally:
        if lock is not None:
            lock.close()
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (time.process_time() - cpu0 + kids.ru_utime - kids0.ru_utime + kids.ru_stime -
           kids0.ru_stime)
    out = {'key': key, 'study': r.labels.get('study', ''), 'status': status, 'error': error,
           'wall_s': time.perf_counter() - wall0, 'cpu_s': cpu,
           'worker': f'{socket.gethostname()}:{os.getpid()}',
           'finished_at': datetime.datetime.now(datetime.timezone.utc).isoformat(),
           'code_version': version, **r.labels, **row}
    running.unlink(missing_ok=True)
    return out


# --- on the client ----------------------------------------------------------------------------

def add_sweep_options(ap: argparse.ArgumentParser, runtime: bool = False) -> None:
    """The options every study script shares."""
    g = ap.add_argument_group('sweep (dask.distributed)')
    g.add_argument('--scheduler', metavar='ADDRESS',
                   help='a running Dask scheduler (tcp://HOST:PORT, from `dask scheduler`); '
                        'default: a local cluster of --workers processes')
    g.add_argument('--workers', '--jobs', dest='workers', type=int, default=None,
                   help='local worker processes (default: one per core; 1 with --runtime nodes)')
    g.add_argument('--ensemble', type=int, default=None, metavar='N',
                   help="N forecast ensemble members per run, drawn from the scenario's "
                        "'ensemble:' block (default: the scenario as it is)")
    g.add_argument('--ensemble-seed', type=int, default=0,
                   help='base seed of the ensemble draws (default 0)')
    g.add_argument('--scheduler-timeout', type=float, default=10.0, metavar='S',
                   help='seconds to wait for --scheduler to answer (default 10)')
    g.add_argument('--retry-failed', action='store_true',
                   help='run again the runs whose rows hold an error (default: keep them)')
    g.add_argument('--no-progress', action='store_true', help='no live bar (lines instead)')
    if runtime:
        g.add_argument('--runtime', choices=('reference', 'nodes'), default='reference',
                       help='reference simulator (default; lockstep equals it to the bit) or '
                            'real nodes over DDS through mission.sh, each on its own domain')


def check_sweep_options(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        ap.error(f'--workers {args.workers}: need at least 1')
    if args.ensemble is not None and args.ensemble < 1:
        ap.error(f'--ensemble {args.ensemble}: an empty ensemble; give N >= 1 members (or '
                 f'leave --ensemble out to fly the scenario as it is)')
    if args.scheduler is not None and not args.scheduler.strip():
        ap.error('--scheduler: empty address')
    if not args.scheduler_timeout > 0:
        ap.error(f'--scheduler-timeout {args.scheduler_timeout}: must be > 0 [s]')


@dataclass
class Plan:
    """A sweep resolved on the client: runs, keys, and those the folder already has."""

    name: str
    runs: list[Run]
    keys: list[str]
    todo: list[int]
    version: str


def plan(name: str, runs: list[Run], out: Path, members: int | None = None,
         base_seed: int = 0, retry_failed: bool = False) -> Plan:
    """Expand, resolve and key the runs (ConfigError before anything runs)."""
    if not runs:
        raise ConfigError(f'study {name}: the sweep has no runs')
    runs = with_members([dataclasses.replace(r, labels={'study': name, **r.labels})
                         for r in runs], members, base_seed)
    version = code_version()
    keys = []
    for r in runs:
        module, _, fn = r.task.partition(':')
        if not hasattr(importlib.import_module(module), fn):
            raise ConfigError(f'study {name}: no task {r.task!r}')
        keys.append(run_key(r, resolve(r), version))
    done = {row['key']: row['status'] for row in read_rows(out / ROWS.format(name=name), keys)}
    todo = [i for i, k in enumerate(keys)
            if k not in done or (retry_failed and done[k] != 'ok')]
    return Plan(name, runs, keys, todo, version)


def write_manifest(p: Plan, out: Path, module: str, argv: list[str], extra: dict) -> None:
    doc = {'study': p.name, 'module': module, 'command': argv, 'code_version': p.version,
           'written_at': datetime.datetime.now(datetime.timezone.utc).isoformat(),
           'rows': ROWS.format(name=p.name), 'runs_folder': RUNS.format(name=p.name),
           'meta': extra,
           'runs': [{'key': k, 'labels': r.labels} for k, r in zip(p.keys, p.runs)]}
    path = out / MANIFEST.format(name=p.name)
    tmp = path.with_suffix('.tmp')
    tmp.write_text(json.dumps(doc, indent=1, default=str) + '\n')
    os.replace(tmp, path)


def connect(scheduler: str | None, workers: int, timeout: float = 10.0):
    """(client, cluster or None): a LocalCluster on loopback, or the scheduler given; a
    scheduler that does not answer within timeout [s] is a ConfigError naming it."""
    import dask
    from distributed import Client, LocalCluster
    dask.config.set({'distributed.worker.daemon': False,  # a nodes run starts processes
                     'distributed.scheduler.allowed-failures': 3})
    if scheduler:
        try:
            return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f'--scheduler {scheduler}: no Dask scheduler answered in '
                              f'{timeout:g} s ({type(exc).__name__}: {exc})') from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           host='127.0.0.1', dashboard_address='127.0.0.1:0',
                           silence_logs=40)
    return Client(cluster), cluster


class Progress:
    """The live bar (tqdm) or, without a terminal or with --no-progress, a line per run."""

    def __init__(self, total: int, done: int, bar: bool):
        self.total, self.done, self.failed = total, done, 0
        self.bar = None
        if bar and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit='run', dynamic_ncols=True)

    def update(self, row: dict[str, Any] | None, running: int,
               labels: Iterable[str] = ()) -> None:
        if row is not None:
            self.done += 1
            self.failed += row['status'] != 'ok'
        if self.bar is not None:
            self.bar.set_postfix_str(f'failed {self.failed}, running {running}', refresh=False)
            if row is not None:
                self.bar.update(1)
            else:
                self.bar.refresh()
        elif row is not None:
            what = _describe({k: row[k] for k in labels if k != 'study' and k in row})
            print(f"[sweep] {self.done}/{self.total} {row['status']} {what} "
                  f"({row['wall_s']:.1f} s){': ' + row['error'] if row['error'] else ''}; "
                  f'failed {self.failed}, running {running}', flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def sweep(p: Plan, out: Path, scheduler: str | None, workers: int, bar: bool = True,
          timeout: float = 10.0) -> dict[str, Any]:
    """Run the plan's todo runs; each row lands as it finishes. Returns what was computed:
    runs, failed, wall [s], cpu [s], worker threads and the cores-busy fraction."""
    rows_dir, runs_dir = out / ROWS.format(name=p.name), out / RUNS.format(name=p.name)
    stats = {'computed': 0, 'failed': 0, 'wall_s': 0.0, 'cpu_s': 0.0, 'threads': 0,
             'busy': None, 'skipped': len(p.runs) - len(p.todo)}
    if not p.todo:
        return stats
    from distributed import wait
    client, cluster = connect(scheduler, workers, timeout)
    progress = None
    try:
        threads = sum(client.nthreads().values())
        print(f'[sweep] {len(p.todo)} of {len(p.runs)} runs to compute '
              f'({stats["skipped"]} already in {rows_dir}); {threads} worker thread(s) at '
              f'{client.scheduler.address}; dashboard {client.dashboard_link}', flush=True)
        runs_dir.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        futures = {client.submit(execute, p.runs[i].as_dict(), p.keys[i], str(runs_dir),
                                 p.version, key=f'{p.name}-{p.keys[i]}', pure=False): i
                   for i in p.todo}
        progress = Progress(len(p.runs), stats['skipped'], bar)
        pending = set(futures)
        while pending:
            try:
                done, pending = wait(pending, timeout=1.0, return_when='FIRST_COMPLETED')
            except TimeoutError:
                done = set()
            # processing = assigned to a worker, queued there included: at most one per thread
            nthreads = client.nthreads()
            running = sum(min(len(v), nthreads.get(w, 1))
                          for w, v in client.processing().items())
            if not done:
                progress.update(None, running)
            for fut in done:
                i = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # the run's workers all died (KilledWorker)
                    row = {'key': p.keys[i], 'study': p.name, 'status': 'failed',
                           'error': f'{type(exc).__name__}: {exc}', 'wall_s': 0.0,
                           'cpu_s': 0.0, 'worker': '', 'code_version': p.version,
                           'finished_at': datetime.datetime.now(
                               datetime.timezone.utc).isoformat(), **p.runs[i].labels}
                write_row(rows_dir, row)
                stats['computed'] += 1
                stats['failed'] += row['status'] != 'ok'
                stats['cpu_s'] += row['cpu_s']
                progress.update(row, running, p.runs[i].labels)
        stats['wall_s'] = time.perf_counter() - start
        stats['threads'] = threads
        stats['busy'] = stats['cpu_s'] / (stats['wall_s'] * threads) if threads else None
    finally:
        if progress is not None:
            progress.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return stats


def render_study(out: Path, name: str) -> list[dict[str, Any]]:
    """Remake a study's table and figures from its manifest and Parquet rows."""
    path = out / MANIFEST.format(name=name)
    if not path.is_file():
        raise ConfigError(f'{out}: no {path.name} (not the folder of a {name} study)')
    doc = json.loads(path.read_text())
    keys = [r['key'] for r in doc['runs']]
    rows = read_rows(out / doc['rows'], keys)
    order = {k: i for i, k in enumerate(keys)}
    rows.sort(key=lambda r: order[r['key']])
    module = importlib.import_module(doc['module'])
    module.render(rows, doc, out)
    return rows


def studies_in(folder: Path) -> list[str]:
    return sorted(p.name[:-len('_sweep.json')] for p in folder.glob('*_sweep.json'))


def run_study(module: str, name: str, runs: list[Run], out: Path, args: argparse.Namespace,
              argv: list[str], meta: dict[str, Any] | None = None) -> dict[str, Any]:
    """The whole of a study script after its options: plan (refusing a bad sweep with exit 2),
    sweep, render; Ctrl-C keeps the rows that landed and renders them."""
    nodes = getattr(args, 'runtime', 'reference') == 'nodes'
    workers = args.workers or (1 if nodes else (os.cpu_count() or 1))
    p = None
    try:
        out.mkdir(parents=True, exist_ok=True)
        p = plan(name, runs, out, args.ensemble, args.ensemble_seed, args.retry_failed)
        write_manifest(p, out, module, argv, {**(meta or {}), 'ensemble': args.ensemble})
        stats = sweep(p, out, args.scheduler, workers, bar=not args.no_progress,
                      timeout=args.scheduler_timeout)
    except ConfigError as exc:
        print(f'[{name}] {exc}', file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        if p is None:
            sys.exit(130)
        rows = render_study(out, name)
        print(f'\n[{name}] interrupted: {len(rows)} of {len(p.runs)} rows in '
              f'{out / ROWS.format(name=name)}; run the same command again to finish',
              file=sys.stderr)
        sys.exit(130)
    rows = render_study(out, name)
    busy = f", cores busy {stats['busy']:.0%}" if stats['busy'] is not None else ''
    print(f"[{name}] {stats['computed']} run(s) computed ({stats['failed']} failed), "
          f"{stats['skipped']} already there; {stats['wall_s']:.1f} s, CPU "
          f"{stats['cpu_s']:.1f} s on {stats['threads']} worker thread(s){busy}; "
          f'{len(rows)} rows in {out / ROWS.format(name=name)}', flush=True)
    return stats


def report_main(argv: list[str] | None = None) -> None:
    """report.sh --study DIR [--name NAME]: remake a study's table and figures from its rows."""
    ap = argparse.ArgumentParser(prog='report.sh --study', description=report_main.__doc__)
    ap.add_argument('folder', help='the study folder (its --out)')
    ap.add_argument('--name', help='which study, when the folder holds several')
    args = ap.parse_args(argv)
    folder = Path(args.folder)
    names = [args.name] if args.name else studies_in(folder)
    if not folder.is_dir() or not names:
        print(f'report.sh --study: {folder} holds no study (no *_sweep.json manifest)',
              file=sys.stderr)
        sys.exit(2)
    try:
        for name in names:
            rows = render_study(folder, name)
            print(f'[report] {name}: {len(rows)} rows rendered in {folder}', file=sys.stderr)
    except ConfigError as exc:
        print(f'report.sh --study: {exc}', file=sys.stderr)
        sys.exit(2)
