#!/usr/bin/env python3
"""Compare two bags message for message on the lockstep step topics (no ROS needed).

    tools/compare_bags.py BAG_A BAG_B [--topics T ...]

Reads both ``.mcap`` files with the ``mcap`` library and compares the raw CDR payloads of
each topic in recorded order. Prints one line per topic and exits 0 only if every topic
holds the same payloads in both bags (1 otherwise, 2 for a bag that cannot be read).
"""

import argparse
import sys
from pathlib import Path

STEP_TOPICS = ('/clock', '/wind', '/rotor_speed', '/command', '/truth/plant_state',
               '/state_estimate', '/disturbance_estimate')


def payloads(bag: Path) -> dict[str, list[bytes]]:
    """topic -> raw CDR payloads in file order."""
    from mcap.reader import make_reader
    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else [bag]
    if len(files) != 1:
        raise FileNotFoundError(f'{bag}: expected one .mcap file, found {len(files)}')
    out: dict[str, list[bytes]] = {}
    with open(files[0], 'rb') as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def main(argv=None) -> int:
    """Compare the bags; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('a', type=Path)
    parser.add_argument('b', type=Path)
    parser.add_argument('--topics', nargs='+', default=list(STEP_TOPICS))
    args = parser.parse_args(argv)
    try:
        a, b = payloads(args.a), payloads(args.b)
    except Exception as exc:  # noqa: BLE001 - one line for any unreadable bag
        print(f'compare_bags: {exc}', file=sys.stderr)
        return 2
    same = True
    for topic in args.topics:
        if topic not in a and topic not in b:
            continue
        pa, pb = a.get(topic, []), b.get(topic, [])
        equal = pa == pb
        same &= equal
        first = next((i for i, (x, y) in enumerate(zip(pa, pb, strict=False)) if x != y), None)
        print(f'{topic:24s} {len(pa):7d} {len(pb):7d} '
              + ('equal' if equal else f'DIFFERENT (first at message {first})'))
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())
