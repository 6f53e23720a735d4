"""Writers of the wind file formats the ``hh`` and ``bts`` profiles read (for tests).

Both follow the formats of docs/wind.md: the OpenFAST/InflowWind uniform wind file and
the TurbSim binary full-field file, written the way TurbSim writes it (int16 values with
one float32 slope and offset per component).
"""

import struct

import numpy as np

HH_HEADER = (
    '! OpenFAST InflowWind uniform wind file\n'
    '! Time  Wind   Wind  Vert.  Horiz. Pwr.Law  Lin.Vert. Gust\n'
    '!       Speed  Dir   Speed  Shear  V.Shear  Shear     Speed\n'
    '! (s)   (m/s)  (deg) (m/s)  (-)    (-)      (-)       (m/s)\n'
)


def write_hh(path, rows, header=HH_HEADER, sep='\t'):
    """Write ``rows`` (each 8 or 9 numbers) to ``path`` after the comment header."""
    lines = [header.rstrip('\n')] if header else []
    lines += [sep.join(repr(float(v)) for v in row) for row in rows]
    path.write_text('\n'.join(lines) + '\n')
    return path


def write_bts(path, velocity, dy, dz, dt, hub_height, z_bottom, tower=None, ident=8,
              description='vswt test field'):
    """Write a TurbSim .bts file.

    Parameters
    ----------
    velocity : array (3, nt, ny, nz)
        u, v, w [m/s] on the grid y_j = (j - (ny - 1)/2) dy, z_i = z_bottom + i dz.
    tower : array (3, nt, n_tower), optional
        Tower points below the grid.

    Returns
    -------
    path, step : the path and the quantisation step of u [m/s] (|read - written| <= step/2).
    """
    velocity = np.asarray(velocity, dtype=float)
    _, nt, ny, nz = velocity.shape
    tower = np.zeros((3, nt, 0)) if tower is None else np.asarray(tower, dtype=float)
    n_tower = tower.shape[2]
    slope = np.empty(3, dtype=np.float32)
    offset = np.empty(3, dtype=np.float32)
    grid_ints = np.empty(velocity.shape, dtype='<i2')
    tower_ints = np.empty(tower.shape, dtype='<i2')
    for k in range(3):
        lo = min(velocity[k].min(), tower[k].min() if n_tower else np.inf)
        hi = max(velocity[k].max(), tower[k].max() if n_tower else -np.inf)
        slope[k] = 65535.0 / (hi - lo) if hi > lo else 1.0
        offset[k] = -32768.0 - float(slope[k]) * lo
        for src, dst in ((velocity[k], grid_ints[k]), (tower[k], tower_ints[k])):
            ints = np.rint(src * float(slope[k]) + float(offset[k]))
            dst[...] = np.clip(ints, -32768, 32767)
    u_hub = float(velocity[0, :, (ny - 1) // 2, (nz - 1) // 2].mean())
    text = description.encode('ascii')
    with open(path, 'wb') as f:
        f.write(struct.pack('<h4l', ident, nz, ny, n_tower, nt))
        f.write(struct.pack('<6f', dz, dy, dt, u_hub, hub_height, z_bottom))
        f.write(struct.pack('<6f', slope[0], offset[0], slope[1], offset[1],
                            slope[2], offset[2]))
        f.write(struct.pack('<l', len(text)))
        f.write(text)
        for it in range(nt):
            # component fastest, then y, then z; then the tower points
            f.write(np.ascontiguousarray(grid_ints[:, it].transpose(2, 1, 0)).tobytes())
            f.write(np.ascontiguousarray(tower_ints[:, it].T).tobytes())
    return path, 1.0 / float(slope[0])


def smooth_field(nt, ny, nz, seed=1, mean=10.0):
    """Return a random (3, nt, ny, nz) field with u around ``mean`` (> 0) and v, w around 0."""
    rng = np.random.default_rng(seed)
    field = rng.normal(0.0, 1.0, (3, nt, ny, nz))
    field[0] += mean
    return field
