"""mission: the whole distributed mission: spill_model, sim_world, N agents and the recorder.

Each node is its own process (own process group), configured by one params file written into
the run folder; progress comes from /world/metrics; at the end every process is stopped, the
bag is closed and the run folder (docs/design.md) is built from the bag.
"""
from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim_world.config import NO_AGENT_FLEW
from swarm_mission.cli_args import parse_mission_args, run_dir
from swarm_common.auth import RunAuth, read_key_file, run_auth_params
from swarm_common.errors import ConfigError
from swarm_common.shared_readers import radio_readers
from swarm_common.step_path import step_path
from swarm_common.node_main import LAUNCHER_ENV, exit_now
from swarm_common.timing import read_timing
from swarm_mission.discovery import client_env, parse_server, server_argv, server_env
from swarm_mission.launch import (Process, checkout_root, claim_free_domain, cpu_report, exe,
                                  ros_param, wait_for)
from swarm_common.bag_part import (CONFIG as PART_CONFIG, ENV as PARTS_ENV, LOST as PART_LOST,
                                    PARTS)
from swarm_tools.bag_merge import ensure_bag
from swarm_tools.recorder import RECORDING_LOST
from swarm_mission.rerun_serve import BRIDGE_READY, READY_LINE, WebViewer
from swarm_mission.scenario import Scenario, write_params
from swarm_mission.swarm_profile import (LARGE_SWARM_HEARTBEAT_S, SMALL_SWARM_UP_TO,
                                         large_swarm, with_heartbeat)
from swarm_tools.report import build_report
from swarm_tools.run_folder import write_summary


