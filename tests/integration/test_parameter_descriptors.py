"""Every parameter of our nodes is described: ``ros2 param describe`` shows its schema.

A child process builds the nodes of a QSMC graph (with its observers), the clock and the
recorder from the launcher's parameter files, and reads every declared parameter back
through each node's ``describe_parameters`` service (rcl_interfaces/DescribeParameters),
as ``ros2 param describe`` and rqt_reconfigure do. Each descriptor must carry the
schema's description and unit, its allowed values, its numeric range, and read-only.
"""

import json
import math
import subprocess
import sys

from helpers import ROOT, ros_env

from vswt_bringup.launch import DomainReservation
from vswt_common import schemas

NODES = ('wind', 'plant', 'smo', 'nfdo', 'qsmc', 'clock', 'recorder')
#: Parameters rclpy declares on every node itself.
RCLPY_OWN = ('use_sim_time', 'start_type_description_service')

CHILD = r'''
import json, os, sys, tempfile, yaml
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rcl_interfaces.srv import DescribeParameters
from vswt_bringup.compare import variant_files
from vswt_bringup.launch import Graph, RunOptions, NoAliasDumper
from vswt_common.lockstep import NodeSetup
from vswt_common.nodes import node_class
from vswt_common.runner import load_parameter_sources
names = sys.argv[1].split(',')
g = Graph(RunOptions(controller='qsmc', extra_files=variant_files('corrected', ['qsmc'], 2)))
tmp = tempfile.mkdtemp()
launch = os.path.join(tmp, 'launch.yaml')
with open(launch, 'w') as f:
    yaml.dump(g.launch_params(os.path.join(tmp, 'bag'), False, os.path.join(tmp, 's.json')),
              f, Dumper=NoAliasDumper)
sources = load_parameter_sources(g.param_args(launch))
rclpy.init()
asker = rclpy.create_node('asker')
ex = SingleThreadedExecutor()
ex.add_node(asker)
out = {}
for name in names:
    node = node_class(name)(NodeSetup(name, sources))
    ex.add_node(node)
    declared = sorted(node._parameters)
    cli = asker.create_client(DescribeParameters, f'/{name}/describe_parameters')
    assert cli.wait_for_service(timeout_sec=30), name
    fut = cli.call_async(DescribeParameters.Request(names=declared))
    ex.spin_until_future_complete(fut, timeout_sec=30)
    out[name] = [{'name': d.name, 'type': d.type, 'description': d.description,
                  'constraints': d.additional_constraints, 'read_only': d.read_only,
                  'float_range': [(r.from_value, r.to_value) for r in d.floating_point_range],
                  'int_range': [(r.from_value, r.to_value) for r in d.integer_range]}
                 for d in fut.result().descriptors]
print(json.dumps(out))
'''


def test_every_parameter_is_described_with_its_schema():
    reservation = DomainReservation()
    try:
        proc = subprocess.run([sys.executable, '-c', CHILD, ','.join(NODES)], cwd=ROOT,
                              env=ros_env(reservation.domain_id), capture_output=True,
                              text=True, timeout=240)
    finally:
        reservation.release()
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    for node in NODES:
        schema = {p.name: p for p in schemas.schema_for(node)}
        described = {d['name']: d for d in got[node]}
        own = {n for n in described if n not in RCLPY_OWN}
        assert own == set(schema), node
        for name, p in schema.items():
            d = described[name]
            assert d['read_only'], (node, name)
            assert d['description'].startswith(p.description), (node, name)
            if p.units:
                assert d['description'].endswith(f'[{p.units}]'), (node, name)
            assert d['constraints'] == p.range_text(), (node, name)
            bounded = p.minimum is not None or p.maximum is not None
            if bounded and p.kind == 'float':
                ((lo, hi),) = d['float_range']
                assert lo == (-math.inf if p.minimum is None else p.minimum), (node, name)
                assert hi == (math.inf if p.maximum is None else p.maximum), (node, name)
            elif bounded and p.kind == 'int':
                ((lo, hi),) = d['int_range']
                if p.minimum is not None:
                    assert lo == math.ceil(p.minimum), (node, name)
                if p.maximum is not None:
                    assert hi == math.floor(p.maximum), (node, name)
            else:
                assert d['float_range'] == [] and d['int_range'] == [], (node, name)
