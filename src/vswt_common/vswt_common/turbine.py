"""Turbine parameters of the variable-speed wind turbine model.

The :class:`TurbineParameters` dataclass holds every number of Table A1 of the
paper, the actuator limits of its simulation section and the optimal operating
point of eq. (24).  The values live in one file, ``config/turbine.yaml``, written
in the ROS 2 parameter-file layout so that nodes load it with
``--ros-args --params-file config/turbine.yaml``; :func:`load_turbine_parameters`
reads the same file without ROS.

"""

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ['TurbineParameters', 'PARAMETER_UNITS', 'load_turbine_parameters',
           'default_turbine_file', 'SECTION']

#: Name of the parameter namespace in the parameter file (``turbine.<key>``).
SECTION = 'turbine'

#: Unit of every parameter, in the order of the dataclass fields.
PARAMETER_UNITS = {
    'air_density': 'kg/m^3',
    'rotor_radius': 'm',
    'hub_height': 'm',
    'nominal_power': 'W',
    'gear_ratio': '-',
    'rated_rotor_speed': 'rad/s',
    'rated_generator_speed': 'rad/s',
    'min_generator_speed': 'rad/s',
    'rotor_inertia': 'kg m^2',
    'generator_inertia': 'kg m^2',
    'shaft_stiffness': 'N m/rad',
    'shaft_damping': 'N m s/rad',
    'tower_mass': 'kg',
    'tower_stiffness': 'N/m',
    'tower_damping': 'N s/m',
    'pitch_natural_frequency': 'rad/s',
    'pitch_damping_ratio': '-',
    'generator_time_constant': 's',
    'max_generator_torque': 'N m',
    'min_pitch_deg': 'deg',
    'max_pitch_deg': 'deg',
    'optimal_tip_speed_ratio': '-',
    'max_power_coefficient': '-',
    'min_rotor_speed_for_aero': 'rad/s',
}

# Betz limit: no rotor extracts more than 16/27 of the wind power.
_BETZ_LIMIT = 16.0 / 27.0

#: Magnitudes a parameter may have, in its SI unit (or degrees): every value of a real
#: turbine lies far inside, and within them the model's products and quotients of up to a
#: few parameters (J_g N_g^2, D_s / (J_g N_g^2), rho pi R^5 / lambda^3, ...) stay finite
#: and non-zero in floating point. A positive parameter must be at least ``MIN_MAGNITUDE``
#: (a pitch limit may be 0), every parameter at most ``MAX_MAGNITUDE``.
MIN_MAGNITUDE = 1e-6
MAX_MAGNITUDE = 1e12


