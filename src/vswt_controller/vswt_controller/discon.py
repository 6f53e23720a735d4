"""The compiled ROSCO controller through its Bladed-style DISCON interface (ctypes).

``DISCON(avrSWAP, aviFAIL, accINFILE, avcOUTNAME, avcMSG)`` exchanges one float32 array
(``avrSWAP``, 1-based indices in the Bladed convention) per call. What this module writes
and reads, checked against ROSCO's ``ReadSetParameters.f90`` (``ReadAvrSWAP``) and
``Controllers.f90``:

=====  =========================================  ======================================
index  written before each call                    unit
=====  =========================================  ======================================
1      status: 0 first call, 1 running, -1 last    -
2      time                                        s
3      controller time step DT                     s
4      blade 1 pitch (33, 34: blades 2, 3)         rad
10     pitch actuator type: 0 = position           -
14     measured mechanical power                   W
15     measured electrical power                   W
20     generator speed                             rad/s
21     rotor speed                                 rad/s
23     measured generator torque                   N m
27     hub-height horizontal wind speed            m/s
28     pitch control: 0 collective                 -
49     length of avcMSG                            chars
50     length of accINFILE (DISCON.IN path)        chars
51     length of avcOUTNAME (root of debug files)  chars
53     tower-top fore-aft acceleration             m/s^2
61     number of blades                            -
=====  =========================================  ======================================

ROSCO returns the collective pitch command in index 45 [rad] and the generator torque
command in 47 [N m] (clamped >= 0 by ROSCO); ``aviFAIL`` < 0 is an error with its text in
``avcMSG``. After the first call ROSCO feeds its own previous pitch command back as the
measured pitch (``ReadAvrSWAP``), so index 4 matters only at initialisation.

The controller's state lives in Fortran ``SAVE`` variables: one state per loaded copy of
the library, and a library that returned an error stays failed. :class:`DisconLibrary`
therefore loads a private copy of ``libdiscon.so`` per instance (after loading its bundled
Fortran runtime from ``rosco.libs`` with ``RTLD_GLOBAL``), so several controllers in one
process are independent, and a failed one can be thrown away.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
import shutil
import tempfile
from dataclasses import dataclass

import numpy as np

from vswt_common.parameters import param

__all__ = ['RoscoParameters', 'DisconError', 'DisconLibrary', 'Measurements', 'RoscoController',
           'library_path', 'SWAP_SIZE']

#: Length of avrSWAP: above every index ROSCO reads (its extended interface starts at 1001).
SWAP_SIZE = 3000
_MSG_LEN = 1024


@dataclass(frozen=True)
class RoscoParameters:
    """Settings of the ``rosco`` node.

    Each field is a ROS parameter of the node; its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition).
    """

    discon_file: str = param(
        '', 'ROSCO DISCON.IN; empty: config/rosco/DISCON.IN, tuned for this plant by vswt '
        'rosco-tune (from ./config or the installed share)')
    rosco_period: float = param(
        0.01, 'time step DT of ROSCO, called on the sim clock every rosco_period (a whole '
        'multiple of control_period); commands are held in between', unit='s',
        minimum=1e-4, maximum=1.0)
    debug_root: str = param(
        '', 'root name of ROSCO\'s debug files (written when DISCON.IN sets LoggingLevel > '
        '0); empty: a throw-away directory')


class DisconError(RuntimeError):
    """ROSCO returned aviFAIL < 0, or the library cannot be loaded."""


def library_path() -> str:
    """Path of ``libdiscon.so`` in the installed ``rosco`` wheel."""
    try:
        import rosco
    except ImportError:
        raise DisconError('the rosco package is not installed; run make setup (it installs '
                          'rosco==2.10.6 with pip --no-deps)') from None
    path = os.path.join(os.path.dirname(os.path.abspath(rosco.__file__)), 'lib',
                        'libdiscon.so')
    if not os.path.isfile(path):
        raise DisconError(f'{path} not found: the rosco wheel ships the compiled controller '
                          f'there; reinstall it with make setup')
    return path


_RUNTIME_LOADED: list = []


def _load_runtime(lib: str) -> None:
    """Load the wheel's bundled Fortran runtime globally, once per process."""
    if _RUNTIME_LOADED:
        return
    libs = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(lib))), 'rosco.libs')
    # quadmath and mvec first: libgfortran needs quadmath
    order = sorted(glob.glob(os.path.join(libs, '*.so*')),
                   key=lambda p: (os.path.basename(p).startswith('libgfortran'), p))
    for path in order:
        _RUNTIME_LOADED.append(ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL))


