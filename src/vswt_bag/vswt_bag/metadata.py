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

#: Deepest nesting of lists and mappings read from a bag's YAML (metadata.yaml, a QoS
#: profile text): rosbag2 writes 5 levels.
MAX_YAML_DEPTH = 64


class YamlTooDeep(yaml.YAMLError):
    """A YAML text nests lists or mappings deeper than :data:`MAX_YAML_DEPTH`."""


class _DepthLimitedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing nodes nested deeper than :data:`MAX_YAML_DEPTH`.

    PyYAML composes nested nodes by recursion: a text nested thousands of levels deep ends
    in a RecursionError at a depth that depends on the caller's stack. Counted here, the
    refusal is the same on every call, and comes before the recursion goes deep.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        """Compose one node, as PyYAML does, one level deeper than its parent."""
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlTooDeep(f'lists or mappings nested deeper than {MAX_YAML_DEPTH} '
                                  f'levels at line {mark.line + 1}')
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_yaml_text(text: str) -> Any:
    """Return the data of a YAML text of a bag (safe types only).

    Raises
    ------
    yaml.YAMLError
        The text is not YAML, or nests lists or mappings deeper than
        :data:`MAX_YAML_DEPTH` (:class:`YamlTooDeep`).
    """
    loader = _DepthLimitedLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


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