class Progress:
    """Reads /world/metrics with a private rclpy context and prints one progress line; in an
    authenticated run only the world's own metrics (a forged one could hide a hang)."""

    def __init__(self, sc: Scenario, auth: RunAuth) -> None:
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
        self.last_advance = time.monotonic()  # wall time sim time last moved on [s]
        self.seal = auth.topic('/world/metrics')
        self.node.create_subscription(CoverageMetrics, '/world/metrics', self.on_metrics, STREAM,
                                      raw=True)
        self.sc = sc
        self.tty = sys.stdout.isatty()
        self.next_print = 0.0

    def on_metrics(self, data: bytes) -> None:
        from coverage_msgs.msg import CoverageMetrics
        from rclpy.serialization import deserialize_message
        if not self.seal.check(data):
            return
        msg = deserialize_message(data, CoverageMetrics)
        if self.last is None or msg.step > self.last.step:
            self.last_advance = time.monotonic()
        self.last = msg

    def spin(self, seconds: float, until=None) -> None:
        """Take metrics for seconds [s], or until until() holds."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until is not None and until()):
            self.exec.spin_once(timeout_sec=max(0.0, min(0.1, end - time.monotonic())))

    def at_end(self) -> bool:
        """The world's metrics of the mission's end time have arrived."""
        m = self.last
        return m is not None and \
            m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 >= self.sc.world.duration - 1e-9

    def line(self) -> str:
        m = self.last
        if m is None:
            return '[mission] starting: waiting for every agent to announce itself'
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        tol = self.sc.agent.tolerance
        phase = 'spraying' if m.spraying else (
            'converged' if m.max_tracking_error < tol else 'converging')
        return (f'[mission] sim {t:7.1f} / {self.sc.world.duration:.0f} s  rtf '
                f'{m.real_time_factor:4.1f}x  agents {m.agents_alive}/{self.sc.mission.agents}'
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


class Run:
    """One mission's processes and run folder, from start to the written report."""

    def __init__(self, sc: Scenario, opts: MissionOptions) -> None:
        self.sc = sc
        self.opts = opts
        self.out = out = opts.out
        self.logs = out / 'logs'
        self.timing_dir = out / 'timing'  # each node's timing/<node>.json at its end
        self.params = out / 'params.yaml'
        self.info = sc.run_info()
        self.env = dict(os.environ)
        self.env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.env['PYTHONUNBUFFERED'] = '1'
        self.env[LAUNCHER_ENV] = str(os.getpid())  # the nodes die with this process
        self.procs: list[Process] = []
        self.world: Process | None = None
        self.interrupted = False
        self.recording_failed: str | None = None
        self.keep_fds: tuple[int, ...] = ()  # the domain lock: held by every node too
        # --rerun serve: where the run is served
        self.viewer = WebViewer.on_free_ports() if opts.rerun == 'serve' else None

    def prepare(self) -> None:
        """The run folder with params.yaml and run_info.json, before any process starts."""
        self.logs.mkdir(parents=True, exist_ok=True)
        auth = run_auth_params(self.out, self.opts.key_file)
        write_params(self.sc, self.params, {**(auth or {}), 'timing_dir': str(self.timing_dir)})
        self.auth = RunAuth.from_params(auth)
        self.auth_params = auth or {}
        (self.out / 'run_info.json').write_text(json.dumps(self.info, indent=2) + '\n')
        if large_swarm_profile(self.env, self.sc.mission.agents, self.out) is not None:
            print(f'[mission] {self.sc.mission.agents} agents: writer heartbeat '
                  f'{LARGE_SWARM_HEARTBEAT_S:g} s (the run folder\'s fastdds_profiles.xml)',
                  flush=True)

    def _spawn(self, name: str, argv: list[str], env: dict[str, str] | None = None,
               die_with_parent: bool = False) -> Process:
        """A process of this run: its log in logs/, the run's environment, the domain lock
        kept open in it."""
        return Process(name, argv, self.logs, env or self.env, self.keep_fds, die_with_parent)

    def start(self) -> None:
        """The recorder, the spill model, the agents and the world together; a discovery server
        before them all when the run has one."""
        self.launched = time.time()  # epoch [s], as the nodes' log stamps
        sc, n = self.sc, self.sc.mission.agents
        if self.opts.discovery is not None:
            server = self._spawn('discovery_server', server_argv(*self.opts.discovery),
                                 server_env(self.env), die_with_parent=True)
            self.procs.append(server)
            if not wait_for(lambda: server.has_line('Server is running') or not server.running,
                            30.0) or not server.running:
                raise RuntimeError(f'the discovery server did not start:\n{server.tail()}')
        pf = ['--params-file', str(self.params)]
        if self.viewer is not None:
            self.serve(pf)
        rec = self.start_recording()
        self.procs.append(self._spawn('spill_model', [exe('spill_model', 'spill_model'),
                                                      '--ros-args', *pf]))
        k = self.opts.agents_per_process
        for first in range(0, n, k):
            ids = list(range(first, min(n, first + k)))
            if k == 1:
                self.procs.append(self._spawn(f'uav_{first}', [
                    exe('uav_agent', 'uav_agent'), '--ros-args', *pf, '-r',
                    f'__ns:=/uav_{first}', '-p', f'agent_id:={first}']))
            else:  # a container: its name says which agents it hosts
                self.procs.append(self._spawn(f'uav_{ids[0]}-{ids[-1]}', [
                    exe('uav_agent', 'uav_agent_container'), '--agent-ids',
                    ','.join(map(str, ids)), '--parameter-services',
                    'on' if self.opts.agent_services else 'off', '--ros-args', *pf]))
        self.world = self._spawn('sim_world', [exe('sim_world', 'sim_world'), '--ros-args',
                                               *pf, '-p', f'wait_for_recorder:='
                                               f'{str(rec is not None).lower()}'])
        self.procs.append(self.world)
        # The recorder starts beside the nodes, not before them: the world steps only once
        # /recorder/ready says every contract publisher is matched, and what is published
        # before the first step is latched. Waiting for it first cost a 4-agent test mission
        # 2 s of its 12.
        if rec is not None and (not wait_for(lambda: rec.has_line('recorder ready') or
                                             not rec.running, 60.0) or not rec.running):
            raise RuntimeError(f'recorder did not start:\n{rec.tail()}')
        # Who runs where: fault-injection tools and users find each node's pid here.
        (self.out / 'pids.json').write_text(json.dumps(
            {p.name: p.popen.pid for p in self.procs}, indent=2) + '\n')

    def start_recording(self) -> Process | None:
        """Recording at the source (the default): the parts folder and its recording.json,
        named to every node by SPILL_BAG_PARTS (swarm_common/bag_part.py); None. Live: the
        recorder process, returned."""
        sc, n = self.sc, self.sc.mission.agents
        if self.opts.recorder == 'source':
            parts = self.out / PARTS
            parts.mkdir()
            (parts / PART_CONFIG).write_text(json.dumps(
                {'profile': self.opts.record, 'max_bytes': self.opts.max_bag_bytes}) + '\n')
            self.env[PARTS_ENV] = str(parts)
            return None
        lossy = sc.agent.radio_reliability == 'best_effort'
        rec = self._spawn('recorder', [
            exe('swarm_tools', 'recorder'), '--ros-args', '-p',
            ros_param('out', str(self.out / 'bag')), '-p', f'agents:={n}',
            '-p', f'dynamics:={sc.mission.dynamics}', '-p', f'max_bytes:={self.opts.max_bag_bytes}',
            '-p', f'tiled:={str(sc.mission.radio_tile > 0.0).lower()}',
            '-p', f'sensing:={str(sc.mission.knowledge != "oracle").lower()}',
            '-p', f'profile:={self.opts.record}',
            '-p', f'compression:={self.opts.bag_compression}'] +
            [a for k, v in self.auth_params.items() for a in ('-p', ros_param(k, v))] +
            (['-p', "best_effort:=['/swarm/states']"] if lossy else []))
        self.procs.append(rec)
        return rec

    def recording_lost(self) -> str | None:
        """Why the source recording was lost (a part could not write: bag_part.LOST), or None."""
        lost = self.out / PARTS / PART_LOST
        return lost.read_text().strip() if self.opts.recorder == 'source' and \
            lost.is_file() else None

    def serve(self, pf: list[str]) -> None:
        """The Rerun web viewer on loopback and the live bridge that streams the run to it."""
        v = self.viewer
        server = self._spawn('rerun_server', v.argv(), die_with_parent=True)
        self.procs.append(server)
        if not wait_for(lambda: server.has_line(READY_LINE) or not server.running, 60.0) \
                or not server.running:
            raise RuntimeError(f'the Rerun web viewer did not start:\n{server.tail()}')
        geo = self.info.get('geo_reference')
        bridge = self._spawn('rerun_bridge', [
            exe('swarm_tools', 'rerun_bridge'), '--ros-args', *pf,
            '-p', ros_param('connect', v.grpc_url), '-p', f'agents:={self.sc.mission.agents}',
            '-p', f'spray_radius:={self.info["spray_radius"]!r}',
            '-p', f'body_radius:={float(self.info["body_radius"])!r}',
            '-p', f'radio_range:={float(self.info["radio_range"])!r}',
            '-p', f'geo_referenced:={str(bool(geo)).lower()}',
            '-p', f'geo_lat:={float(geo["lat"]) if geo else 0.0!r}',
            '-p', f'geo_lon:={float(geo["lon"]) if geo else 0.0!r}',
            '-p', f'oil_threshold:={float(self.info["oil_threshold"])!r}',
            '-p', f'dor:={float(self.info["dor"])!r}'])
        self.procs.append(bridge)
        # Subscribed before the run's nodes start: the world does not wait for it, and its
        # Rerun import and connection take seconds on a loaded host, so a short run ended
        # with the bridge still starting (a CI run's 4 s mission; the viewer got nothing).
        if not wait_for(lambda: bridge.has_line(BRIDGE_READY) or not bridge.running, 60.0) \
                or not bridge.running:
            raise RuntimeError(f'the Rerun bridge did not start:\n{bridge.tail()}')
        print(f'[mission] live web viewer: {v.page_url}', flush=True)

    def watch(self, progress: Progress) -> bool:
        """Show progress until the world exits; True if it completed the mission."""
        world = self.world
        gone: set[str] = set()
        w = self.sc.world
        # Longest legitimate silence of /world/metrics: start-up, then a lost agent's timeouts.
        hang_s = w.start_timeout + 3.0 * w.step_timeout + 30.0
        while world.running and not self.interrupted:
            # Back as soon as the world exits: the stop and the report wait on this loop.
            progress.spin(0.5, until=lambda: not world.running)
            progress.show()
            stuck = time.monotonic() - progress.last_advance
            if stuck > hang_s:
                at = progress.last.header.stamp.sec if progress.last is not None else 0
                raise RuntimeError(f'the mission hung: sim time has not advanced past {at} s for '
                                   f'{stuck:.0f} s of wall time (start_timeout + 3 step_timeout '
                                   f'+ 30 s = {hang_s:.0f} s); logs in {self.logs}')
            lost = self.recording_lost()
            if lost:
                raise RuntimeError(f'the recording was lost: {lost}')
            for p in self.procs:
                if p is world or p.running or p.name in gone:
                    continue
                if p.name == 'recorder' and p.popen.returncode == RECORDING_LOST:
                    raise RuntimeError(f'the recording was lost (recorder exit code '
                                       f'{RECORDING_LOST}):\n{p.tail(3)}')
                if not p.name.startswith('uav_'):
                    raise RuntimeError(f'{p.name} exited with code {p.popen.returncode} '
                                       f'during the run:\n{p.tail()}')
                # An agent may die (a fault): the world and its peers time it out and go on.
                gone.add(p.name)
                print(f'\n[mission] {p.name} exited with code {p.popen.returncode} during the '
                      f'run: the swarm goes on without it', flush=True)
        progress.spin(0.5, until=progress.at_end)  # the last metrics, if still on the way
        progress.show(final=True)
        lost = self.recording_lost()
        if lost:  # in the last half second of the flight: the loop above did not see it
            raise RuntimeError(f'the recording was lost: {lost}')
        if self.interrupted:
            print('[mission] interrupted: stopping every process', flush=True)
            return False
        if world.popen.returncode == NO_AGENT_FLEW:
            raise RuntimeError(f'no agent flew: none was ready within start_timeout = '
                               f'{self.sc.world.start_timeout} s (agent logs in {self.logs})')
        if world.popen.returncode != 0:
            raise RuntimeError(f'sim_world exited with code {world.popen.returncode}:\n'
                               f'{world.tail()}')
        return True

    def stop(self) -> dict[str, dict[str, float]]:
        """Nodes first (SIGINT together, then each with a grace), the recorder last, so that
        the bag closes with everything; returns the CPU report read before stopping."""
        cpu = cpu_report(self.procs)
        nodes = [p for p in self.procs if p.name not in ('recorder', 'discovery_server',
                                                         'rerun_server')]
        for p in nodes:
            p.signal(signal.SIGINT)
        for p in nodes:
            p.stop(10.0)
        for p in self.procs:
            if p.name == 'recorder':
                code = p.stop(60.0)
                closed = [x for x in p.tail(5).splitlines() if x.startswith('[recorder]')]
                print(f'[mission] {closed[-1] if closed else p.tail(1)}', flush=True)
                if code not in (0, None, -signal.SIGINT):
                    self.recording_failed = f'the recorder exited with code {code}'
        for p in self.procs:
            if p.name == 'discovery_server':
                p.stop(10.0)
        return cpu

    def stop_viewer(self) -> None:
        """The web viewer, after the user has looked (--rerun serve)."""
        for p in self.procs:
            if p.name == 'rerun_server':
                p.signal(signal.SIGINT)
                p.stop(10.0)

    def report(self, wall: float, cpu: dict) -> dict:
        """The run folder from the bag (mission.rrd unless --rerun off, foxglove.mcap and its
        layout with --foxglove save)."""
        out, opts = self.out, self.opts
        t = time.monotonic()
        # The parts merged into bag/ (source), or a killed recorder's file rebuilt (live).
        problems = ensure_bag(out, opts.bag_compression)
        if problems is None:
            print('[mission] no bag was written: no part and no recorder file', file=sys.stderr)
            sys.exit(1)
        if opts.recorder == 'source':
            print(f'[mission] bag: parts merged in {time.monotonic() - t:.2f} s', flush=True)
        for p in problems:
            print(f'[mission] incomplete: {p}', file=sys.stderr, flush=True)
        export = None
        if opts.rerun != 'off':  # save, spawn and serve all keep the run's mission.rrd
            # Beside the report, in a process of its own: each reads the bag and is one
            # Python thread, and the run is over, so the two cores are theirs (the paper
            # mission's tail was the report's 8.3 s, then the export's 6.8).
            from swarm_tools.rerun_export import finish_export, start_export
            export = start_export(out / 'bag', out / 'mission.rrd', self.info,
                                  opts.rerun == 'spawn')
        try:
            data = build_report(out / 'bag', out, self.info, wall_time_s=wall,
                                figures=opts.figures, problems=problems)
            data.update(self.timing())
            write_summary(data, out / 'summary.json')
            (out / 'processes.json').write_text(json.dumps(cpu, indent=2) + '\n')
        finally:
            if export is not None:
                export.join()  # also when the report failed: its error is the one raised
        if export is not None:
            finish_export(export, out / 'mission.rrd', f'scripts/report.sh {out} --rrd')
        if opts.foxglove:
            from swarm_tools.foxglove_export import export_foxglove
            export_foxglove(out / 'bag', out / 'foxglove.mcap', self.info)
        return data

    def timing(self) -> dict[str, float | None]:
        """startup_wall_s (launch to the world's first step), stepping_wall_s and
        stepping_real_time_factor (the steps alone), from the world's timing/sim_world.json;
        None where the world did not get that far."""
        t = read_timing(self.timing_dir, 'sim_world') or {}
        launched = getattr(self, 'launched', None)
        ready, sim, wall = t.get('ready_unix_s'), t.get('sim_s'), t.get('stepping_wall_s')
        return {'startup_wall_s': ready - launched if ready is not None and launched else None,
                'stepping_wall_s': wall,
                'stepping_real_time_factor': sim / wall if sim is not None and wall else None}


