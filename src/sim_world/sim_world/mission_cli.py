"""mission: the whole distributed mission: spill_model, sim_world, N agents and the recorder.

Each node is its own process (own process group), configured by one params file written into
the run folder; progress comes from /world/metrics; at the end every process is stopped, the
bag is closed and the run folder (DESIGN.md) is built from the bag.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import yaml

from sim_world.cli_args import parse_mission_args, run_dir
from sim_world.launch import Process, wait_for
from sim_world.report import build_report
from sim_world.scenario import AGENT_KEY, MISSION_KEY, SPILL_KEY, WORLD_KEY, Scenario


def install_dir() -> Path:
    return Path(os.environ.get('SPILL_ROOT', Path(__file__).resolve().parents[3])) / 'install'


def exe(pkg: str, name: str) -> str:
    return str(install_dir() / pkg / 'lib' / pkg / name)


def write_params(sc: Scenario, path: Path) -> None:
    """The effective parameters of every node, explicit, in one ROS 2 params file."""
    doc = {
        MISSION_KEY: {'ros__parameters': dict(sc.mission)},
        SPILL_KEY: {'ros__parameters': dict(sc.spill)},
        WORLD_KEY: {'ros__parameters': dict(sc.world)},
        AGENT_KEY: {'ros__parameters': {**sc.agent, 'mode': sc.world['mode']}},
    }
    doc[AGENT_KEY]['ros__parameters'].pop('agent_id', None)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def run_info(sc: Scenario) -> dict:
    r = sc.spray_radius()
    return {'scenario': sc.name, 'agents': sc.mission['agents'],
            'controller': sc.agent['controller'], 'mode': sc.world['mode'],
            'seed': sc.world['seed'], 'duration': sc.world['duration'],
            'workspace': sc.mission['workspace'], 'tolerance': sc.agent['tolerance'],
            'spray_radius': r, 'spray_flow_rate': sc.mission['spray_flow_rate'],
            'oil_threshold': sc.world['oil_threshold'], 'dor': sc.world['dor'],
            'aircraft_swath_width': sc.world['aircraft_swath_width'],
            'scenario_file': str(sc.path)}


class Progress:
    """Reads /world/metrics with a private rclpy context and prints one progress line."""

    def __init__(self, sc: Scenario) -> None:
        import rclpy
        from coverage_msgs.msg import CoverageMetrics
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from swarm_common.qos import STREAM
        self.rclpy = rclpy
        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=rclpy.SignalHandlerOptions.NO)
        self.node = rclpy.create_node('mission_progress', context=self.ctx)
        self.exec = SingleThreadedExecutor(context=self.ctx)
        self.exec.add_node(self.node)
        self.last = None
        self.node.create_subscription(CoverageMetrics, '/world/metrics', self.on_metrics, STREAM)
        self.sc = sc
        self.tty = sys.stdout.isatty()
        self.next_print = 0.0

    def on_metrics(self, msg) -> None:
        self.last = msg

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.exec.spin_once(timeout_sec=max(0.0, min(0.1, end - time.monotonic())))

    def line(self) -> str:
        m = self.last
        if m is None:
            return '[mission] starting: waiting for every agent to announce itself'
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        tol = self.sc.agent['tolerance']
        phase = 'spraying' if m.spraying else (
            'converged' if m.max_tracking_error < tol else 'converging')
        return (f'[mission] sim {t:7.1f} / {self.sc.world["duration"]:.0f} s  rtf '
                f'{m.real_time_factor:4.1f}x  agents {m.agents_alive}/{self.sc.mission["agents"]}'
                f'  max|e| {m.max_tracking_error:7.4f} m  {phase}')

    def show(self, final: bool = False) -> None:
        now = time.monotonic()
        if self.tty:
            print('\r' + self.line().ljust(100), end='\n' if final else '', flush=True)
        elif final or now >= self.next_print:
            print(self.line(), flush=True)
            self.next_print = now + 10.0

    def close(self) -> None:
        self.exec.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def cpu_report(procs: list[Process]) -> dict[str, dict[str, float]]:
    """CPU seconds and peak RSS [MB] of each process (its whole group), read before stopping."""
    import psutil
    out = {}
    for p in procs:
        try:
            ps = psutil.Process(p.popen.pid)
            group = [ps] + ps.children(recursive=True)
            t = sum(x.cpu_times().user + x.cpu_times().system for x in group)
            rss = max(x.memory_info().rss for x in group) / 1e6
            out[p.name] = {'cpu_s': round(t, 2), 'rss_mb': round(rss, 1)}
        except psutil.Error:
            continue
    return out


def main(argv: list[str] | None = None) -> None:
    def rerun_option(ap) -> None:
        ap.add_argument('--rerun', default='save', choices=('save', 'spawn', 'off'),
                        help='Rerun recording of the run: save mission.rrd (default), also '
                        'spawn a viewer, or off')
    args, sc = parse_mission_args('mission.sh', __doc__, argv, rerun_option)
    root = Path(os.environ.get('SPILL_ROOT', os.getcwd()))
    out = run_dir(args, sc, root)
    if out.exists() and any(out.iterdir()):
        print(f"mission.sh: --out '{out}' exists and is not empty: choose a new folder",
              file=sys.stderr)
        sys.exit(2)
    (out / 'logs').mkdir(parents=True, exist_ok=True)
    params = out / 'params.yaml'
    write_params(sc, params)
    info = run_info(sc)
    (out / 'run_info.json').write_text(json.dumps(info, indent=2) + '\n')
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    n = sc.mission['agents']
    logs = out / 'logs'
    pf = ['--params-file', str(params)]
    procs: list[Process] = []
    interrupted = False

    def on_signal(signum, frame):  # noqa: ARG001
        nonlocal interrupted
        interrupted = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    print(f'[mission] {sc.name}: {n} agents, {sc.agent["controller"]}, {sc.world["mode"]}, '
          f'{sc.world["duration"]:.0f} s; run folder {out}', flush=True)
    wall0 = time.monotonic()
    progress = None
    ok = False
    try:
        lossy = sc.agent['radio_reliability'] == 'best_effort'
        rec = Process('recorder', [exe('sim_world', 'recorder'), '--ros-args', '-p',
                                   f'out:={out / "bag"}', '-p', f'agents:={n}'] +
                      (['-p', "best_effort:=['/swarm/states']"] if lossy else []), logs, env)
        procs.append(rec)
        if not wait_for(lambda: rec.has_line('recorder ready') or not rec.running, 60.0) \
                or not rec.running:
            raise RuntimeError(f'recorder did not start:\n{rec.tail()}')
        procs.append(Process('spill_model', [exe('spill_model', 'spill_model'), '--ros-args',
                                             *pf], logs, env))
        for i in range(n):
            procs.append(Process(f'uav_{i}', [exe('uav_agent', 'uav_agent'), '--ros-args', *pf,
                                              '-r', f'__ns:=/uav_{i}', '-p', f'agent_id:={i}'],
                                 logs, env))
        world = Process('sim_world', [exe('sim_world', 'sim_world'), '--ros-args', *pf,
                                      '-p', 'wait_for_recorder:=true'], logs, env)
        procs.append(world)
        # Who runs where: fault-injection tools and users find each node's pid here.
        (out / 'pids.json').write_text(json.dumps({p.name: p.popen.pid for p in procs},
                                                  indent=2) + '\n')
        progress = Progress(sc)
        gone: set[str] = set()
        while world.running and not interrupted:
            progress.spin(0.5)
            progress.show()
            for p in procs:
                if p is world or p.running or p.name in gone:
                    continue
                if not p.name.startswith('uav_'):
                    raise RuntimeError(f'{p.name} exited with code {p.popen.returncode} '
                                       f'during the run:\n{p.tail()}')
                # An agent may die (a fault): the world and its peers time it out and go on.
                gone.add(p.name)
                print(f'\n[mission] {p.name} exited with code {p.popen.returncode} during the '
                      f'run: the swarm goes on without it', flush=True)
        progress.spin(0.5)
        progress.show(final=True)
        if interrupted:
            print('[mission] interrupted: stopping every process', flush=True)
        elif world.popen.returncode != 0:
            raise RuntimeError(f'sim_world exited with code {world.popen.returncode}:\n'
                               f'{world.tail()}')
        else:
            ok = True
    except RuntimeError as exc:
        print(f'\n[mission] ERROR: {exc}', file=sys.stderr, flush=True)
    finally:
        cpu = cpu_report(procs)
        if progress is not None:
            progress.close()
        for p in procs:
            if p.name != 'recorder':
                p.signal(signal.SIGINT)
        for p in procs:
            if p.name != 'recorder':
                p.stop(10.0)
        for p in procs:
            if p.name == 'recorder':
                p.stop(60.0)
                print(f'[mission] {p.tail(1)}', flush=True)
    wall = time.monotonic() - wall0
    if not (out / 'bag' / 'metadata.yaml').is_file():
        print('[mission] no bag was written', file=sys.stderr)
        sys.exit(1)
    data = build_report(out / 'bag', out, info, wall_time_s=wall)
    (out / 'processes.json').write_text(json.dumps(cpu, indent=2) + '\n')
    if args.rerun != 'off':
        from sim_world.rerun_export import export_rrd
        export_rrd(out / 'bag', out / 'mission.rrd', info, spawn=args.rerun == 'spawn')
    print(f'[mission] run folder: {out}')
    for key in ('scenario', 'agents', 'controller', 'mode', 'sim_time_s', 'wall_time_s',
                'real_time_factor', 'steps', 'converged_at_s', 'final_coverage_cost',
                'final_max_tracking_error_m', 'agents_lost', 'spray_started_at_s'):
        print(f'  {key}: {data.get(key)}')
    for who, d in (('swarm', data.get('dispersant')), ('aircraft', data.get('aircraft_baseline'))):
        if d and d.get('wasted_fraction') is not None:
            print(f"  dispersant ({who}): sprayed {d['sprayed_m3']:.4g} m^3, on oil "
                  f"{d['on_oil_m3']:.4g}, useful {d['useful_m3']:.4g}, wasted "
                  f"{100 * d['wasted_fraction']:.1f} %")
    sys.exit(0 if ok else 1)
