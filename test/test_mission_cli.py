"""mission.sh refuses bad arguments before starting anything, naming what was wrong, takes
awkward paths, and fails a mission in which no agent flew."""
import json
import os
import subprocess

import time

import pytest

from rosproc import ROOT

pytestmark = pytest.mark.integration  # every test here runs mission.sh


@pytest.mark.parametrize('args,needle', [
    (['--scenario', 'no_such_scenario'], "unknown scenario 'no_such_scenario'"),
    (['--agents', '0'], '--agents 0'),
    (['--agents', '5000'], "'agents' = 5000 is outside the allowed range"),
    (['--controller', 'pid'], "--controller 'pid'"),
    (['--mode', 'fast'], "--mode 'fast'"),
    (['--duration', '-3'], '--duration -3'),
    (['--scenario', '/nonexistent/file.yaml'], 'does not exist'),
    (['--set', 'workspace=[0,"a"]'], "parameter 'workspace' = [0, 'a'] has type mixed array"),
    (['--set', 'initial_layout=positions'], "'initial_positions' has 2 values: need 2 x agents"),
    (['--set', 'source=netcdf_grid'], "parameter 'input_file' is empty"),
    (['--set', 'initial_box=[1,2]'], "parameter 'initial_box' needs 4 values"),
    (['--set', 'tolerance='], "parameter 'tolerance' = None has type NoneType"),
    (['--set', 'dynamics=single_integrator'], "'disturbance_alpha' = 0.5 is the acceleration"),
    (['--controller', 'smc_smooth', '--set', 'sta_k2=-1'], "'sta_k2' = -1.0 is outside"),
    (['--key-file', '/nonexistent/run.key'], "--key-file: parameter 'auth_key_file' = "
                                             "'/nonexistent/run.key': cannot read it"),
    (['--key-file', str(ROOT / 'README.md')], 'chmod 600'),
    (['--agents-per-process', '-1'], '--agents-per-process -1: must be >= 1'),
    (['--agents', '2', '--set', 'body_radius=0.3', '--set', 'initial_positions=[5,5,5.4,5]'],
     'agents 0 and 1 are 0.4 m apart, their bodies overlap'),
    (['--set', 'initial_box=[18,18,28,28]'], "'initial_box' = [18.0, 18.0, 28.0, 28.0] is not "
                                             'inside the workspace'),
    # Sensing runs (issue 40): the sensor, the forecast and the prior.
    (['--set', 'knowledge=none', '--set', 'sensor_fov=180'], "'sensor_fov' = 180.0 is outside"),
    (['--set', 'knowledge=none', '--set', 'spray_height=30', '--set', 'sensor_fov=120'],
     "'sensor_fov' = 120.0 deg: at spray_height 30.0 m the footprint is 103.9 m wide, wider "
     'than the workspace'),
    (['--set', 'knowledge=forecast', '--set', 'forecast_period=0'], "'forecast_period' = 0.0 is "
                                                                    'outside'),
    (['--set', 'knowledge=none', '--set', 'sensor_false_positive=1.5'],
     "'sensor_false_positive' = 1.5 is outside"),
    (['--scenario', 'openoil_huntington', '--set', 'knowledge=forecast'],
     "'knowledge' = 'forecast' needs the analytic point sources"),
    (['--set', 'knowledge=psychic'], "'knowledge' = 'psychic'"),
])
def test_bad_arguments_are_refused_before_anything_starts(tmp_path, args, needle):
    out = tmp_path / 'run'
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out), *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle in r.stderr
    assert not out.exists()  # nothing was started or written


@pytest.mark.parametrize('env, needle', [
    ({'SPILL_RADIO_READERS': 'shared'}, "SPILL_RADIO_READERS = 'shared': expected one of"),
    ({'SPILL_STEP_PATH': 'fast'}, "SPILL_STEP_PATH = 'fast': expected one of"),
])
def test_a_bad_node_environment_is_refused_before_anything_starts(tmp_path, env, needle):
    out = tmp_path / 'run'
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out)],
                       capture_output=True, text=True, timeout=120, env={**os.environ, **env})
    assert r.returncode == 2, r.stdout + r.stderr
    assert needle in r.stderr
    assert not out.exists()  # no container waited out start_timeout with a refused value