def print_summary(out: Path, data: dict) -> None:
    print(f'[mission] run folder: {out}')
    for key in ('scenario', 'agents', 'controller', 'mode', 'sim_time_s', 'wall_time_s',
                'real_time_factor', 'startup_wall_s', 'stepping_real_time_factor', 'steps',
                'converged_at_s', 'final_coverage_cost',
                'final_max_tracking_error_m', 'agents_lost', 'spray_started_at_s'):
        print(f'  {key}: {data.get(key)}')
    for who, d in (('swarm', data.get('dispersant')),
                   ('aircraft, same volume', data.get('aircraft_same_volume'))):
        if d and d.get('wasted_fraction') is not None:
            print(f"  dispersant ({who}): sprayed {d['sprayed_m3']:.4g} m^3, on oil "
                  f"{d['on_oil_m3']:.4g}, useful {d['useful_m3']:.4g}, wasted "
                  f"{100 * d['wasted_fraction']:.1f} %")


def agent_services(choice: str, agents: int) -> bool:
    """Whether agent containers serve their nodes' parameters: on, off, or auto (on up to
    SMALL_SWARM_UP_TO agents). Each agent's are 14 of its about 27 endpoints, and every
    endpoint costs every process a discovery and a graph update: at N = 300 they held the
    start (docs/performance.md, "Bigger swarms")."""
    return choice == 'on' or (choice == 'auto' and not large_swarm(agents))


