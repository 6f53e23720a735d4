"""``vswt info BAG``: what a bag holds, laid out like ``ros2 bag info`` (no ROS needed).

The numbers come from the .mcap files themselves (their summary section, or a scan of every
complete chunk when the file has none, e.g. after a killed recorder), never from
metadata.yaml alone; a disagreement with metadata.yaml is printed as a warning. A truncated
file is reported as such with what is still readable, instead of failing.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import vswt_bag as bagmod
from vswt_bag import resolve_bag_arg

#: ros2 bag info's field column: the longest label ("Topic information: ") plus one space.
_INDENT = 19


def format_file_size(size: int) -> str:
    """rosbag2's size text: B without decimals, then KiB/MiB/GiB/TiB with one decimal."""
    value = float(size)
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    index = 0
    while value >= 1024 and index < len(units) - 1:
        value /= 1024
        index += 1
    return f'{value:.0f} {units[index]}' if index == 0 else f'{value:.1f} {units[index]}'


def format_duration(ns: int) -> str:
    """``S.NNNNNNNNN`` seconds, as rosbag2 prints durations and epoch times."""
    sec, frac = divmod(int(ns), 1_000_000_000)
    return f'{sec}.{frac:09d}'


def format_time_point(ns: int) -> str:
    """``Mon dd YYYY HH:MM:SS.NNNNNNNNN (S.NNNNNNNNN)`` in local time, as rosbag2 prints it.

    vswt bags log simulation time, so their start is the epoch (Jan 1 1970) plus sim time.
    """
    sec, frac = divmod(int(ns), 1_000_000_000)
    tm = time.localtime(sec)
    date = time.strftime('%b ', tm) + f'{tm.tm_mday:2d}' + time.strftime(' %Y', tm)
    return f'{date} {time.strftime("%H:%M:%S", tm)}.{frac:09d} ({format_duration(ns)})'


def bag_size(path: Path) -> int:
    """Bytes of the bag: every file of the directory (rosbag2 sums the directory)."""
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob('*') if p.is_file())


def summary_dict(summary: bagmod.BagSummary) -> dict:
    """Return the summary as JSON-ready data (``vswt info --json``)."""
    return {
        'path': str(summary.path),
        'files': [p.name for p in summary.files],
        'bag_size': bag_size(summary.path),
        'storage_identifier': summary.storage_identifier,
        'ros_distro': summary.ros_distro,
        'compression': summary.compression,
        'duration_ns': summary.duration_ns,
        'start_ns': summary.start_ns,
        'end_ns': summary.end_ns,
        'message_count': summary.message_count,
        'truncated': summary.truncated,
        'has_metadata_yaml': summary.has_metadata_yaml,
        'topics': {
            t.name: {'type': t.type, 'message_count': t.message_count,
                     'serialization_format': t.serialization_format}
            for t in summary.topics.values()
        },
        'notes': list(summary.notes),
    }


def format_info(summary: bagmod.BagSummary, sort: str = 'name') -> str:
    """Return the ``ros2 bag info`` text of a summary (plus a compression and a status line)."""
    pad = ' ' * _INDENT
    start = summary.start_ns or 0
    end = summary.end_ns if summary.end_ns is not None else start
    files = [p.name for p in summary.files]
    topics = list(summary.topics.values())
    if sort == 'count':
        topics.sort(key=lambda t: (-t.message_count, t.name))
    elif sort == 'type':
        topics.sort(key=lambda t: (t.type, t.name))
    else:
        topics.sort(key=lambda t: t.name)
    lines = ['']
    lines.append('Files:             ' + (files[0] if files else ''))
    lines += [pad + f for f in files[1:]]
    lines.append('Bag size:          ' + format_file_size(bag_size(summary.path)))
    lines.append('Storage id:        ' + summary.storage_identifier)
    lines.append('ROS Distro:        ' + (summary.ros_distro or 'unknown'))
    lines.append('Duration:          ' + format_duration(summary.duration_ns) + 's')
    lines.append('Start:             ' + format_time_point(start))
    lines.append('End:               ' + format_time_point(end))
    lines.append(f'Messages:          {summary.message_count}')
    lines.append('Compression:       ' + summary.compression + ' (MCAP chunks)')
    if summary.truncated:
        reason = next((n.split(': ', 1)[-1].split(';')[0] for n in summary.notes
                       if 'cut off' in n or 'without an MCAP footer' in n or
                       'unreadable record' in n), 'no MCAP footer')
        lines.append('Status:            truncated (' + reason + '): the counts are those '
                     'of the complete chunks')
    else:
        lines.append('Status:            complete' + (
            '' if summary.has_metadata_yaml else ' (no metadata.yaml: read from the .mcap)'))
    entries = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
               f'Serialization Format: {t.serialization_format}' for t in topics]
    lines.append('Topic information: ' + (entries[0] if entries else ''))
    lines += [pad + e for e in entries[1:]]
    lines.append('Service:           0')
    lines.append('Service information: ')
    return '\n'.join(lines)


def warning_notes(summary: bagmod.BagSummary) -> list[str]:
    """Return the summary's notes as warnings.

    For a truncated bag the per-topic disagreements with metadata.yaml (expected: the lost chunk)
    are folded into one line.
    """
    if not summary.truncated:
        return list(summary.notes)
    kept = [n for n in summary.notes if not n.startswith('metadata.yaml counts')]
    kept = ['the bag is truncated: ' + n if ('cut off' in n or 'footer' in n or
                                             'unreadable' in n) else n for n in kept]
    if summary.has_metadata_yaml and len(kept) < len(summary.notes):
        kept.append('metadata.yaml counts more messages than the readable chunks hold (the '
                    'rest was in the cut-off part)')
    return kept


def register(subparsers) -> None:
    """Add the ``vswt info`` subcommand to ``subparsers``."""
    p = subparsers.add_parser(
        'info', help='summarize a recorded bag (like ros2 bag info; no ROS needed)',
        description='Print what a bag holds: files, size, storage, duration, start and end, '
                    'message counts and the topics with their types. A truncated bag '
                    '(killed recorder) is reported up to its last complete chunk.')
    p.add_argument('bag', help='bag directory (metadata.yaml + .mcap), run directory, or '
                               '.mcap file')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.add_argument('--sort', choices=('name', 'type', 'count'), default='name',
                   help='order of the topic list (default: name)')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vswt info``; return the exit code."""
    try:
        summary = bagmod.read_bag_summary(resolve_bag_arg(args.bag))
    except bagmod.BagError as exc:
        print(f'vswt info: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'vswt info: cannot read {args.bag}: {exc.strerror or exc}', file=sys.stderr)
        return 2
    for note in warning_notes(summary):
        print(f'vswt info: warning: {note}', file=sys.stderr)
    if args.json:
        print(json.dumps(summary_dict(summary), indent=2))
    else:
        print(format_info(summary, args.sort))
    return 0