def test_malformed_scenario_file_is_refused_naming_the_parameter(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text((ROOT / 'src/swarm_mission/scenarios/paper_table1.yaml').read_text()
                   .replace('rho_oil: 850.0', 'rho_oil: 1200.0'))
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--scenario', str(bad),
                        '--out', str(tmp_path / 'run')], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and 'rho_oil' in r.stderr
    bad.write_text('sim_world: [1, 2\n')
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--scenario', str(bad),
                        '--out', str(tmp_path / 'run')], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and 'not valid YAML' in r.stderr


def test_more_agents_than_the_workspace_holds_are_refused(tmp_path):
    small = tmp_path / 'small.yaml'
    small.write_text((ROOT / 'src/swarm_mission/scenarios/paper_table1.yaml').read_text().replace(
        'workspace: [0.0, 0.0, 20.0, 0.0, 20.0, 20.0, 0.0, 20.0]',
        'workspace: [0.0, 0.0, 2.0, 0.0, 2.0, 2.0, 0.0, 2.0]'))
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--scenario', str(small),
                        '--agents', '20', '--out', str(tmp_path / 'run')], capture_output=True,
                       text=True, timeout=120)
    # 4 m^2 / (pi 0.268^2) = 17 spray discs.
    assert r.returncode == 2 and "'agents' = 20 exceeds the 17" in r.stderr, r.stderr


def test_an_out_path_with_yaml_special_characters_is_kept_whole(procs, tmp_path):
    from missions import run_mission
    out = tmp_path / 'a #b: c'
    run_mission(procs, out, '--agents', '2', '--duration', '1.0', '--rerun', 'off')
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert json.loads((out / 'summary.json').read_text())['steps'] == 50


def test_a_mission_in_which_no_agent_flew_fails_and_says_why(procs, tmp_path):
    out = tmp_path / 'none'
    # Agents that cannot be ready in the world's 0.1 s: on the tiled radio (a range) each
    # listens join_listen in full, 30 s here (untiled, the quiet listen of 0.1 s can let an
    # agent fly within the world's wait: a CI run of 0.27.0 flew).
    proc = procs.spawn(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out),
                        '--agents', '2', '--duration', '1.0', '--rerun', 'off', '--set',
                        'start_timeout=0.1', '--set', 'radio_range=4.0', '--set',
                        'join_listen=30.0'], name='mission-none')
    assert proc.wait_exit(120.0) == 1, proc.output()
    assert 'no agent flew: none was ready within start_timeout = 0.1 s' in proc.output()


def test_container_agent_ids_are_checked_before_anything_starts():
    from swarm_common.errors import ConfigError
    from uav_agent.container import agent_ids
    assert agent_ids(['--agent-ids', '3,1', '--ros-args', '-p', 'x:=1']) == (
        [3, 1], ['--ros-args', '-p', 'x:=1'])
    assert agent_ids(['--agent-ids=0']) == ([0], [])
    for bad in (['--ros-args'], ['--agent-ids', '1,1'], ['--agent-ids', 'a'],
                ['--agent-ids', '-1'], ['--agent-ids', '']):
        with pytest.raises(ConfigError, match='--agent-ids'):
            agent_ids(bad)


def test_agent_parameter_services_are_on_up_to_a_hundred_agents_unless_asked_otherwise():
    from swarm_common.errors import ConfigError
    from swarm_mission.mission_cli import agent_services
    from uav_agent.container import parameter_services
    assert [agent_services('auto', n) for n in (1, 100, 101, 300)] == [True, True, False, False]
    assert agent_services('on', 300) and not agent_services('off', 2)
    assert parameter_services(['--parameter-services', 'off', '--ros-args']) == (
        False, ['--ros-args'])
    assert parameter_services(['--parameter-services=on']) == (True, [])
    assert parameter_services(['--ros-args']) == (True, ['--ros-args'])
    with pytest.raises(ConfigError, match='--parameter-services'):
        parameter_services(['--parameter-services', 'maybe'])