def large_swarm_profile(env: dict[str, str], agents: int, out: Path) -> str | None:
    """Above SMALL_SWARM_UP_TO agents, the project's Fast DDS profile with the large swarm's
    writer heartbeat (swarm_profile.py), written to out/fastdds_profiles.xml and set in env;
    its path, or None (a small swarm, or a profile of the user's own, left as it is)."""
    given = env.get('FASTRTPS_DEFAULT_PROFILES_FILE')
    ours = checkout_root() / 'src' / 'swarm_common' / 'config' / 'fastdds_profiles.xml'
    if not large_swarm(agents) or given is None or Path(given).resolve() != ours.resolve():
        return None
    path = out / 'fastdds_profiles.xml'
    path.write_text(with_heartbeat(ours.read_text(), LARGE_SWARM_HEARTBEAT_S))
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)


def default_packing(agents: int, cores: int) -> int:
    """Agent nodes per process by default: one agent process per core. Measured on the 2-core
    machine (paper mission, 10 UAVs, 30 s, recorder on; docs/performance.md): K = 5 stepped
    1.4-1.5x real time against 1.1-1.3x for K = 1, started in 4.5 s against 9 s, and its agents
    took 234 MB of RSS against 1050 MB; K = 2, 3 and 10 fell in between."""
    return max(1, math.ceil(agents / max(1, cores)))


