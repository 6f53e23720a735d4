"""The one loader of recorded runs: a bag's topics as numpy series (ROS-free).

Every analysis (report, Table 1, Table 2, scenario sets, loads) reads a bag through
:func:`load_run`, which decodes the wanted fields of each topic with mcap-ros2-support from
the bag's own message definitions (:func:`vswt_bag.iter_decoded`), by header stamp.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import vswt_bag as bagmod
from vswt_common import topics
from vswt_common.state import STATE_NAMES

#: The 8 plant states (vswt_common.state), as decoded from plant_state and state_estimate.
STATE_FIELDS = STATE_NAMES

#: Fields decoded per topic: name -> width (1 scalar, n fixed array). Missing fields -> NaN,
#: except those of :data:`FALLBACK_FIELDS`.
TOPIC_FIELDS: dict[str, dict[str, int]] = {
    topics.WIND: {'wind_speed': 1},
    topics.ROTOR_SPEED: {'rotor_speed': 1},
    topics.COMMAND: {'pitch_ref_deg': 1, 'generator_torque_ref': 1},
    topics.PLANT_STATE: {**{f: 1 for f in STATE_FIELDS},
                         'wind_speed': 1, 'relative_wind_speed': 1, 'tip_speed_ratio': 1,
                         'power_coefficient': 1, 'aerodynamic_torque': 1,
                         'aerodynamic_power': 1, 'thrust_force': 1, 'electrical_power': 1,
                         'disturbance': 8, 'pitch_ref_deg': 1, 'generator_torque_ref': 1,
                         'command_saturated': 1},
    topics.STATE_ESTIMATE: {**{f: 1 for f in STATE_FIELDS}, 'innovation': 1},
    topics.DISTURBANCE_ESTIMATE: {'disturbance': 8, 'norm': 1},
    topics.STEP_TIMING: {'lateness_ms': 1, 'duration_ms': 1, 'overrun': 1},
}


#: A field a message of an older bag lacks -> the field that holds its value there: the
#: Wind of bags recorded before ``hub_wind_speed`` existed, when the plant felt the hub
#: point's wind (``wind_speed``).
FALLBACK_FIELDS = {'hub_wind_speed': 'wind_speed'}

NS = 1_000_000_000


@dataclass
class Series:
    """One topic: ``stamps`` [ns] (sorted, unique), ``time`` [s] and one array per field.

    ``time`` defaults to ``stamps * 1e-9``; :func:`load_run` with ``seconds='header'`` gives
    ``sec + nanosec * 1e-9`` of the header instead (the two differ by at most one ulp; the
    Table 2 and scenario-set figures are computed on the latter, as they always were).
    """

    stamps: np.ndarray
    values: dict[str, np.ndarray]
    time: np.ndarray = None  # type: ignore[assignment]  # set by __post_init__

    def __post_init__(self) -> None:
        if self.time is None:
            self.time = np.asarray(self.stamps) * 1e-9

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def __len__(self) -> int:
        return len(self.stamps)


@dataclass
class RunData:
    """The decoded topics of one bag and what is known about the bag."""

    bag: Path
    series: dict[str, Series]
    summary: Any
    controllers: list[str] = field(default_factory=list)

    def get(self, topic: str) -> Series | None:
        """Return the series of ``topic``, or None if it has no messages."""
        s = self.series.get(topic)
        return s if s is not None and len(s) else None


def _stamp_ns(msg) -> int | None:
    header = getattr(msg, 'header', None)
    stamp = getattr(header, 'stamp', None) if header is not None else None
    if stamp is None:
        return None
    return int(stamp.sec) * NS + int(stamp.nanosec)


def load_run(bag_dir: str | os.PathLike, wanted: dict[str, dict[str, int]] | None = None,
             *, seconds: str = 'ns') -> RunData:
    """Decode the wanted topics of a bag (ROS-free) into :class:`Series`, by header stamp.

    A stamp seen twice on one topic keeps the first message (a bag never holds duplicates
    unless it was recorded from two graphs). ``seconds``: ``'ns'`` gives ``time = stamps *
    1e-9``, ``'header'`` gives ``time = sec + nanosec * 1e-9`` (see :class:`Series`).
    Raises :class:`vswt_bag.BagError`.
    """
    if seconds not in ('ns', 'header'):
        raise ValueError(f"seconds={seconds!r}: choose 'ns' or 'header'")
    wanted = TOPIC_FIELDS if wanted is None else wanted
    summary = bagmod.read_bag_summary(bag_dir)
    present = [t for t in wanted if t in summary.topics and summary.topics[t].message_count]
    rows: dict[str, dict[int, list]] = {t: {} for t in present}
    first_log: dict[str, dict[int, int]] = {t: {} for t in present}
    controllers: dict[str, None] = {}
    if present:
        # in stored order (no log-time merge); a repeated stamp keeps the message logged
        # first, as a reader in log-time order would
        for topic, log_ns, msg in bagmod.iter_decoded(bag_dir, topics=present, ordered=False):
            stamp = _stamp_ns(msg)
            stamp = log_ns if stamp is None else stamp
            seen = first_log[topic].get(stamp)
            if seen is not None and seen <= log_ns:
                continue
            first_log[topic][stamp] = log_ns
            row: list[float] = []
            for name, width in wanted[topic].items():
                v = getattr(msg, name, None)
                if v is None and name in FALLBACK_FIELDS:
                    v = getattr(msg, FALLBACK_FIELDS[name], None)
                try:
                    if width == 1:
                        row.append(float(v) if v is not None else math.nan)
                    else:
                        items = list(v) if v is not None else []
                        items = (items + [math.nan] * width)[:width]
                        row.extend(float(x) for x in items)
                except (TypeError, ValueError, OverflowError):
                    raise bagmod.BagError(
                        f'{topic}: field {name} is {type(v).__name__}, not numbers, in the '
                        f"bag's schema; not a vswt bag of this version: record it again"
                    ) from None
            rows[topic][stamp] = row
            if topic == topics.COMMAND:
                name = getattr(msg, 'controller', '')
                if name:
                    controllers.setdefault(str(name))
    series: dict[str, Series] = {}
    for topic in wanted:
        fields = wanted[topic]
        width = sum(fields.values())
        data = rows.get(topic, {})
        stamps = np.array(sorted(data), dtype=np.int64)
        arr = np.array([data[s] for s in stamps], dtype=float).reshape(-1, width)
        values: dict[str, np.ndarray] = {}
        col = 0
        for name, w in fields.items():
            values[name] = arr[:, col] if w == 1 else arr[:, col:col + w]
            col += w
        series[topic] = Series(stamps, values)
        if seconds == 'header':
            series[topic].time = stamps // NS + (stamps % NS) * 1e-9
    return RunData(Path(bag_dir), series, summary, list(controllers))


#: What Table 2, the scenario sets and their plots read (topic -> field -> width).
RUN_FIELDS: dict[str, dict[str, int]] = {
    topics.WIND: {'wind_speed': 1},
    topics.ROTOR_SPEED: {'rotor_speed': 1},
    topics.COMMAND: {'pitch_ref_deg': 1, 'generator_torque_ref': 1},
    topics.PLANT_STATE: {f: 1 for f in STATE_NAMES + (
        'wind_speed', 'power_coefficient', 'tip_speed_ratio', 'aerodynamic_torque',
        'electrical_power', 'thrust_force')},
}


def load_series(bag_dir: str | os.PathLike, wanted: dict[str, dict[str, int]] | None = None
                ) -> dict[str, Series]:
    """Topic -> :class:`Series` of :data:`RUN_FIELDS` (or ``wanted``), on header seconds.

    The series of Table 2 and the scenario sets: :func:`load_run` with ``seconds='header'``.
    """
    return load_run(bag_dir, RUN_FIELDS if wanted is None else wanted, seconds='header').series


def save_series(path: str | os.PathLike, series: dict[str, Series]) -> None:
    """Write ``series`` (topic -> :class:`Series`) to ``path`` as one numpy ``.npz`` file.

    :func:`read_series` gives them back bit for bit: stamps, time and every field. The file
    is written under a temporary name and renamed, so a file that exists is whole.
    """
    index: list[list[str]] = []
    arrays: dict[str, Any] = {}
    for topic, s in series.items():
        for name, array in [('__stamps__', s.stamps), ('__time__', s.time),
                            *s.values.items()]:
            arrays[f'a{len(index)}'] = np.asarray(array)
            index.append([topic, name])
    tmp = f'{os.fspath(path)}.tmp'
    with open(tmp, 'wb') as f:
        np.savez(f, **{'__index__': np.array(json.dumps(index)), **arrays})
    os.replace(tmp, path)


def read_series(path: str | os.PathLike) -> dict[str, Series]:
    """Read the series written by :func:`save_series`.

    Raises
    ------
    ValueError
        If the file is not such a file (no index, or an array missing).
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            if '__index__' not in data:
                raise ValueError(f'{os.fspath(path)} holds no series (no __index__)')
            index = json.loads(str(data['__index__']))
            columns: dict[str, dict[str, np.ndarray]] = {}
            for i, (topic, name) in enumerate(index):
                columns.setdefault(topic, {})[name] = data[f'a{i}']
    except (KeyError, zipfile.BadZipFile) as exc:      # an array missing, not an .npz
        raise ValueError(f'{os.fspath(path)} is not a whole series file: {exc}') from None
    out = {}
    for topic, cols in columns.items():
        stamps, time = cols.pop('__stamps__'), cols.pop('__time__')
        out[topic] = Series(stamps, cols, time)
    return out