def test_a_container_without_parameter_services_has_none_of_them_and_one_with_has_them():
    """Real rclpy nodes of the container's own factory: without services an agent holds none
    of rclpy's seven (six parameter services and the type description one)."""
    import rclpy
    from uav_agent.container import make_nodes
    rclpy.init(args=['spill', '--ros-args', '-p', 'agents:=2'])
    try:
        lean, full = make_nodes([0], services=False)[0], make_nodes([1], services=True)[0]
        try:
            def services(ns: str) -> set[str]:  # from the graph, as `ros2 service list` sees it
                return {name for name, _ in full.get_service_names_and_types_by_node(
                    'uav_agent', ns)}
            want = {'/uav_1/uav_agent/get_parameters', '/uav_1/uav_agent/describe_parameters',
                    '/uav_1/uav_agent/get_type_description'}
            deadline = time.monotonic() + 20.0
            while not want <= services('/uav_1') and time.monotonic() < deadline:
                rclpy.spin_once(full, timeout_sec=0.05)
            assert want <= services('/uav_1')
            assert services('/uav_0') == set()
            # Its parameters are still declared and read as before.
            assert lean.get_parameter('peer_timeout').value == 5.0
        finally:
            lean.destroy_node()
            full.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_removal_with_a_source_it_cannot_follow_is_refused_before_anything_starts(tmp_path):
    outline = tmp_path / 'slick.geojson'
    outline.write_text('{"type": "Polygon", "coordinates": [[[0, 0], [0.0001, 0], [0.0001, '
                       '0.0001], [0, 0.0001], [0, 0]]]}')
    out = tmp_path / 'run'
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out),
                        '--set', f'initial_slick={outline}'], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "parameter 'removal' is true but the spill is an initial_slick outline" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize('text', ['2486456885070e66', '12345678', '0x1f', 'true', '1.5', '~'])
