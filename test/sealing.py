"""Test helpers for authenticated runs: the run key of a run folder, a key for hand-started
nodes, and publishing a message sealed as the run's nodes seal theirs."""
from __future__ import annotations

from pathlib import Path

import yaml
from rclpy.serialization import serialize_message

from swarm_common.auth import RunAuth, run_auth_params


def run_auth(out: Path) -> RunAuth:
    """The run key of a mission.sh run folder (its params.yaml names the key file)."""
    doc = yaml.safe_load((out / 'params.yaml').read_text())
    return RunAuth.from_params(doc['/**']['ros__parameters'])


def key_args(folder: Path) -> tuple[list[str], RunAuth]:
    """--ros-args -p pairs giving a hand-started node a new run key in folder, and that key.
    The values are single-quoted: rcl types a -p value as YAML, so a run id of hex digits alone
    (6352618242485658, in a CI run) or of digits and an e arrived as a number and the node
    refused it."""
    folder.mkdir(parents=True, exist_ok=True)
    p = run_auth_params(folder)
    return (['-p', f"auth_key_file:='{p['auth_key_file']}'", '-p', f"run_id:='{p['run_id']}'"],
            RunAuth.from_params(p))


def publish_sealed(pub, auth: RunAuth, msg) -> bytes:
    """Publish msg (a message or its serialised bytes) with the run's code for pub's topic."""
    data = msg if isinstance(msg, bytes) else serialize_message(msg)
    sealed = auth.topic(pub.topic_name).seal(data)
    pub.publish(sealed)
    return sealed