@dataclass(frozen=True)
class MissionOptions:
    """mission.sh's options beyond the scenario's, checked: everything a Run is told."""

    out: Path
    rerun: str = 'save'  # save | spawn | serve | off
    foxglove: bool = False
    figures: bool = True
    recorder: str = 'source'  # source: each node records what it sends; live: a recorder node
    record: str = 'full'  # the recording's profile: full | light
    bag_compression: str = 'zstd'
    max_bag_bytes: int = 0  # the recorder's max_bytes (0 = no limit)
    key_file: str | None = None  # the user's master key (None: a new one per run)
    agents_per_process: int = 1  # K agent nodes per process
    agent_services: bool = True  # agent containers serve their nodes' parameters
    discovery: tuple[str, int] | None = None  # a Fast DDS Discovery Server this run starts


def add_run_options(ap) -> None:
    """The options of a run's processes and outputs (mission.sh only)."""
    ap.add_argument('--rerun', default='save', choices=('save', 'spawn', 'serve', 'off'),
                    help='Rerun recording of the run: save mission.rrd (default), also spawn '
                    'a viewer, serve it live to a browser (Rerun\'s web viewer on a loopback '
                    'port it prints; after the run it serves until Ctrl-C), or off')
    ap.add_argument('--foxglove', default='off', choices=('save', 'off'),
                    help='also write foxglove.mcap (Foxglove\'s own schemas: the map, the world '
                    'map when geo-referenced, plots, the agents\' table) and '
                    'foxglove_layout.json; default off (a second pass over the bag; '
                    'scripts/report.sh RUN_DIR --foxglove writes them later)')
    ap.add_argument('--key-file', metavar='FILE',
                    help='master key of the run (64 hex digits, mode 600), for runs whose nodes '
                    'span several hosts; default: a new key in the run folder')
    ap.add_argument('--agents-per-process', type=int, default=0, metavar='K',
                    help='host K agent nodes in each agent process (containers, each node its '
                    'own namespace, parameters and state, talking over DDS only); 1: one '
                    'process per UAV; default 0: one agent process per CPU core, '
                    'ceil(agents / cores)')
    ap.add_argument('--agent-services', default='auto', choices=('auto', 'on', 'off'),
                    help='rclpy\'s parameter services (ros2 param get/list/describe) on the '
                    'agent nodes of containers: default auto = on up to '
                    f'{SMALL_SWARM_UP_TO} agents, off above (they are half of an agent\'s DDS '
                    'endpoints, and endpoints are what a large swarm\'s start-up pays for); '
                    'a one-agent process always has them; params.yaml holds every value')
    ap.add_argument('--discovery-server', metavar='ADDR[:PORT]',
                    help='start a Fast DDS Discovery Server on ADDR:PORT (port 11811 if not '
                    'given) and make every node its super client, for runs whose nodes span '
                    'hosts: start those with ROS_DISCOVERY_SERVER=ADDR:PORT '
                    'ROS_SUPER_CLIENT=TRUE (scripts/discovery_server.sh runs one alone)')
    ap.add_argument('--recorder', default='source', choices=('source', 'live'),
                    help='how the bag is made: source (default: every node appends what it '
                    'publishes to its own part, merged into bag/ at the end: no second '
                    'delivery of every message) or live (a recorder node subscribes to every '
                    'contract topic, as record.sh does)')
    ap.add_argument('--record', default='full', choices=('full', 'light'),
                    help='what the bag holds: full (default: every contract topic) or light '
                    '(no per-step odom and commands, no beacons; the report, figures and Rerun '
                    'still work, the chattering figures do not)')
    ap.add_argument('--figures', default='on', choices=('on', 'off'),
                    help='draw figures/ after the run (default on; off saves about 5 s per run, '
                    'for sweeps: scripts/report.sh RUN_DIR draws them later from the bag)')
    ap.add_argument('--bag-compression', default='zstd', choices=('zstd', 'none'),
                    help='MCAP chunk compression of the bag (default zstd)')
    ap.add_argument('--max-bag-bytes', type=int, default=0, metavar='N',
                    help='fail the run (exit 1) once the bag would grow past N bytes of '
                    'messages, like on a full disk; recording at the source, once a '
                    "process's part would (default 0: no limit)")