def test_a_string_parameter_that_reads_as_a_number_reaches_the_node_as_that_string(
        tmp_path, domain_id, text):
    """write_params quotes every string: rcl's own parser (not PyYAML) types a plain scalar by
    trying int, then double, so a run id 2486456885070e66 reached a node as 2.48e+78 and a CI
    run's spill model refused it."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from swarm_mission.scenario import load_scenario, write_params
    params = tmp_path / 'params.yaml'
    write_params(load_scenario('paper_table1'), params,
                 {'auth_key_file': f'/tmp/{text}', 'run_id': text})
    ctx = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(params)], context=ctx,
               domain_id=domain_id)
    try:
        node = Node('spill_model', context=ctx)  # '/**' reaches every node
        got = [node.declare_parameter(name, '').value for name in ('run_id', 'auth_key_file')]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert got == [text, f'/tmp/{text}']


def test_the_domain_stays_claimed_while_a_node_of_the_run_lives(tmp_path):
    """mission.sh's domain lock is kept open in every node it starts: a SIGKILLed launcher
    releases the domain only once its last node has exited, so the next mission does not share
    a domain with the leftovers of the last."""
    import signal
    import sys

    from swarm_mission.launch import Process, claim_free_domain
    spare = range(231, 232)  # not one of mission.sh's own DOMAINS: no run of this machine
    domain, lock = claim_free_domain(spare)
    node = Process('holder', [sys.executable, '-c', 'import signal; signal.pause()'], tmp_path,
                   keep_fds=(lock.fileno(),))
    try:
        lock.close()  # as a killed launcher's would be
        with pytest.raises(RuntimeError, match='every ROS_DOMAIN_ID in 231..231 is held'):
            claim_free_domain(spare)
    finally:
        node.signal(signal.SIGKILL)
        node.popen.wait(10.0)
    again, lock = claim_free_domain(spare)
    lock.close()
    assert domain == again == 231


def test_the_domain_lock_directory_and_files_are_never_followed_through_links(tmp_path,
                                                                             monkeypatch):
    """Issue 27: the lock directory is this user's own 0700 directory; a planted link (the
    directory, or a lock file in it) is refused with a message naming it, exit 2 in
    mission.sh, and nothing is written through it."""
    from swarm_common.errors import ConfigError
    from swarm_mission.launch import claim_free_domain
    spare = range(232, 233)
    monkeypatch.setenv('XDG_RUNTIME_DIR', str(tmp_path))
    domain, lock = claim_free_domain(spare)
    lock.close()
    root = tmp_path / 'spill-swarm'
    assert domain == 232 and os.stat(root).st_mode & 0o777 == 0o700
    victim = tmp_path / 'victim'
    victim.write_text('precious\n')
    (root / 'domain-232.lock').unlink()
    (root / 'domain-232.lock').symlink_to(victim)
    with pytest.raises(ConfigError, match=r'the domain lock = .*domain-232.lock.*symbolic link'):
        claim_free_domain(spare)
    assert victim.read_text() == 'precious\n'
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    monkeypatch.setenv('XDG_RUNTIME_DIR', str(elsewhere))
    (elsewhere / 'spill-swarm').symlink_to(root)
    with pytest.raises(ConfigError, match=r'domain-lock directory .*not a directory'):
        claim_free_domain(spare)
    (elsewhere / 'spill-swarm').unlink()
    (elsewhere / 'spill-swarm').mkdir(mode=0o777)
    os.chmod(elsewhere / 'spill-swarm', 0o777)
    with pytest.raises(ConfigError, match=r'writable by group or others'):
        claim_free_domain(spare)


def test_a_large_swarm_runs_on_the_projects_profile_with_a_one_second_heartbeat(tmp_path):
    import xml.dom.minidom
    from swarm_mission.mission_cli import large_swarm_profile
    ours = ROOT / 'src' / 'swarm_common' / 'config' / 'fastdds_profiles.xml'
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(ours), 'SPILL_ROOT': str(ROOT)}
    assert large_swarm_profile(dict(env), 100, tmp_path) is None  # a small swarm: as it is
    got = large_swarm_profile(env, 101, tmp_path)
    assert got == env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'fastdds_profiles.xml')
    doc = xml.dom.minidom.parse(got)  # still a profile Fast DDS can read
    (period,) = doc.getElementsByTagName('heartbeatPeriod')
    assert [period.getElementsByTagName(t)[0].firstChild.data for t in ('sec', 'nanosec')] == [
        '1', '0']
    # The rest is the project's profile, unchanged.
    (ours_period,) = xml.dom.minidom.parse(str(ours)).getElementsByTagName('heartbeatPeriod')
    assert ours_period.getElementsByTagName('nanosec')[0].firstChild.data == '100000000'
    assert len(doc.getElementsByTagName('max_samples')) == 1
    (piggyback,) = doc.getElementsByTagName('disable_heartbeat_piggyback')
    assert piggyback.firstChild.data == 'true'
    # A profile of the user's own is theirs to tune.
    mine = tmp_path / 'mine.xml'
    mine.write_text(ours.read_text())
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(mine), 'SPILL_ROOT': str(ROOT)}
    assert large_swarm_profile(env, 300, tmp_path / 'x') is None
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(mine)


def test_a_heartbeat_is_set_in_a_profile_that_has_exactly_one():
    from swarm_common.errors import ConfigError
    from swarm_mission.swarm_profile import with_heartbeat
    one = '<a><heartbeatPeriod><sec>0</sec><nanosec>5</nanosec></heartbeatPeriod></a>'
    assert with_heartbeat(one, 2.5) == ('<a><heartbeatPeriod><sec>2</sec><nanosec>500000000'
                                        '</nanosec></heartbeatPeriod></a>')
    for bad in ('<a/>', one + one):
        with pytest.raises(ConfigError, match='heartbeatPeriod'):
            with_heartbeat(bad, 1.0)


def test_a_mission_stopped_with_ctrl_c_reports_what_was_flown(procs, ros, tmp_path):
    """SIGINT to mission.sh mid-flight (a user's Ctrl-C reaches it alone: its nodes run in
    sessions of their own): it stops every process, exits 1, and the run folder reports the
    start-up and the steps flown up to then, with the world's own timing of them."""
    import signal
    from faultkit import SimWatch
    out = tmp_path / 'stopped'
    mission = procs.spawn(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out),
                           '--agents', '4', '--duration', '600', '--rerun', 'off',
                           '--figures', 'off'], name='mission-stopped')
    sim = SimWatch(ros)
    sim.wait_t(3.0, timeout=120.0)
    mission.signal_group(signal.SIGINT)
    assert mission.wait_exit(120.0) == 1, mission.output()[-3000:]
    assert '[mission] interrupted: stopping every process' in mission.output()
    summary = json.loads((out / 'summary.json').read_text())
    timing = json.loads((out / 'timing' / 'sim_world.json').read_text())
    assert 3.0 <= summary['sim_time_s'] < 600.0
    # The run ends where the world's sealed clock says it stopped, not at the last field
    # boundary before (whose end refused the steps after it as outside the run).
    assert timing['sim_s'] == pytest.approx(summary['sim_time_s'], abs=1e-9)
    assert timing['steps'] == round(50 * timing['sim_s'])  # 50 Hz control
    assert summary['bag_skipped'] == {}
    assert summary['steps'] == pytest.approx(timing['steps'], abs=5)  # the last metrics'
    assert 'stopped at sim' in (out / 'logs' / 'sim_world.log').read_text()
    assert 0.0 < summary['startup_wall_s'] < summary['wall_time_s']
    assert summary['stepping_real_time_factor'] == pytest.approx(
        timing['sim_s'] / timing['stepping_wall_s'])
    assert summary['agents_lost'] == []