@dataclass(frozen=True)
class TurbineParameters:
    """Physical parameters of the turbine (Table A1 and the paper's limits).

    All fields are floats in SI units except the pitch limits, which are in
    degrees like the pitch state of the model.  Build instances with
    :meth:`from_mapping` or :func:`load_turbine_parameters`, which validate
    every value; the plain constructor does not.

    Attributes
    ----------
    air_density : float
        rho [kg/m^3], eq. (2).
    rotor_radius : float
        R [m], eqs (2), (4), (5).
    hub_height : float
        H, height of the tower [m] (not used by the dynamics).
    nominal_power : float
        P_e,nom [W].
    gear_ratio : float
        N_g [-], eq. (7).
    rated_rotor_speed : float
        omega_r,nom [rad/s], the Region III reference.
    rated_generator_speed : float
        omega_g,nom [rad/s].
    min_generator_speed : float
        omega_g,min [rad/s].
    rotor_inertia : float
        J_r [kg m^2], eq. (8).
    generator_inertia : float
        J_g [kg m^2], eq. (9).
    shaft_stiffness : float
        K_s [N m/rad], eq. (10).
    shaft_damping : float
        D_s [N m s/rad], eq. (10).
    tower_mass : float
        M_t [kg], eq. (13).
    tower_stiffness : float
        K_t [N/m], eq. (13).
    tower_damping : float
        D_t [N s/m], eq. (13).
    pitch_natural_frequency : float
        omega_n [rad/s], eq. (17).
    pitch_damping_ratio : float
        zeta [-], eq. (17).
    generator_time_constant : float
        tau_T [s], eq. (15).
    max_generator_torque : float
        Bound on |T_g,ref| [N m].
    min_pitch_deg, max_pitch_deg : float
        Bounds on theta_ref [deg].
    optimal_tip_speed_ratio : float
        lambda_opt [-], eq. (24), as the paper states it (9.5).
    max_power_coefficient : float
        C_p,max [-], as the paper states it (0.55).
    min_rotor_speed_for_aero : float
        Guard [rad/s] for the division by omega_r in eq. (1).

    """

    air_density: float
    rotor_radius: float
    hub_height: float
    nominal_power: float
    gear_ratio: float
    rated_rotor_speed: float
    rated_generator_speed: float
    min_generator_speed: float
    rotor_inertia: float
    generator_inertia: float
    shaft_stiffness: float
    shaft_damping: float
    tower_mass: float
    tower_stiffness: float
    tower_damping: float
    pitch_natural_frequency: float
    pitch_damping_ratio: float
    generator_time_constant: float
    max_generator_torque: float
    min_pitch_deg: float
    max_pitch_deg: float
    optimal_tip_speed_ratio: float
    max_power_coefficient: float
    min_rotor_speed_for_aero: float

    # ------------------------------------------------------------------
    # Construction and validation
    # ------------------------------------------------------------------
    @classmethod
    def keys(cls):
        """Return the parameter names, in field order.

        Returns
        -------
        tuple of str

        """
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, mapping, source=None):
        """Build validated parameters from a mapping of name to number.

        Parameters
        ----------
        mapping : mapping
            One entry per field of :class:`TurbineParameters` (the keys of the
            ``turbine`` section of the parameter file, without prefix).
        source : str, optional
            Where the mapping came from (e.g. a file name); prefixed to every
            error message.

        Returns
        -------
        TurbineParameters

        Raises
        ------
        ValueError
            If a key is unknown or missing, a value is not a finite number,
            or a value is outside its physical range (or the magnitudes
            :data:`MIN_MAGNITUDE` to :data:`MAX_MAGNITUDE`).  The message names
            the key (as ``turbine.<key>``), the value and the allowed range.

        """
        from .config import key_text
        where = f'{source}: ' if source else ''
        if not hasattr(mapping, 'keys'):
            raise ValueError(f"{where}the '{SECTION}' parameters must be a mapping "
                             f"of name to number, got {type(mapping).__name__}")
        known = cls.keys()
        unknown = sorted(key_text(k) for k in mapping if k not in known)
        if unknown:
            raise ValueError(
                f"{where}unknown turbine parameter(s) {', '.join(unknown)}; "
                f"known parameters are: {', '.join(known)}")
        missing = [k for k in known if k not in mapping]
        if missing:
            raise ValueError(
                f"{where}missing turbine parameter(s): "
                f"{', '.join(SECTION + '.' + k for k in missing)}")
        values = {}
        for key in known:
            value = mapping[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(
                    f"{where}{SECTION}.{key} = {value!r} is invalid: must be a "
                    f"number [{PARAMETER_UNITS[key]}]")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(
                    f"{where}{SECTION}.{key} = {value} is invalid: must be a "
                    f"finite number [{PARAMETER_UNITS[key]}]")
            values[key] = value
        for key, value in values.items():
            _check_range(key, value, values, where)
        return cls(**values)

    def to_mapping(self):
        """Return the parameters as a plain ``dict`` of name to float."""
        return dataclasses.asdict(self)

    def replace(self, **changes):
        """Return a validated copy with some parameters changed.

        Parameters
        ----------
        **changes : float
            New values, by parameter name.

        Returns
        -------
        TurbineParameters

        """
        values = self.to_mapping()
        unknown = sorted(map(str, set(changes) - set(values)))
        if unknown:
            raise ValueError(
                f"unknown turbine parameter(s) {', '.join(unknown)}; "
                f"known parameters are: {', '.join(self.keys())}")
        values.update(changes)
        return type(self).from_mapping(values)

    # ------------------------------------------------------------------
    # Derived quantities
    # ------------------------------------------------------------------
    @property
    def rated_generator_torque(self):
        """Rated generator torque P_e,nom / omega_g,nom [N m] (40680.17 N m).

        This is the Region III torque demand of the paper (section "Pitch
        Control Region").

        """
        return self.nominal_power / self.rated_generator_speed

    @property
    def optimal_gain_k_opt(self):
        """Rotor-side optimal gain K_opt = 0.5 pi rho R^5 C_p,max / lambda_opt^3.

        K_opt omega_r^2 is the aerodynamic torque at the optimal tip speed
        ratio, eq. (84), in [N m s^2/rad^2].

        """
        return (0.5 * math.pi * self.air_density * self.rotor_radius ** 5
                * self.max_power_coefficient / self.optimal_tip_speed_ratio ** 3)

    @property
    def swept_area(self):
        """Rotor swept area pi R^2 [m^2]."""
        return math.pi * self.rotor_radius ** 2

    @property
    def referred_generator_inertia(self):
        """Generator inertia referred to the rotor side, J_g N_g^2 [kg m^2]."""
        return self.generator_inertia * self.gear_ratio ** 2


def _check_range(key, value, values, where):
    """Raise ValueError if ``value`` is outside the range allowed for ``key``.

    Besides its own range (> 0, the pitch and speed orderings, the Betz limit) every value
    lies within :data:`MIN_MAGNITUDE` and :data:`MAX_MAGNITUDE`.
    """
    unit = PARAMETER_UNITS[key]
    name = f'{where}{SECTION}.{key} = {value:g} is invalid'
    if key == 'min_pitch_deg':
        if value < 0.0:
            raise ValueError(f'{name}: must be >= 0 [{unit}]')
    elif key == 'max_pitch_deg':
        low = values['min_pitch_deg']
        if not value > low:
            raise ValueError(f'{name}: must be > {SECTION}.min_pitch_deg '
                             f'({low:g}) [{unit}]')
    elif key == 'max_power_coefficient':
        if not 0.0 < value <= _BETZ_LIMIT:
            raise ValueError(f'{name}: must be in (0, 16/27] (Betz limit) [{unit}]')
    elif key == 'min_generator_speed':
        high = values['rated_generator_speed']
        if not 0.0 < value < high:
            raise ValueError(f'{name}: must be > 0 and < {SECTION}.'
                             f'rated_generator_speed ({high:g}) [{unit}]')
    elif not value > 0.0:
        raise ValueError(f'{name}: must be > 0 [{unit}]')
    positive = key not in ('min_pitch_deg', 'max_pitch_deg')
    if value > MAX_MAGNITUDE or (positive and value < MIN_MAGNITUDE):
        low = f'{MIN_MAGNITUDE:g}' if positive else '0'
        raise ValueError(f'{name}: must be between {low} and {MAX_MAGNITUDE:g} [{unit}] '
                         f'(beyond, the model\'s products and quotients of parameters '
                         f'overflow or vanish); give a value of physical size')


def load_turbine_parameters(path=None):
    """Read turbine parameters from a ROS 2 parameter file.

    The file layout is::

        /**:
          ros__parameters:
            turbine:
              air_density: 1.225   # rho [kg/m^3]
              ...

    Parameters
    ----------
    path : str or os.PathLike, optional
        The parameter file; :func:`default_turbine_file` if omitted.

    Returns
    -------
    TurbineParameters

    Raises
    ------
    ConfigError
        (a ValueError) If the file is missing, is not YAML, lacks the
        ``/**`` -> ``ros__parameters`` -> ``turbine`` section, or holds an
        invalid parameter.  Every message is one line and names the file.

    """
    from .config import ConfigError, read_yaml

    path = Path(default_turbine_file() if path is None else path)
    document = read_yaml(path, 'turbine parameter file')
    node = document
    trail: list[str] = []
    for key in ('/**', 'ros__parameters', SECTION):
        if not isinstance(node, dict) or key not in node:
            found = ', '.join(map(repr, node)) if isinstance(node, dict) else \
                type(node).__name__
            raise ConfigError(
                f"{path}: no '{key}' section under "
                f"{' -> '.join(trail) or 'the top level'} (found: {found or 'nothing'}); "
                f"expected the layout /** -> ros__parameters -> {SECTION}")
        trail.append(key)
        node = node[key]
    try:
        return TurbineParameters.from_mapping(node, source=str(path))
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def default_turbine_file():
    """Return the path of the default ``config/turbine.yaml`` (:func:`~.config.find_config`).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ConfigNotFound
        If no place of :func:`~.config.config_dirs` holds the file (also a
        ``FileNotFoundError``).

    """
    from .config import find_config
    return Path(find_config('turbine.yaml'))
