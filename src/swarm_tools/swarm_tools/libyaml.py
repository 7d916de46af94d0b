"""ruamel.yaml's YAML as rosbags (0.11.9) uses it, parsed and emitted by libyaml (PyYAML's C
loader and dumper). Pure.

rosbags reads and writes metadata.yaml, and the QoS text of every topic, with ruamel's
pure-Python safe loader and dumper: a third of a merge (a dump per topic and at close) and half
a second of every bag opened. The documents are plain maps, lists, strings, numbers and nulls,
the same under both; keys are sorted on output, as ruamel's safe dumper sorts them.
"""
from __future__ import annotations

from typing import Any, TextIO

import yaml
from ruamel.yaml.error import YAMLError


class LibYaml:
    """YAML(typ='safe') as rosbags calls it: default_flow_style, dump(data, stream), load."""

    def __init__(self, typ: str = 'safe', **_: Any) -> None:
        self.default_flow_style = False

    def dump(self, data: Any, stream: TextIO) -> None:
        yaml.dump(data, stream, Dumper=yaml.CSafeDumper, sort_keys=True,
                  default_flow_style=self.default_flow_style)

    def load(self, text: str) -> Any:
        try:
            return yaml.load(text, Loader=yaml.CSafeLoader)
        except yaml.YAMLError as exc:  # rosbags catches ruamel's error and names the file
            raise YAMLError(str(exc)) from None


def use_libyaml() -> None:
    """rosbags' rosbag2 reader and writer on LibYaml, for this process."""
    import rosbags.rosbag2.reader as reader
    import rosbags.rosbag2.writer as writer
    for module in (reader, writer):
        if getattr(module, 'YAML', None) is not None:
            module.YAML = LibYaml