class DisconLibrary:
    """A private copy of ``libdiscon.so``: one independent controller state."""

    def __init__(self, path: str | None = None):
        source = path or library_path()
        _load_runtime(source)
        self._dir = tempfile.mkdtemp(prefix='vswt-discon-')
        self.path = os.path.join(self._dir, 'libdiscon.so')
        shutil.copyfile(source, self.path)
        try:
            self._lib = ctypes.CDLL(self.path)
        except OSError as exc:
            self.close()
            raise DisconError(f'cannot load {source}: {exc}') from None
        self.function = self._lib.DISCON
        self.function.argtypes = [ctypes.POINTER(ctypes.c_float),
                                  ctypes.POINTER(ctypes.c_int32),
                                  ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p]
        self.function.restype = None

    def close(self) -> None:
        """Remove the private copy (the mapping itself stays until the process exits)."""
        shutil.rmtree(self._dir, ignore_errors=True)


@dataclass
class Measurements:
    """What the turbine gives ROSCO at one call (SI units, pitch in rad)."""

    rotor_speed: float                  # rad/s
    generator_speed: float              # rad/s
    generator_torque: float = 0.0       # N m, measured
    pitch_rad: float = 0.0              # collective blade pitch [rad]
    wind_speed: float = 0.0             # hub-height wind [m/s] (WE_Mode 0 only)
    electrical_power: float = 0.0       # W
    mechanical_power: float = 0.0       # W
    tower_top_acceleration: float = 0.0  # m/s^2


