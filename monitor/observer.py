"""Software sensing of the braking torque (paper 3.2): a proportional-integral observer.

The observer uses only what the brake control unit has (spec section 6): the
measured reference ground speed v_meas, wheel speed omega_meas and brake
pressure P_meas, plus configuration constants known to the BCU (equivalent
mass, wheel inertia, unloaded radius and vertical stiffness of the tire,
aerodynamic and idle-thrust maps, torque gain K_b). It never reads simulator
truth.

Model (discrete, sample period dt of the trace), states x = [v, omega, F_x, T_b]:

* v_{k+1}     = v_k + dt (-F_x - F_drag(v) + F_thrust(v)) / m_eq
* omega_{k+1} = omega_k + dt (r(v) F_x - T_b) / J_w
* F_x, T_b    : unknown inputs, random walks (the integral part of the observer)

with r(v) the loaded radius from the tire's vertical equilibrium with lift.
Outputs y = [v_meas, omega_meas]. The observer is

    x^-_k = f(x_{k-1});   x_k = x^-_k + L (y_k - C x^-_k)

a PI observer: the rows of L acting on v and omega are its proportional
part, the rows acting on F_x and T_b integrate the output error. L is the
steady-state gain of a :class:`filterpy.kalman.KalmanFilter` on the linearized
model (random-walk intensities in :class:`ObserverParams`), iterated to
convergence.

Between samples the torque is fed forward with the measured (smoothed) pressure
change at the current mu_b_hat (mu_b is nearly constant over 10 ms), and F_x
with the same change over r: the random walks then only carry the slow drift
of mu_b and the tire force, which removes the ramp lag of a pure random walk.
The pressure used there is the centred moving average of P_meas
(``pressure_window`` samples each side): the landing is processed after it
ends, so the estimate at t may use the pressure up to t + 50 ms (with the raw
pressure its noise enters the torque and the errors triple).

From T_b_hat: mu_b_hat = T_b_hat / (K_b P) where P (the centred moving average
of P_meas) >= ``pressure_guard`` (below the guard the ratio is noise over noise
and the sample is excluded: the guard is 4 standard deviations of the
pressure sensor noise); its maneuver mean over the guarded samples,
pressure-weighted (sum T_b_hat / sum K_b P), and E_b_hat = sum T_b_hat omega_meas dt.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba as nb
import numpy as np

from brake_env.params import GRAVITY, AircraftConfig, ModelParams, SensorParams, get_config

from .robust import not_finite


@dataclass(frozen=True)
class ObserverParams:
    """Tuning of the torque observer (all SI).

    Attributes:
        sigma_force: random-walk std of F_x per sample, N *(assumed: tuned on the
            32-scenario quality table, ``brake report quality``; with the
            sensor noise it sets the observer bandwidth)*.
        sigma_torque: random-walk std of T_b per sample, N m *(assumed, tuned likewise)*.
        sigma_speed: model-error std of v per sample, m/s *(assumed, small: the
            aircraft model is known)*.
        sigma_wheel: model-error std of omega per sample, rad/s *(assumed)*.
        pressure_guard: mu_b_hat is computed only where P_meas >= this, Pa
            *(assumed: 2 bar, 4 sigma of the 0.5 bar pressure noise; the lowest
            braking pressures of the pool, light aircraft on ice, are about 3-5 bar)*.
        settle_time: samples in the first ``settle_time`` s of the trace (the
            observer's start-up transient) are left out of the maneuver mean, s
            (default 0: the transient is short, the estimate starts at the true
            free-rolling state T_b = F_x = 0).
        pressure_window: half-width, samples, of the centred moving average of
            P_meas used in the torque feed-forward and the denominator of mu_b_hat
            (the landing is processed after it ends, so a centred window is available). Without it the
            pressure noise biases the ratio by about (sigma_P/P)^2: +2 % on ice.
        mu_prior: mu_b used by the pressure feed-forward while the pressure is
            below the guard (no estimate yet) *(assumed: mid-life nominal level)*.
    """

    sigma_force: float = 1000.0
    sigma_torque: float = 300.0
    sigma_speed: float = 1e-4
    sigma_wheel: float = 1e-3
    pressure_guard: float = 2.0e5
    settle_time: float = 0.0
    pressure_window: int = 5
    mu_prior: float = 0.37

    def __post_init__(self) -> None:
        for name in ("sigma_force", "sigma_torque", "sigma_speed", "sigma_wheel"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        if not (np.isfinite(self.pressure_guard) and self.pressure_guard > 0):
            raise ValueError(f"pressure_guard must be finite and > 0 Pa, got {self.pressure_guard!r}")
        if not (isinstance(self.pressure_window, int) and self.pressure_window >= 0):
            raise ValueError(f"pressure_window must be an integer >= 0, got {self.pressure_window!r}")
        if not (np.isfinite(self.settle_time) and self.settle_time >= 0):
            raise ValueError(f"settle_time must be finite and >= 0 s, got {self.settle_time!r}")


@dataclass(frozen=True)
class VehicleConstants:
    """Configuration constants known to the BCU for one aircraft configuration (SI).

    Attributes:
        mass: equivalent mass carried by the braked wheel m_eq = s m_a, kg.
        inertia: wheel inertia J_w, kg m^2.
        radius: unloaded tire radius, m.
        vertical_stiffness: tire vertical stiffness, N/m.
        lift: s 0.5 rho S C_L, N s^2/m^2.
        drag: s 0.5 rho S C_D, N s^2/m^2.
        thrust0: s T0, idle thrust share at rest, N.
        thrust_fade: speed at which the idle thrust vanishes, m/s.
        torque_gain: K_b, m^3.
        effective_radius: R_eff of the pads (Archard, eq. 8), m.
    """

    mass: float
    inertia: float
    radius: float
    vertical_stiffness: float
    lift: float
    drag: float
    thrust0: float
    thrust_fade: float
    torque_gain: float
    effective_radius: float

    @classmethod
    def from_config(cls, config: AircraftConfig | str, model: ModelParams | None = None) -> VehicleConstants:
        """Constants of ``config`` (a configuration, its name, or a scenario) under ``model`` (default parameters)."""
        config = get_config(config)
        m = model or ModelParams()
        s = m.wheel.load_share
        q = 0.5 * m.aero.air_density * m.aero.reference_area
        return cls(
            mass=s * config.mass,
            inertia=m.wheel.inertia,
            radius=m.wheel.radius,
            vertical_stiffness=m.wheel.vertical_stiffness,
            lift=s * q * m.aero.lift_coefficient,
            drag=s * q * m.aero.drag_coefficient,
            thrust0=s * m.thrust.static_idle_thrust,
            thrust_fade=m.thrust.fade_speed,
            torque_gain=m.brake.torque_gain,
            effective_radius=m.brake.effective_radius,
        )

    def as_array(self) -> np.ndarray:
        return np.array(
            [
                self.mass,
                self.inertia,
                self.radius,
                self.vertical_stiffness,
                self.lift,
                self.drag,
                self.thrust0,
                self.thrust_fade,
                GRAVITY,
                self.torque_gain,
            ]
        )

    def loaded_radius(self, v: float) -> float:
        """Loaded radius from the static vertical equilibrium with lift at speed v, m."""
        return self.radius - max(0.0, (self.mass * GRAVITY - self.lift * v * v) / self.vertical_stiffness)


def design_gain(
    vehicle: VehicleConstants, dt: float, params: ObserverParams | None = None, sensors: SensorParams | None = None
) -> np.ndarray:
    """Steady-state Kalman gain (4 x 2) of the random-walk-augmented wheel/aircraft model.

    Built with :class:`filterpy.kalman.KalmanFilter` (predict/update iterated
    until the gain converges). Linearization: radius at the static loaded
    value, drag slope neglected (both enter only the gain, not the observer's
    nonlinear prediction). ``sensors`` gives the measurement noise R (default:
    the default :class:`~brake_env.params.SensorParams`).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
    # rounded so that traces whose time stamps differ in the last bits share the cached gain
    return _design_gain_cached(vehicle, float(f"{dt:.9g}"), params or ObserverParams(), sensors or SensorParams())


@lru_cache(maxsize=64)
def _design_gain_cached(vehicle: VehicleConstants, dt: float, params: ObserverParams, sens: SensorParams) -> np.ndarray:
    from filterpy.kalman import KalmanFilter

    m, J = vehicle.mass, vehicle.inertia
    r = vehicle.loaded_radius(0.0)
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = np.array(
        [
            [1.0, 0.0, -dt / m, 0.0],
            [0.0, 1.0, dt * r / J, -dt / J],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    kf.H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    kf.Q = np.diag([params.sigma_speed**2, params.sigma_wheel**2, params.sigma_force**2, params.sigma_torque**2])
    kf.R = np.diag([sens.speed_noise**2, sens.wheel_speed_noise**2])
    kf.P = np.diag([1.0, 10.0, 1e8, 1e6])
    prev = None
    for _ in range(20000):
        kf.predict()
        kf.update(np.zeros(2))
        if prev is not None and np.max(np.abs(kf.K - prev) / (np.abs(prev) + 1e-30)) < 1e-10:
            break
        prev = kf.K.copy()
    gain = np.array(kf.K, dtype=np.float64)
    gain.setflags(write=False)
    return gain


@nb.njit(cache=True)
def _observe_torque(v_meas, w_meas, p_s, c, L, dt, guard, mu0, out_v, out_w, out_f, out_t, out_ew):
    """PI observer over a trace; writes the state estimates per sample (row 0: initial guess) and
    the wheel-speed innovation omega_meas - omega_predicted (row 0: 0)."""
    m, J, rbar, kz, lift, drag, th0, vt, g, kb = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9]
    v = v_meas[0]
    w = w_meas[0]
    f = 0.0
    t = 0.0
    out_v[0] = v
    out_w[0] = w
    out_f[0] = f
    out_t[0] = t
    out_ew[0] = 0.0
    for k in range(1, v_meas.shape[0]):
        vp = max(v, 0.0)
        r = rbar - max(0.0, (m * g - lift * vp * vp) / kz)
        thrust = th0 * max(0.0, 1.0 - vp / vt)
        # pressure feed-forward: mu_b constant over one sample, T_b scales with P_b
        pk = p_s[k - 1]
        mu_ff = min(max(t / (kb * pk), 0.05), 1.0) if pk >= guard else mu0
        d_t = kb * mu_ff * (p_s[k] - pk)
        t += d_t
        f += d_t / r
        vpred = v + dt * (-f - drag * vp * vp + thrust) / m
        wpred = w + dt * (r * f - t) / J
        ev = v_meas[k] - vpred
        ew = w_meas[k] - wpred
        out_ew[k] = ew
        v = vpred + L[0, 0] * ev + L[0, 1] * ew
        w = wpred + L[1, 0] * ev + L[1, 1] * ew
        f = f + L[2, 0] * ev + L[2, 1] * ew
        t = t + L[3, 0] * ev + L[3, 1] * ew
        out_v[k] = v
        out_w[k] = w
        out_f[k] = f
        out_t[k] = t


@nb.njit(cache=True)
def _landing_estimates(t_hat, w_meas, p_s, kb, dt, guard, k0, mu):
    """E_b_hat and per-sample mu_b_hat of one landing.

    Returns (E_b_hat, pressure-weighted mean, plain mean of mu_b_hat, guarded samples).

    Sample k >= 1 stands for the interval (k-1, k]: the observer's T_b_hat_k is
    the interval's torque, omega and P are taken at the interval midpoint.
    ``mu`` receives mu_b_hat (NaN where the pressure is below the guard or k < k0).
    """
    e = 0.0
    s = 0.0
    st = 0.0
    sp = 0.0
    n = 0
    mu[0] = np.nan
    for k in range(1, t_hat.shape[0]):
        wm = 0.5 * (w_meas[k - 1] + w_meas[k])
        e += t_hat[k] * wm * dt
        pm = 0.5 * (p_s[k - 1] + p_s[k])
        if k >= k0 and pm >= guard:
            mu[k] = t_hat[k] / (kb * pm)
            s += mu[k]
            st += t_hat[k]
            sp += kb * pm
            n += 1
        else:
            mu[k] = np.nan
    mean = s / n if n > 0 else np.nan
    wmean = st / sp if n > 0 else np.nan
    return e, wmean, mean, n


@nb.njit(cache=True)
def _centred_mean(x, h):
    """Centred moving average of half-width h (shrinking at the ends)."""
    n = x.shape[0]
    out = np.empty(n)
    c = np.zeros(n + 1)
    for i in range(n):
        c[i + 1] = c[i] + x[i]
    for i in range(n):
        a = max(0, i - h)
        b = min(n, i + h + 1)
        out[i] = (c[b] - c[a]) / (b - a)
    return out


@dataclass(frozen=True)
class TorqueEstimate:
    """Result of :meth:`TorqueObserver.estimate` for one landing.

    Attributes:
        torque: T_b_hat per sample, N m (row 0 = touchdown guess 0).
        force: F_x_hat per sample, N.
        mu_b: mu_b_hat per sample (NaN where the pressure is below the guard, and at row 0).
        energy: E_b_hat, J.
        mu_b_mean: maneuver mean of mu_b_hat over the guarded samples, weighted by
            the pressure: sum T_b_hat / sum K_b P_b (NaN if no sample passes the guard).
            This is the statistic the monitor uses; the bench characterization
            computes the same statistic with the true torque.
        mu_b_mean_unweighted: plain mean of mu_b_hat over the same samples
            (weights the torque noise by 1/P_b: about 2.5 x the error on snow and ice).
        n_guarded: number of samples in these means.
        wheel_innovation: omega_meas minus the observer's one-step prediction per sample, rad/s
            (row 0: 0): white noise of the wheel-speed sensor plus what the model misses; the
            sensor checks (:mod:`monitor.sensor_checks`) look for spikes and excess noise in it.
    """

    torque: np.ndarray
    force: np.ndarray
    mu_b: np.ndarray
    energy: float
    mu_b_mean: float
    mu_b_mean_unweighted: float
    n_guarded: int
    wheel_innovation: np.ndarray | None = None


class TorqueObserver:
    """PI torque observer (paper 3.2); stateless between landings.

    Args:
        params: tuning (:class:`ObserverParams`).
        model: the model parameters whose configuration constants the BCU knows.
    """

    def __init__(self, params: ObserverParams | None = None, model: ModelParams | None = None):
        self.params = params or ObserverParams()
        self.model = model or ModelParams()

    def vehicle(self, config: AircraftConfig | str) -> VehicleConstants:
        """The BCU's constants of ``config`` (a configuration, its name, or a scenario)."""
        return VehicleConstants.from_config(config, self.model)

    def estimate(
        self, v_meas: np.ndarray, omega_meas: np.ndarray, p_meas: np.ndarray, dt: float, config: AircraftConfig | str
    ) -> TorqueEstimate:
        """Run the observer over one landing's measured signals (SI, one sample per dt s) flown in
        ``config`` (an ``AircraftConfig``, its name such as ``"heavy"``, or a scenario)."""
        v_meas, omega_meas, p_meas = (np.ascontiguousarray(a, dtype=np.float64) for a in (v_meas, omega_meas, p_meas))
        n = v_meas.shape[0]
        if v_meas.ndim != 1 or omega_meas.shape != (n,) or p_meas.shape != (n,):
            raise ValueError("v_meas, omega_meas and p_meas must be 1-D arrays of the same length")
        if n < 2:
            raise ValueError(f"a landing trace needs at least 2 samples, got {n}")
        if not_finite(v_meas) or not_finite(omega_meas) or not_finite(p_meas):
            raise ValueError("the measured signals contain NaN or infinite values")
        veh = self.vehicle(config)
        L = design_gain(veh, dt, self.params, self.model.sensors)
        out = [np.empty(n) for _ in range(5)]
        p_s = _centred_mean(p_meas, self.params.pressure_window) if self.params.pressure_window else p_meas
        pr = self.params
        _observe_torque(v_meas, omega_meas, p_s, veh.as_array(), L, float(dt), pr.pressure_guard, pr.mu_prior, *out)
        t_hat = out[3]
        k0 = int(round(self.params.settle_time / dt)) + 1
        mu = np.empty(n)
        e, wmean, mean, ng = _landing_estimates(
            t_hat, omega_meas, p_s, veh.torque_gain, float(dt), self.params.pressure_guard, k0, mu
        )
        return TorqueEstimate(t_hat, out[2], mu, float(e), float(wmean), float(mean), int(ng), out[4])


def bench_mu_b_mean(
    torque: np.ndarray, p_meas: np.ndarray, torque_gain: float, params: ObserverParams | None = None
) -> float:
    """The test bench's maneuver mean of mu_b (paper 3.2: the GMM is built with measured torque).

    The same statistic as :attr:`TorqueEstimate.mu_b_mean` (same smoothed pressure,
    guard and pressure weighting) with the bench's torque in place of T_b_hat.
    ``torque`` is sampled at the trace instants; interval k uses its midpoint.
    """
    pr = params or ObserverParams()
    torque = np.ascontiguousarray(torque, dtype=np.float64)
    p_meas = np.ascontiguousarray(p_meas, dtype=np.float64)
    if torque.ndim != 1 or p_meas.shape != torque.shape or torque.size < 1:
        raise ValueError("torque and p_meas must be 1-D arrays of the same length >= 1")
    return float(_bench_mean(torque, p_meas, float(torque_gain), pr.pressure_window, pr.pressure_guard))


@nb.njit(cache=True)
def _bench_mean(torque, p_meas, kb, window, guard):
    """:func:`bench_mu_b_mean`'s statistic, in one compiled call (the interval torque at the
    midpoints, the smoothed pressure, :func:`_landing_estimates`' weighted mean)."""
    p_s = _centred_mean(p_meas, window) if window else p_meas
    n = torque.shape[0]
    t_mid = np.empty(n)
    t_mid[0] = torque[0]
    for k in range(1, n):
        t_mid[k] = 0.5 * (torque[k] + torque[k - 1])
    mu = np.empty(n)
    return _landing_estimates(t_mid, np.zeros(n), p_s, kb, 0.01, guard, 1, mu)[1]
