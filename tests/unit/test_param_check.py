"""The line refusing a user controller section's names that its node does not declare."""

from vswt_bringup.param_check import ROS_BUILTINS, parse_sets, sets_entries, undeclared_line

DECLARED = ['efficiency', 'drivetrain_damping', 'turbine.gear_ratio', *ROS_BUILTINS]


def test_declared_names_pass():
    sets = {'efficiency': 'mine.yaml', 'use_sim_time': 'mine.yaml'}
    assert undeclared_line('swtc_example', sets, DECLARED) is None


def test_an_undeclared_name_is_one_line_naming_file_section_node_and_fix():
    line = undeclared_line('my_swtc', {'efficiency': 'a.yaml', 'efficency': 'mine.yaml'},
                           DECLARED)
    assert line == ("mine.yaml: section 'my_swtc' sets 'efficency', which node my_swtc does "
                    "not declare (it declares: drivetrain_damping, efficiency, "
                    "turbine.gear_ratio) (did you mean 'efficiency'?); fix the name or "
                    "declare it in the node")


def test_names_from_two_files_name_the_first_and_count_the_rest():
    line = undeclared_line('n', {'x': 'a.yaml', 'y': 'a.yaml', 'z': 'b.yaml'}, ['q'])
    assert line.startswith("a.yaml: section 'n' sets 'x', 'y' (and 1 more in other files), ")
    assert '(it declares: q)' in line and '\n' not in line


def test_sets_round_trip_through_the_clock_parameter():
    sets = {'gain': '/p/mine.yaml', 'a.b': '/q/x=y.yaml'}
    assert parse_sets(sets_entries(sets)) == sets
