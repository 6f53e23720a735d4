"""Tests of vswt_bag: message_definition: rosbag2 message definitions of a type and its fields."""

from __future__ import annotations

import os

import pytest
from bag_helpers import (
    BARE_HEADER_MSG,
    DURATION_MSG,
    HEADER_MSG,
    RICH_MSG,
    SEP,
    STAMPED_MSG,
    STRING_MSG,
    TIME_MSG,
)

from vswt_bag import (
    BagError,
    message_definition,
)

# ---------------------------------------------------------------------------------------------
# message_definition
# ---------------------------------------------------------------------------------------------


def test_message_definition_of_a_nested_type_is_the_rosbag2_concatenation(prefix):
    expected = (
        STAMPED_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
    )
    assert message_definition('vswt_test/msg/Stamped', [prefix]) == expected
    assert message_definition('vswt_test/Stamped', str(prefix)) == expected


def test_message_definition_follows_every_field_form_once_in_sorted_depth_first_order(prefix):
    # Rich's dependencies sorted: builtin_interfaces/Duration, std_msgs/Header,
    # vswt_test/Stamped (same package); Header brings Time; Stamped's Header is already there.
    expected = (
        RICH_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Duration\n'
        + DURATION_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
        + '\n'
        + SEP
        + 'MSG: vswt_test/Stamped\n'
        + STAMPED_MSG
    )
    assert message_definition('vswt_test/msg/Rich', [prefix]) == expected


def test_message_definition_maps_a_bare_header_to_std_msgs(prefix):
    expected = (
        BARE_HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: std_msgs/Header\n'
        + HEADER_MSG
        + '\n'
        + SEP
        + 'MSG: builtin_interfaces/Time\n'
        + TIME_MSG
    )
    assert message_definition('vswt_test/msg/BareHeader', [prefix]) == expected


def test_message_definition_of_a_builtin_only_type_is_its_text(prefix):
    assert message_definition('std_msgs/msg/String', [prefix]) == STRING_MSG


def test_message_definition_searches_dirs_in_order(prefix, tmp_path):
    other = tmp_path / 'other'
    (other / 'share' / 'std_msgs' / 'msg').mkdir(parents=True)
    (other / 'share' / 'std_msgs' / 'msg' / 'String.msg').write_text('string other\n')
    assert message_definition('std_msgs/msg/String', [other, prefix]) == 'string other\n'
    assert (
        message_definition('std_msgs/msg/String', os.pathsep.join([str(prefix), str(other)]))
        == STRING_MSG
    )


def test_message_definition_errors_name_the_type(prefix):
    with pytest.raises(BagError, match='vswt_test/msg/Missing.*share/vswt_test/msg/Missing.msg'):
        message_definition('vswt_test/msg/Missing', [prefix])
    (prefix / 'share' / 'vswt_test' / 'msg' / 'Broken.msg').write_text('vswt_test/Missing x\n')
    with pytest.raises(BagError, match='vswt_test/Missing'):
        message_definition('vswt_test/msg/Broken', [prefix])
    with pytest.raises(BagError, match='pkg/msg/Type'):
        message_definition('not a type', [prefix])
