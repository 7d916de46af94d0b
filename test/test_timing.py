"""Timing files (pure): written whole, read back, and a missing or broken one reads as None."""
from swarm_common.timing import read_timing, write_timing
from swarm_mission.bench_floor import agent_ids


def test_timing_is_written_whole_and_read_back(tmp_path):
    write_timing(str(tmp_path / 'timing'), 'sim_world', {'steps': 3, 'stepping_wall_s': 0.5})
    assert read_timing(tmp_path / 'timing', 'sim_world') == {'steps': 3, 'stepping_wall_s': 0.5}
    assert [p.name for p in (tmp_path / 'timing').iterdir()] == ['sim_world.json']  # no temp


def test_no_folder_writes_nothing_and_a_missing_or_broken_file_reads_as_none(tmp_path):
    write_timing('', 'sim_world', {'steps': 1})
    assert read_timing(tmp_path, 'sim_world') is None
    (tmp_path / 'uav_0.json').write_text('{"steps": ')
    assert read_timing(tmp_path, 'uav_0') is None
    (tmp_path / 'uav_1.json').write_text('[1, 2]')
    assert read_timing(tmp_path, 'uav_1') is None


def test_a_launcher_process_name_says_which_agents_it_hosts():
    assert agent_ids('uav_0-149') == range(0, 150)
    assert agent_ids('uav_150-299') == range(150, 300)
    assert list(agent_ids('uav_7')) == [7]
