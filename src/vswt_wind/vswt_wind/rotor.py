"""The rotor-effective wind: the longitudinal wind averaged over the rotor disk.

The plant's aerodynamic torque, eqs (1)-(3), takes one wind speed v_w. A real rotor of
radius R sweeps a disk of area pi R^2, and the eddies smaller than the disk average out
over it. This module gives the disk average of the IEC 61400-1 ed.3 turbulence (Annex B:
Kaimal spectrum S(f) of the longitudinal component u, exponential coherence)

    Coh(r, f) = exp(-12 sqrt((f r / V_hub)^2 + (0.12 r / L_c)^2)) = exp(-kappa(f) r),
    kappa(f) = 12 sqrt((f / V_hub)^2 + (0.12 / L_c)^2),  L_c = 8.1 Lambda_1,

with r the distance between two points of the rotor plane, without generating the
field over the disk. The disk average is a linear functional of the Gaussian field, so
per frequency the pair (hub point u_h, disk mean u_d) is jointly Gaussian with

    E|U_h|^2 = S,  E|U_d|^2 = chi(f) S,  E[U_h U_d*] = gamma(f) S,

    gamma(f) = (1/A) int_disk Coh(|x|, f) dA                        (hub point to disk)
             = 2 (1 - e^{-kappa R} (1 + kappa R)) / (kappa R)^2,
    chi(f)   = (1/A^2) int_disk int_disk Coh(|x1 - x2|, f) dA1 dA2  (disk to disk)
             = int_0^{2R} e^{-kappa d} p(d) dd,

p(d) the density of the distance between two points drawn uniformly on the disk
(:func:`disk_distance_density`). Veers' method (Veers 1988, SAND88-0152) on these two
"points", i.e. the Cholesky factor of [[1, gamma], [gamma, chi]], gives the disk mean's
Fourier coefficient from the hub point's, with its phase phi_1, and one more random
phase phi_2:

    U_d = sqrt(S df) (gamma e^{i phi_1} + sqrt(chi - gamma^2) e^{i phi_2}).

This is the rotor filter of :func:`rotor_effective_from_hub`: the same spectrum, variance
and hub-to-rotor coherence as the disk mean of a full Veers field over the rotor
(:func:`veers_disk_field`, the reference it is checked against in
``tests/unit/test_rotor_wind.py``), at the cost of two series instead of hundreds.
See docs/rotor_wind.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ['coherence_decay', 'hub_disk_coherence', 'disk_coherence',
           'disk_distance_density', 'rotor_effective_from_hub', 'veers_disk_field',
           'disk_grid']

#: Gauss-Legendre nodes of the disk-to-disk integral at kappa R <= ASYMPTOTIC_FROM (machine
#: precision there against adaptive quadrature, tests/unit/test_rotor_wind.py).
DISK_QUADRATURE_NODES = 48

#: kappa R above which chi(f) is the asymptotic series (relative error below 3e-9 there).
ASYMPTOTIC_FROM = 50.0


def coherence_decay(f_hz, mean_speed, coherence_scale):
    """kappa(f) = 12 sqrt((f / V_hub)^2 + (0.12 / L_c)^2) [1/m]: Coh(r, f) = exp(-kappa r).

    IEC 61400-1 ed.3, eq. (B.13) of Annex B, for two points a distance r apart in the
    plane normal to the mean wind.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    mean_speed : float
        V_hub [m/s].
    coherence_scale : float
        L_c = 8.1 Lambda_1 [m].
    """
    f = np.asarray(f_hz, dtype=float)
    return 12.0 * np.sqrt((f / mean_speed) ** 2 + (0.12 / coherence_scale) ** 2)


def hub_disk_coherence(f_hz, mean_speed, coherence_scale, rotor_radius):
    """gamma(f): the hub point's coherence with the disk mean, (1/A) int Coh(|x|, f) dA.

    With Coh = exp(-kappa r) and dA = 2 pi r dr over 0 <= r <= R:
    gamma = 2 (1 - e^{-x} (1 + x)) / x^2, x = kappa R.
    """
    x = coherence_decay(f_hz, mean_speed, coherence_scale) * rotor_radius
    return 2.0 * (-np.expm1(-x) - x * np.exp(-x)) / x ** 2


def disk_distance_density(d, rotor_radius):
    """p(d) [1/m]: density of the distance between two uniform random points of the disk.

    p(d) = (4 d / (pi R^2)) (arccos(s) - s sqrt(1 - s^2)), s = d / (2 R), 0 <= d <= 2 R
    (the disk's overlap area with itself shifted by d, times 2 pi d / A^2).
    """
    d = np.asarray(d, dtype=float)
    s = np.clip(d / (2.0 * rotor_radius), 0.0, 1.0)
    return 4.0 * d / (np.pi * rotor_radius ** 2) * (np.arccos(s) - s * np.sqrt(1.0 - s * s))


def disk_coherence(f_hz, mean_speed, coherence_scale, rotor_radius,
                   nodes=DISK_QUADRATURE_NODES):
    """chi(f) = (1/A^2) int int Coh(|x1 - x2|, f) dA1 dA2: the disk mean's spectrum over S.

    chi = int_0^{2R} e^{-kappa d} p(d) dd. With d = 2 R cos(phi) the integrand is smooth:

        chi = (16 / pi) int_0^{pi/2} e^{-2 kappa R cos(phi)} cos(phi) sin(phi)
                                      (phi - sin(phi) cos(phi)) dphi,

    computed with `nodes` Gauss-Legendre nodes for x = kappa R <= :data:`ASYMPTOTIC_FROM`.
    Above, the coherence lives within 1/kappa of d = 0, and the Laplace transform of
    p(d) = 2 d / R^2 - 4 d^2 / (pi R^3) + d^4 / (6 pi R^5) + O(d^6) gives
    chi = 2 / x^2 - 8 / (pi x^3) + 4 / (pi x^5) + O(x^-7). chi(0) is just below 1.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz].
    mean_speed, coherence_scale, rotor_radius : float
        V_hub [m/s], L_c [m], R [m].
    nodes : int
        Quadrature nodes per frequency.

    Returns
    -------
    numpy.ndarray
        chi(f), same shape as `f_hz`.
    """
    x = np.atleast_1d(coherence_decay(f_hz, mean_speed, coherence_scale) * rotor_radius)
    chi = np.empty_like(x)
    far = x > ASYMPTOTIC_FROM
    xf = x[far]
    chi[far] = 2.0 / xf ** 2 - 8.0 / (np.pi * xf ** 3) + 4.0 / (np.pi * xf ** 5)
    t, w = np.polynomial.legendre.leggauss(nodes)
    phi = 0.25 * np.pi * (t + 1.0)
    c, s = np.cos(phi), np.sin(phi)
    weight = 4.0 * w * c * s * (phi - s * c)         # (16 / pi) (pi / 4) w g(phi)
    chi[~far] = np.exp(-2.0 * x[~far, None] * c[None, :]) @ weight
    return chi.reshape(np.shape(f_hz))


def rotor_effective_from_hub(hub_coefficients, freqs, mean_speed, coherence_scale,
                             rotor_radius, rng):
    """Return the disk mean's Fourier coefficients from the hub point's (the rotor filter).

    U_d(f) = gamma(f) U_h(f) + sqrt(chi(f) - gamma(f)^2) |U_h(f)| e^{i phi_2(f)}: the
    two-point Veers synthesis of the module docstring, for a hub series synthesised with
    deterministic amplitudes |U_h| and random phases (:func:`vswt_wind.profiles.ntm_series`).

    Parameters
    ----------
    hub_coefficients : numpy.ndarray of complex
        The hub point's one-sided coefficients at `freqs`.
    freqs : numpy.ndarray
        Their frequencies [Hz].
    mean_speed, coherence_scale, rotor_radius : float
        V_hub [m/s], L_c [m], R [m].
    rng : numpy.random.Generator
        Draws phi_2, uniform on [0, 2 pi), one per frequency.

    Returns
    -------
    numpy.ndarray of complex
        The disk mean's coefficients.
    """
    gamma = hub_disk_coherence(freqs, mean_speed, coherence_scale, rotor_radius)
    chi = disk_coherence(freqs, mean_speed, coherence_scale, rotor_radius)
    own = np.sqrt(np.maximum(chi - gamma ** 2, 0.0))
    phase = rng.uniform(0.0, 2.0 * np.pi, np.shape(freqs))
    return gamma * hub_coefficients + own * np.abs(hub_coefficients) * np.exp(1j * phase)


def disk_grid(rotor_radius, points_per_radius):
    """Return the points (y, z) [m] of a square grid of spacing R / m in the disk, hub first.

    Every point stands for the same area h^2, so the plain mean over them is the disk
    mean's quadrature.
    """
    m = int(points_per_radius)
    h = rotor_radius / m
    idx = [(i, j) for i in range(-m, m + 1) for j in range(-m, m + 1) if i * i + j * j <= m * m]
    idx.sort(key=lambda p: (p[0] * p[0] + p[1] * p[1], p))
    return np.array(idx, dtype=float) * h


def veers_disk_field(n, time_step, spectrum, mean_speed, length_scale, seed, rotor_radius,
                     points_per_radius=4, chunk=256, full=False):
    """Generate the full-field reference: Veers' method on a disk grid, and its disk mean.

    Each grid point (:func:`disk_grid`) gets the one-sided spectrum `spectrum` (the
    Kaimal spectrum of :func:`vswt_wind.profiles.kaimal_spectrum`); per frequency the
    coherence matrix
    C_jk = Coh(|x_j - x_k|, f) is factored C = H H^T (Cholesky) and the coefficients are
    U = sqrt(S df) H e^{i phi}, phi uniform and independent per point and frequency
    (Veers 1988). Slow (a Cholesky of N x N per frequency): for checks, not for runs.

    Parameters
    ----------
    n, time_step : int, float
        Samples and their spacing [s].
    spectrum : callable
        S(f) [m^2/s] of f [Hz] (an array).
    mean_speed, length_scale : float
        V_hub [m/s] and L_c [m] of the coherence.
    seed : int
        Seed of ``numpy.random.default_rng``.
    rotor_radius : float
        R [m].
    points_per_radius : int
        Grid points from the hub to the rim.
    chunk : int
        Frequencies factored at a time (memory).
    full : bool
        Also return the fluctuation at every grid point.

    Returns
    -------
    hub, disk_mean : numpy.ndarray
        The fluctuation u - V_hub [m/s] at the hub point and its plain mean over the grid.
    field : numpy.ndarray, shape (N, n)
        With `full`: the fluctuation at each point of :func:`disk_grid` (the hub first).
    """
    points = disk_grid(rotor_radius, points_per_radius)
    dist = np.hypot(points[:, None, 0] - points[None, :, 0],
                    points[:, None, 1] - points[None, :, 1])
    freqs = np.arange(n // 2 + 1) / (n * time_step)
    amplitude = np.sqrt(2.0 * spectrum(freqs) * freqs[1])
    amplitude[0] = 0.0
    if n % 2 == 0:
        amplitude[-1] = 0.0
    rng = np.random.default_rng(seed)
    kappa = coherence_decay(freqs, mean_speed, length_scale)
    coeff = np.zeros((points.shape[0], freqs.size), dtype=complex)
    for lo in range(0, freqs.size, chunk):
        k = slice(lo, min(lo + chunk, freqs.size))
        h = np.linalg.cholesky(np.exp(-kappa[k, None, None] * dist[None]))
        phase = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, (h.shape[0], points.shape[0])))
        coeff[:, k] = (np.einsum('fjk,fk->fj', h, phase) * amplitude[k, None]).T
    series = np.fft.irfft(0.5 * n * coeff, n=n, axis=1)
    if full:
        return series[0], series.mean(axis=0), series
    return series[0], series.mean(axis=0)