def mission_options(args, sc: Scenario, root: Path) -> MissionOptions:
    """The checked options; ConfigError names the option that is wrong."""
    if args.agents_per_process < 0:
        raise ConfigError(f'--agents-per-process {args.agents_per_process}: must be >= 1 (or '
                          f'0: one agent process per core)')
    if args.max_bag_bytes < 0:
        raise ConfigError(f'--max-bag-bytes {args.max_bag_bytes}: must be >= 0')
    step_path()  # the nodes' environment, checked before any node starts
    radio_readers()
    if args.key_file is not None:
        try:
            read_key_file(args.key_file)
        except ConfigError as exc:
            raise ConfigError(f'--key-file: {exc}') from None
    discovery = None
    if args.discovery_server is not None:
        try:
            discovery = parse_server(args.discovery_server)
            server_argv(*discovery)
        except ConfigError as exc:
            raise ConfigError(f'--discovery-server: {exc}') from None
    out = run_dir(args, sc, root)
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"--out '{out}' exists and is not empty: choose a new folder")
    return MissionOptions(
        out=out, rerun=args.rerun, foxglove=args.foxglove == 'save',
        figures=args.figures == 'on', recorder=args.recorder, record=args.record,
        bag_compression=args.bag_compression,
        max_bag_bytes=args.max_bag_bytes, key_file=args.key_file,
        agents_per_process=args.agents_per_process or default_packing(
            sc.mission.agents, os.cpu_count() or 1), discovery=discovery,
        agent_services=agent_services(args.agent_services, sc.mission.agents))


