"""Checks of a recorded bag beyond its existence (no ROS; ``from bag_checks import ...``)."""

from __future__ import annotations

from pathlib import Path


def closed_bag_counts(bag_dir) -> dict[str, int]:
    """Return messages per topic of a cleanly closed bag, asserting metadata.yaml holds them.

    The recorder writes metadata.yaml when it closes the bag; its counts (per topic and in
    all) must be the messages the MCAP file holds, counted one by one. A bag left open, or
    closed with stale counts, fails here.
    """
    import yaml
    from mcap.reader import make_reader
    bag_dir = Path(bag_dir)
    info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    declared = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    counted = dict.fromkeys(declared, 0)
    with open(next(bag_dir.glob('*.mcap')), 'rb') as f:
        for _schema, channel, _message in make_reader(f).iter_messages(log_time_order=False):
            counted[channel.topic] = counted.get(channel.topic, 0) + 1
    assert counted == declared, f'metadata.yaml counts {declared}, the file holds {counted}'
    assert info['message_count'] == sum(counted.values()), info['message_count']
    return counted