class RoscoController:
    """ROSCO behind a Python call: ``step(time, measurements) -> (pitch_rad, torque)``.

    Parameters
    ----------
    discon_file : str
        DISCON.IN path (its ``PerfFileName`` is resolved relative to its directory).
    dt : float
        Controller time step [s] (avrSWAP(3)); ROSCO's filters and integrators assume it.
    debug_root : str, optional
        Root name of ROSCO's debug files (written when DISCON.IN's LoggingLevel > 0);
        default: a throw-away directory.
    num_blades : int, optional
    library : DisconLibrary, optional
        Default: a new private copy.
    """

    def __init__(self, discon_file: str, dt: float, debug_root: str | None = None,
                 num_blades: int = 3, library: DisconLibrary | None = None):
        if not os.path.isfile(discon_file):
            raise DisconError(f'DISCON file {discon_file} not found; run vswt rosco-tune or '
                              f'set the node parameter discon_file')
        if not (math.isfinite(dt) and dt > 0.0):
            raise DisconError(f'ROSCO time step {dt!r} must be a positive number of seconds')
        self.dt = float(dt)
        self.library = library or DisconLibrary()
        self._own_tmp = None
        if debug_root is None:
            self._own_tmp = tempfile.mkdtemp(prefix='vswt-rosco-')
            debug_root = os.path.join(self._own_tmp, 'rosco')
        self.infile = os.path.abspath(discon_file).encode()
        self.outname = os.path.abspath(debug_root).encode()
        self.swap = np.zeros(SWAP_SIZE, dtype=np.float32)
        self.fail = ctypes.c_int32(0)
        self.message = ctypes.create_string_buffer(_MSG_LEN)
        self.num_blades = int(num_blades)
        self.calls = 0
        self.failed = False
        self.last_message = ''

    # ------------------------------------------------------------------ raw interface
    def _fill(self, status: int, time_s: float, m: Measurements) -> None:
        s = self.swap
        s[0] = status
        s[1] = time_s
        s[2] = self.dt
        s[3] = s[32] = s[33] = m.pitch_rad
        s[9] = 0.0
        s[13] = m.mechanical_power
        s[14] = m.electrical_power
        s[19] = m.generator_speed
        s[20] = m.rotor_speed
        s[22] = m.generator_torque
        s[26] = m.wind_speed
        s[27] = 0.0
        s[48] = _MSG_LEN
        s[49] = len(self.infile)
        s[50] = len(self.outname)
        s[52] = m.tower_top_acceleration
        s[60] = self.num_blades

    def kernel_arguments(self) -> tuple:
        """Return what a compiled caller of DISCON needs, with :meth:`_fill`'s constants.

        ``(function, swap, fail, infile, outname, message, constants)``: DISCON as a ctypes
        function of five ``void *`` (the same library copy), the swap array (this
        controller's), a one-element int32 array for aviFAIL, the file names and the
        message buffer as NUL-terminated uint8 arrays, and ``[dt, message length, infile
        length, outname length, blades]`` as :meth:`_fill` puts them in avrSWAP. A caller
        hands the calls, aviFAIL and the message back with :meth:`after_kernel`.
        """
        proto = ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * 5))
        address = ctypes.cast(self.library.function, ctypes.c_void_p).value
        if not address:
            raise DisconError('DISCON has no address in its library')
        function = proto(address)
        fail = np.array([self.fail.value], dtype=np.int32)
        infile = np.frombuffer(self.infile + b'\0', dtype=np.uint8).copy()
        outname = np.frombuffer(self.outname + b'\0', dtype=np.uint8).copy()
        message = np.frombuffer(self.message.raw, dtype=np.uint8).copy()
        constants = np.array([self.dt, _MSG_LEN, len(self.infile), len(self.outname),
                              self.num_blades], dtype=float)
        return function, self.swap, fail, infile, outname, message, constants

    def after_kernel(self, calls: int, fail, message) -> None:
        """Take the calls made, aviFAIL and the message buffer of a compiled caller."""
        self.calls = int(calls)
        self.fail.value = int(fail[0])
        ctypes.memmove(self.message, bytes(message), len(self.message.raw))
        self.last_message = self.message.value.decode(errors='replace').strip()
        if self.fail.value < 0:
            self.failed = True

    def failure(self, time_s: float) -> DisconError:
        """Return the error of a call at ``time_s`` that set aviFAIL < 0."""
        return DisconError(f'ROSCO returned aviFAIL = {self.fail.value} at t = '
                           f'{time_s:g} s: {self.last_message or "(no message)"}')

    def call(self, status: int, time_s: float, m: Measurements) -> None:
        """One DISCON call with avrSWAP filled from ``m``; raises DisconError on failure."""
        if self.failed:
            raise DisconError(f'ROSCO failed earlier ({self.last_message}); a new '
                              f'RoscoController (a new library copy) is needed')
        self._fill(status, time_s, m)
        self.library.function(self.swap.ctypes.data_as(ctypes.POINTER(ctypes.c_float)),
                              ctypes.byref(self.fail), self.infile, self.outname, self.message)
        self.calls += 1
        self.last_message = self.message.value.decode(errors='replace').strip()
        if self.fail.value < 0:
            self.failed = True
            raise self.failure(time_s)

    # ------------------------------------------------------------------ controller
    def step(self, time_s: float, m: Measurements) -> tuple[float, float]:
        """Call ROSCO for time ``time_s``; the first call initialises it (status 0).

        Returns
        -------
        pitch_rad : float
            Collective pitch command, avrSWAP(45) [rad].
        generator_torque : float
            Generator torque command, avrSWAP(47) [N m].
        """
        self.call(0 if self.calls == 0 else 1, time_s, m)
        return float(self.swap[44]), float(self.swap[46])

    def finish(self, time_s: float, m: Measurements) -> None:
        """Make the last call (status -1): ROSCO closes its debug files."""
        if self.calls and not self.failed:
            try:
                self.call(-1, time_s, m)
            except DisconError:
                pass

    def close(self) -> None:
        """Remove the private library copy and the throw-away debug directory."""
        self.library.close()
        if self._own_tmp:
            shutil.rmtree(self._own_tmp, ignore_errors=True)