def claim_domain() -> Any:
    """A free ROS_DOMAIN_ID for this run unless the user set one: the lock, held (open) for the
    whole run, or None."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' in os.environ:
        return None
    domain, lock = claim_free_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    print(f'[mission] ROS_DOMAIN_ID={domain} (a free one; set ROS_DOMAIN_ID to choose)',
          flush=True)
    return lock


def fly(sc: Scenario, opts: MissionOptions, domain_lock: Any) -> bool:
    """The mission from start to the written run folder; True when it completed."""
    if opts.discovery is not None:
        os.environ.update(client_env(*opts.discovery))  # the nodes and the progress reader
    run = Run(sc, opts)
    if domain_lock is not None:  # the domain stays taken until the last node has exited
        run.keep_fds = (domain_lock.fileno(),)
    run.prepare()

    def on_signal(signum, frame):  # noqa: ARG001
        run.interrupted = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    k = opts.agents_per_process
    print(f'[mission] {sc.name}: {sc.mission.agents} agents '
          f'({math.ceil(sc.mission.agents / k)} agent process(es) of up to {k}), '
          f'{sc.agent.controller}, {sc.world.mode}, {sc.world.duration:.0f} s; run '
          f'folder {opts.out}', flush=True)
    wall0 = time.monotonic()
    progress = None
    ok = False
    try:
        run.start()
        progress = Progress(sc, run.auth)
        ok = run.watch(progress)
    except RuntimeError as exc:
        print(f'\n[mission] ERROR: {exc}', file=sys.stderr, flush=True)
    finally:
        if progress is not None:
            progress.close()
        cpu = run.stop()
    data = run.report(time.monotonic() - wall0, cpu)
    print_summary(opts.out, data)
    if run.recording_failed and ok:
        print(f'[mission] ERROR: {run.recording_failed}: the bag may be incomplete',
              file=sys.stderr, flush=True)
        ok = False
    if run.viewer is not None:
        if not run.interrupted:
            print(f'[mission] serving the run at {run.viewer.page_url} until Ctrl-C',
                  flush=True)
            while not run.interrupted:  # SIGINT / SIGTERM set it (on_signal)
                time.sleep(0.2)
        run.stop_viewer()
    return ok


def main(argv: list[str] | None = None) -> None:
    """Parse, validate (exit 2 naming what is wrong, before anything starts), fly."""
    args, sc = parse_mission_args('mission.sh', __doc__, argv, add_run_options)
    try:
        opts = mission_options(args, sc, Path(os.environ.get('SPILL_ROOT', os.getcwd())))
        domain_lock = claim_domain()
    except (ConfigError, RuntimeError) as exc:
        print(f'mission.sh: {exc}', file=sys.stderr)
        sys.exit(2)
    ok = fly(sc, opts, domain_lock)
    del domain_lock
    # Without the interpreter's teardown: the run folder is written, every child reaped, the
    # progress node's context shut down and the export joined; what is left is freeing
    # rclpy's, numpy's and rosbags' modules, 0.2 s of every run's end.
    exit_now(0 if ok else 1)
