"""``save_series`` / ``read_series``: a run's decoded channels in one .npz, bit for bit."""

import numpy as np
import pytest

from vswt_analysis.series import NS, Series, read_series, save_series


def _series():
    stamps = np.arange(5, dtype=np.int64) * 10_000_000 + 3 * NS
    time = stamps // NS + (stamps % NS) * 1e-9            # header seconds
    rng = np.random.default_rng(7)
    return {
        '/rotor_speed': Series(stamps, {'rotor_speed': rng.normal(size=5)}, time),
        '/truth/plant_state': Series(stamps, {
            'omega_r': np.array([1.0, np.nan, -0.0, np.inf, 5e-324]),
            'disturbance': rng.normal(size=(5, 8))}),
        '/command': Series(np.array([], dtype=np.int64),
                           {'pitch_ref_deg': np.array([], dtype=float)}),
    }


def test_round_trip_is_bit_identical(tmp_path):
    original = _series()
    path = tmp_path / 'run.npz'
    save_series(path, original)
    back = read_series(path)
    assert list(back) == list(original)
    for topic, s in original.items():
        b = back[topic]
        assert b.stamps.dtype == s.stamps.dtype and np.array_equal(b.stamps, s.stamps)
        assert b.time.tobytes() == np.asarray(s.time).tobytes()
        assert list(b.values) == list(s.values)
        for name, values in s.values.items():
            assert b[name].shape == values.shape
            assert b[name].tobytes() == values.tobytes(), (topic, name)
    assert not (tmp_path / 'run.npz.tmp').exists()


def test_a_file_without_series_is_refused(tmp_path):
    path = tmp_path / 'other.npz'
    np.savez(path, x=np.zeros(3))
    with pytest.raises(ValueError, match='holds no series'):
        read_series(path)
    save_series(tmp_path / 'whole.npz', _series())       # an index naming a missing array
    import zipfile
    with zipfile.ZipFile(tmp_path / 'whole.npz') as src, \
            zipfile.ZipFile(tmp_path / 'cut.npz', 'w') as dst:
        for item in src.infolist():
            if item.filename != 'a3.npy':
                dst.writestr(item, src.read(item.filename))
    with pytest.raises(ValueError, match='not a whole series file'):
        read_series(tmp_path / 'cut.npz')
    (tmp_path / 'text.npz').write_bytes(b'PK\x03\x04 not a zip')
    with pytest.raises(ValueError):
        read_series(tmp_path / 'text.npz')
