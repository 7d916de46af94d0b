"""One room per role: imports run one way between the packages, the world pulls in none of the
tools' libraries, pure modules never import rclpy, and package.xml names what is imported."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from rosproc import ROOT

# Lowest first: a package may import only packages before it in this list.
ORDER = ['swarm_wake', 'swarm_common', 'coverage_core', 'spill_model', 'uav_agent', 'sim_world', 'swarm_tools', 'swarm_mission']
# What deploying the world node must not pull in.
TOOL_LIBRARIES = {'rerun', 'matplotlib', 'rosbags', 'psutil'}
# Modules that talk to rclpy: the nodes, the node plumbing, the mission's progress reader and
# the bench (it measures the executors).
RCLPY_MODULES = {'world_node', 'spill_model_node', 'agent_node', 'recorder', 'player',
                 'rerun_bridge', 'lean_executor', 'node_main', 'params', 'qos', 'wire',
                 'mission_cli', 'bench', 'bench_wake', 'bench_fanout', 'sealed', 'tile_radio',
                 'hello', 'shared_readers'}


def modules(pkg: str) -> list[Path]:
    return sorted((ROOT / 'src' / pkg / pkg).glob('*.py'))


def imported(path: Path) -> set[str]:
    """Top-level names of every module path imports (anywhere in the file)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


@pytest.mark.parametrize('pkg', ORDER)
def test_imports_run_one_way(pkg):
    above = set(ORDER[ORDER.index(pkg) + 1:])
    for path in modules(pkg):
        wrong = imported(path) & above
        assert not wrong, f'{path.relative_to(ROOT)} imports {sorted(wrong)}, above {pkg}'


def test_the_world_imports_no_tool_library():
    for pkg in ('swarm_common', 'coverage_core', 'spill_model', 'uav_agent', 'sim_world'):
        for path in modules(pkg):
            wrong = imported(path) & TOOL_LIBRARIES
            assert not wrong, f'{path.relative_to(ROOT)} imports {sorted(wrong)}'


def test_pure_modules_never_import_rclpy():
    for pkg in ORDER:
        for path in modules(pkg):
            if path.stem not in RCLPY_MODULES:
                assert 'rclpy' not in imported(path), f'{path.relative_to(ROOT)} imports rclpy'


@pytest.mark.parametrize('pkg', ORDER)
def test_package_xml_names_every_project_package_imported(pkg):
    xml = (ROOT / 'src' / pkg / 'package.xml').read_text()
    deps = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', xml))
    used = set().union(*(imported(p) for p in modules(pkg))) & (set(ORDER) | {'coverage_msgs'})
    assert used - {pkg} <= deps, f'{pkg}/package.xml lacks {sorted(used - {pkg} - deps)}'
    assert not (deps & set(ORDER)) - used, f'{pkg}/package.xml names unused ' \
                                           f'{sorted((deps & set(ORDER)) - used)}'
