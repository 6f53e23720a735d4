"""config/foxglove/vswt.json references only topics and fields that exist."""

import json
import re
from pathlib import Path

import pytest

from vswt_common import topics

ROOT = Path(__file__).resolve().parents[2]
MSG_DIR = ROOT / 'src' / 'vswt_interfaces' / 'msg'
LAYOUT = ROOT / 'config' / 'foxglove' / 'vswt.json'

#: Every topic the live view can stream, with its message type (vswt_interfaces/msg/...).
TOPIC_TYPES = {
    topics.WIND: 'Wind', topics.ROTOR_SPEED: 'RotorSpeed', topics.COMMAND: 'Command',
    topics.STATE_ESTIMATE: 'StateEstimate', topics.DISTURBANCE_ESTIMATE: 'DisturbanceEstimate',
    topics.PLANT_STATE: 'PlantState', topics.TRUE_WIND: 'Wind',
}


def live_topic_types():
    from vswt_bringup.live import DERIVED_TOPICS
    return {**TOPIC_TYPES, **{t: ty.rsplit('/', 1)[-1] for t, ty in DERIVED_TOPICS.items()}}


def fields(type_name):
    """field -> (type, is_array) of a vswt_interfaces message, constants skipped."""
    out = {}
    for line in (MSG_DIR / f'{type_name}.msg').read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or '=' in line:
            continue
        ftype, name = line.split()[:2]
        out[name] = (ftype.split('[')[0], '[' in ftype)
    return out


def plot_paths(layout):
    for pid, cfg in layout['configById'].items():
        if pid.startswith('Plot!'):
            for p in cfg['paths']:
                yield pid, p['value']


def test_layout_panels_are_all_placed_and_every_path_resolves():
    layout = json.loads(LAYOUT.read_text())
    placed = set(re.findall(r'"(Plot![a-z]+)"', json.dumps(layout['layout'])))
    assert placed == set(layout['configById']), 'a panel is defined but not placed, or vice versa'
    known = live_topic_types()
    paths = list(plot_paths(layout))
    assert len(paths) >= 12
    for pid, path in paths:
        m = re.fullmatch(r'(/[a-z_/]+)\.([a-z_]+)(\[\d+\])?', path)
        assert m, f'{pid}: {path} is not topic.field[index]'
        topic, field, index = m.groups()
        assert topic in known, f'{pid}: {topic} is not a topic of the graph'
        fdefs = fields(known[topic])
        assert field in fdefs, f'{pid}: {known[topic]} has no field {field}'
        ftype, is_array = fdefs[field]
        assert ftype.startswith('float') or ftype == 'bool', f'{pid}: {path} is not numeric'
        assert is_array == bool(index), f'{pid}: {path} indexes a scalar or plots an array'


@pytest.mark.parametrize('path', ['/command.pitch_ref_deg', '/rotor_speed.rotor_speed',
                                  '/truth/plant_state.electrical_power', '/wind.wind_speed',
                                  '/truth/wind.wind_speed',
                                  '/live/rotor_speed_ref.rotor_speed'])
def test_the_view_shows_the_loop(path):
    assert path in [p for _, p in plot_paths(json.loads(LAYOUT.read_text()))]


def test_the_checker_would_catch_a_wrong_field():
    assert 'pitch_ref_deg' in fields('Command') and 'pitch_ref' not in fields('Command')
