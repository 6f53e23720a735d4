"""One config finder: one search order, one error, for every file of config/."""

import os

import pytest

from vswt_common import config
from vswt_common.config import ConfigError, ConfigNotFound, config_dirs, find_config
from vswt_common.turbine import default_turbine_file
from vswt_common.wind_measurement import default_wind_measurement_file


def test_the_working_directory_comes_first_then_the_installed_share(tmp_path, monkeypatch):
    share = tmp_path / 'prefix' / 'share' / 'vswt_common' / 'config'
    (share / 'campaigns').mkdir(parents=True)
    (share / 'campaigns' / 'only_installed.yaml').write_text('x: 1\n')
    (share / 'turbine.yaml').write_text('installed\n')
    work = tmp_path / 'work'
    (work / 'config').mkdir(parents=True)
    (work / 'config' / 'turbine.yaml').write_text('mine\n')
    monkeypatch.chdir(work)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'prefix'))
    dirs = config_dirs()
    assert dirs[0] == str(work / 'config')
    assert dirs.index(str(share)) > 0
    assert find_config('turbine.yaml') == str(work / 'config' / 'turbine.yaml')
    assert default_turbine_file().read_text() == 'mine\n'         # the same order
    assert find_config('campaigns/only_installed.yaml') == str(
        share / 'campaigns' / 'only_installed.yaml')


def test_a_missing_file_is_one_error_of_both_kinds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'nowhere'))
    monkeypatch.setattr(config, 'config_dirs', lambda: [str(tmp_path / 'config')])
    for find in (lambda: find_config('turbine.yaml'), default_turbine_file,
                 default_wind_measurement_file):
        with pytest.raises(ConfigNotFound) as err:
            find()
        assert isinstance(err.value, ConfigError) and isinstance(err.value, FileNotFoundError)
        text = str(err.value)
        assert '\n' not in text and 'not found' in text and 'make setup' in text


def test_the_repository_finds_its_own_files():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    os.chdir(root)
    assert find_config('turbine.yaml') == os.path.join(root, 'config', 'turbine.yaml')
    assert str(default_wind_measurement_file()) == os.path.join(root, 'config',
                                                                'wind_measurement.yaml')
