"""One writer per loop topic (vswt_common.writers): the line a second writer gets."""

from vswt_common.writers import UNKNOWN_NAME, names_known, stray_writers


def test_one_writer_is_no_problem():
    assert stray_writers('/command', []) is None
    assert stray_writers('/command', [(b'\x01' * 16, '/', 'swtc')]) is None
    # the same endpoint listed twice is still one writer
    assert stray_writers('/command', [(b'\x01' * 16, '/', 'swtc')] * 2) is None


def test_a_second_writer_is_named_with_the_first():
    line = stray_writers('/command', [(b'\x01' * 16, '/', 'swtc'),
                                      (b'\x02' * 16, '/', 'swtc_example')], '42')
    assert line.startswith("/command has 2 writers, nodes '/swtc' and '/swtc_example': ")
    assert 'ROS_DOMAIN_ID 42' in line
    # two nodes of one name are two writers too
    line = stray_writers('/rotor_speed', [(b'\x01' * 16, '/', 'plant'),
                                          (b'\x02' * 16, '/b', 'plant')])
    assert "nodes '/b/plant' and '/plant'" in line, line


def test_a_writer_not_yet_named():
    writers = [(b'\x01' * 16, '/', 'plant'),
               (b'\x02' * 16, '_NODE_NAMESPACE_UNKNOWN_', UNKNOWN_NAME)]
    assert not names_known(writers)
    assert names_known(writers[:1])
    line = stray_writers('/rotor_speed', writers)
    assert "nodes '/plant' and an unnamed node" in line, line
