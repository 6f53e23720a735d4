"""Fuzz of the YAML readers: scenario, turbine, --params, campaign and tuning files.

Each input is a real file of config/ mutated (wrong types, out-of-range and huge values,
NaN/inf, missing and unknown keys, deep nesting, unicode, damaged bytes, pathological
YAML), read the way its command reads it. It must be accepted or refused with a one-line
ConfigError (exit 2 in the CLI).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from vswt_common.config import ConfigError

from fuzz_readers import CONFIG, campaign_cases, load_turbine, prepare_run, tuning_cases
from fuzzlib import FUZZ, check_outcome, hostile_yaml


def _bases(paths):
    return [(p, yaml.safe_load(p.read_text()), p.read_bytes()) for p in sorted(paths)]


#: Scenarios whose check is fast (a turbulence series of 600 s+ is drawn rarely).
SCENARIOS = _bases(p for p in (CONFIG / 'scenarios').glob('*.yaml'))
TURBINE = _bases([CONFIG / 'turbine.yaml'])
PARAMS = _bases(list((CONFIG / 'variants').glob('*/*.yaml')) + [CONFIG / 'wind_measurement.yaml'])
CAMPAIGNS = _bases((CONFIG / 'campaigns').glob('*.yaml'))
TUNINGS = _bases((CONFIG / 'tuning').glob('*.yaml'))


def _hostile(bases):
    return st.sampled_from(bases).flatmap(
        lambda b: st.tuples(st.just(b[0]), hostile_yaml(b[1], b[2])))


def _write(scratch: Path, name: str, text: bytes) -> Path:
    path = scratch / name
    path.write_bytes(text)
    return path


def _what(base: Path, text: bytes) -> str:
    return f'mutated {base.relative_to(CONFIG.parent)}:\n{text[:2000]!r}'


@FUZZ
@given(case=_hostile(SCENARIOS))
def test_scenario_files(scratch, case):
    base, text = case
    path = _write(scratch, 'scenario.yaml', text)
    check_outcome('scenario', lambda: prepare_run(scratch / 'run', scenario=str(path)),
                  (ConfigError,), _what(base, text))


@FUZZ
@given(case=_hostile(TURBINE), through_run=st.booleans())
def test_turbine_files(scratch, case, through_run):
    base, text = case
    path = _write(scratch, 'turbine.yaml', text)
    if through_run:          # vswt run --turbine
        call = lambda: prepare_run(scratch / 'run', turbine=str(path))  # noqa: E731
    else:                    # vswt report --turbine, campaigns
        call = lambda: load_turbine(path)  # noqa: E731
    check_outcome('turbine', call, (ConfigError,), _what(base, text))


def _controller_of(params_file: Path) -> tuple[str | None, str]:
    """Return the controller and scenario a variant's file is for (None: any)."""
    stem = params_file.stem
    if params_file.parent.parent.name != 'variants':
        return None, 'region2.yaml'
    return stem.split('_region')[0], 'region3.yaml' if 'region3' in stem else 'region2.yaml'


@FUZZ
@given(case=_hostile(PARAMS))
def test_params_files(scratch, case):
    base, text = case
    path = _write(scratch, 'params.yaml', text)
    controller, scenario = _controller_of(base)
    check_outcome('params', lambda: prepare_run(
        scratch / 'run', scenario=str(CONFIG / 'scenarios' / scenario), controller=controller,
        extra_files=[str(path)]), (ConfigError,), _what(base, text))


@FUZZ
@given(case=_hostile(CAMPAIGNS))
def test_campaign_files(scratch, case):
    base, text = case
    path = _write(scratch, 'campaign.yaml', text)
    check_outcome('campaign', lambda: campaign_cases(path), (ConfigError,), _what(base, text))


@FUZZ
@given(case=_hostile(TUNINGS))
def test_tuning_files(scratch, case):
    base, text = case
    path = _write(scratch, 'tuning.yaml', text)
    check_outcome('tuning', lambda: tuning_cases(path), (ConfigError,), _what(base, text))


@pytest.mark.parametrize('bases', [SCENARIOS, TURBINE, PARAMS, CAMPAIGNS, TUNINGS],
                         ids=['scenario', 'turbine', 'params', 'campaign', 'tuning'])
def test_the_real_files_are_the_seeds(bases):
    """The fuzz starts from real files: each is there and is a mapping."""
    assert bases and all(isinstance(data, dict) for _p, data, _t in bases)
