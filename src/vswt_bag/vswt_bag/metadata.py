"""rosbag2 metadata: format constants and metadata.yaml emission (rosbag2 Jazzy, version 9)."""

from __future__ import annotations

from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER

METADATA_FILENAME = 'metadata.yaml'
METADATA_VERSION = 9
STORAGE_ID = 'mcap'
ROS_DISTRO = 'jazzy'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
PROFILE = 'ros2'
LIBRARY = f'vswt_bag; {LIBRARY_IDENTIFIER}'
DEFAULT_CHUNK_SIZE = 256 * 1024
DEFAULT_FLUSH_INTERVAL_S = 1.0

#: RMW_DURATION_INFINITE ({sec: 9223372036, nsec: 854775807}) in nanoseconds (INT64_MAX).
DURATION_INFINITE_NS = 2**63 - 1
TIME_MAX_NS = 2**63 - 1  # rosbag2's starting_time of a bag without messages
MCAP_MAGIC = b'\x89MCAP0\r\n'


# --------------------------------------------------------------------------------------------
# YAML emission for metadata.yaml (close to yaml-cpp's layout; any YAML reader agrees)
# --------------------------------------------------------------------------------------------


class _MetadataDumper(yaml.SafeDumper):
    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:  # noqa: D102
        return super().increase_indent(flow, False)


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.ScalarNode:
    if data == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', '', style='"')
    return dumper.represent_scalar('tag:yaml.org,2002:str', data)


def _represent_none(dumper: yaml.SafeDumper, data: None) -> yaml.ScalarNode:
    return dumper.represent_scalar('tag:yaml.org,2002:null', '~')


_MetadataDumper.add_representer(str, _represent_str)
_MetadataDumper.add_representer(type(None), _represent_none)


def dump_metadata_yaml(data: Any) -> str:
    """YAML text of ``data`` laid out as rosbag2 (yaml-cpp) writes metadata.yaml."""
    return yaml.dump(
        data,
        Dumper=_MetadataDumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=True,
        width=2**31 - 1,
    )


