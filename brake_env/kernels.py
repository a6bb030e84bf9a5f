"""Compiled physics kernels of the single-wheel landing model (spec sections 2-4, 6).

The kernels work on flat float64 arrays so that one landing, a Python env
and a batch of landings all run the same compiled code:

* ``p``: the parameter vector of one landing (layout ``P_*``, packed by
  :func:`brake_env.model.pack_params`);
* ``s``: the state vector (layout ``S_*``), physical states followed by the
  per-landing accumulators and the transport-delay ring buffer;
* ``noise``: three standard-normal draws per control step (speed, wheel
  speed, pressure sensors), drawn by the caller's generator.

Model (states x, v_a, omega, z, z_dot, P_b, P_b_dot; input servo current i_b):

* m_eq dv/dt = -F_x - F_drag + F_thrust, F_x = F_z mu(lambda)   (Burckhardt, paper eq. 3)
* J_w domega/dt = r F_x - T_b, T_b = K_b mu_b P_b                (paper 2.2)
* m_eq d2z/dt2 = m_eq g - F_lift - F_z, F_z = max(0, k_z z + c_z z_dot), r = r_bar - z
* P_cmd = P_max g(i_b), delayed by the transport delay, then
  d2P/dt2 = w_n^2 (P_cmd - P) - 2 zeta w_n dP/dt, P in [0, P_max]
* d gamma = m_w P_b omega R_eff dt (Archard, paper eq. 8; m_w the fault's wear multiplier)

Integration: semi-implicit Euler at dt = control_period/substeps, with the
stiff wheel equation linearly implicit (its stabilizing Jacobian part
-r^2 F_z mu'(lambda)/v_a treated implicitly), which keeps the step stable
down to the stop speed in every scenario. Slip uses the symmetric extension
mu(-lambda) = -mu(lambda) so that a wheel spinning faster than free rolling is
pulled back.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .fastexp import exp as _exp
from .numba_cache import drop_stale_cache, kernel_sources

# the kernels inline brake_env.fastexp: drop their cache when it changes
drop_stale_cache(__file__, kernel_sources("fastexp"))


# ---- slot layouts ----------------------------------------------------------------
class SlotLayout:
    """The slots of a flat float64 vector, numbered in the order they are declared.

    ``X = layout.slot("X", doc, size)`` gives slot ``X`` the next free index (a block of ``size``
    entries from it) and returns that index: the module keeps it as a plain ``int`` global, which
    numba compiles as a constant. Inserting a slot renumbers the ones after it; no index is
    written by hand. ``layout.slots`` is the one ordered list of ``(name, index, size, doc)``.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.slots: list[tuple[str, int, int, str]] = []
        self.size = 0
        """Entries so far (the vector's length once every slot is declared)."""

    def slot(self, name: str, doc: str = "", size: int = 1) -> int:
        """Declare the next slot (``size`` entries); returns its first index."""
        if any(n == name for n, *_ in self.slots):
            raise ValueError(f"{self.name}: slot {name} declared twice")
        if size < 1:
            raise ValueError(f"{self.name}: slot {name} needs size >= 1, got {size}")
        index = self.size
        self.slots.append((name, index, size, doc))
        self.size += size
        return index

    def index(self) -> dict[str, int]:
        """Slot name -> first index."""
        return {n: i for n, i, _, _ in self.slots}


# ---- parameter vector layout -------------------------------------------------
PARAM_LAYOUT = SlotLayout("parameter vector")
"""The parameter vector ``p`` (``P_*``), packed by :func:`brake_env.model.pack_params`."""
_p = PARAM_LAYOUT.slot
P_MASS = _p("P_MASS", "equivalent mass m_eq = s m_a, kg")
P_V0 = _p("P_V0", "touchdown speed, m/s")
P_TH1 = _p("P_TH1", "Burckhardt theta_1 of the runway")
P_TH2 = _p("P_TH2", "Burckhardt theta_2 of the runway")
P_TH3 = _p("P_TH3", "Burckhardt theta_3 of the runway")
P_G = _p("P_G", "gravity, m/s^2")
P_RBAR = _p("P_RBAR", "unloaded radius, m")
P_J = _p("P_J", "wheel inertia, kg m^2")
P_KZ = _p("P_KZ", "tire vertical stiffness, N/m")
P_CZ = _p("P_CZ", "tire vertical damping, N s/m")
P_LIFT = _p("P_LIFT", "s 0.5 rho S C_L, N s^2/m^2")
P_DRAG = _p("P_DRAG", "s 0.5 rho S C_D")
P_THRUST0 = _p("P_THRUST0", "s T0, N")
P_VT = _p("P_VT", "thrust fade speed, m/s")
P_IMAX = _p("P_IMAX", "servo valve maximum current, A")
P_IDEAD = _p("P_IDEAD", "servo valve dead-band current, A")
P_ISAT = _p("P_ISAT", "servo valve saturation current, A")
P_BETA = _p("P_BETA", "servo valve gain curvature")
P_WN = _p("P_WN", "actuator natural frequency, rad/s")
P_ZETA = _p("P_ZETA", "actuator damping ratio")
P_NDELAY = _p("P_NDELAY", "transport delay in physics steps")
P_PMAX = _p("P_PMAX", "maximum brake pressure, Pa")
P_KB = _p("P_KB", "brake torque gain")
P_REFF = _p("P_REFF", "brake effective radius, m")
P_MUB = _p("P_MUB", "mu_b level of this landing")
P_SHAPE_A = _p("P_SHAPE_A", "mu_b speed-shape slope of the payload class")
P_SHAPE_B = _p("P_SHAPE_B", "mu_b speed-shape curvature of the payload class")
P_WEARMULT = _p("P_WEARMULT", "wear-rate multiplier of this landing")
P_DT = _p("P_DT", "physics step, s")
P_NSUB = _p("P_NSUB", "physics steps per control step")
P_VSTOP = _p("P_VSTOP", "stop speed, m/s")
P_VLOCK = _p("P_VLOCK", "lock detection minimum speed, m/s")
P_LAMLOCK = _p("P_LAMLOCK", "lock slip")
P_GAMMAF = _p("P_GAMMAF", "gamma at end of life, Pa m")
P_LAMREF = _p("P_LAMREF", "reference slip of the slip statistics")
P_TMAX = _p("P_TMAX", "time limit, s")
P_SIG_V = _p("P_SIG_V", "speed sensor noise")
P_SIG_W = _p("P_SIG_W", "wheel speed sensor noise")
P_SIG_P = _p("P_SIG_P", "pressure sensor noise")
P_XRUNWAY = _p("P_XRUNWAY", "runway length, m")
P_TREF = _p("P_TREF", "reward time scale, s")
P_WWEAR = _p("P_WWEAR", "reward wear weight")
P_GREF = _p("P_GREF", "reward wear normalization (gamma per nominal landing), Pa m")
P_CLOCK = _p("P_CLOCK", "reward lock penalty")
P_COVERRUN = _p("P_COVERRUN", "reward overrun penalty")
P_GAMMA0 = _p("P_GAMMA0", "gamma of the brake at the start of the landing")
P_VSCALE = _p("P_VSCALE", "observation speed scale, m/s")
P_WTIRE = _p("P_WTIRE", "reward tire-wear weight (0: no tire term, v0)")
P_TIRE_EREF = _p("P_TIRE_EREF", "reward tire-wear normalization: tire slip energy of an average nominal landing, J")
P_EOL_ENDS = _p("P_EOL_ENDS", "1: reaching gamma_f ends the landing (v0); 0: the landing completes (v1)")
# faults (brake_env.faults packs them; all 0 on a healthy system, whose arithmetic they never touch)
P_SF_FLAG = _p("P_SF_FLAG", "1: a sensor fault acts in this landing")
P_SF_KEY = _p("P_SF_KEY", "key of the counter-based random numbers of spikes and dropouts (an integer < 2^53)")
SENSOR_FAULT_LAYOUT = SlotLayout("sensor fault block")
"""One sensor's block of fault values (``SF_*``, offsets within the block)."""
_sf = SENSOR_FAULT_LAYOUT.slot
SF_ON = _sf("SF_ON", "onset time, s")
SF_GAIN = _sf("SF_GAIN", "gain")
SF_BIAS = _sf("SF_BIAS", "bias (SI)")
SF_DRIFT = _sf("SF_DRIFT", "drift (SI/s)")
SF_NOISE = _sf("SF_NOISE", "noise factor")
SF_STUCK = _sf("SF_STUCK", "stuck (0/1)")
SF_SPIKE_P = _sf("SF_SPIKE_P", "spike probability")
SF_SPIKE_A = _sf("SF_SPIKE_A", "spike size")
SF_DROP_P = _sf("SF_DROP_P", "dropout probability")
SF_N = SENSOR_FAULT_LAYOUT.size
P_SF_BASE = _p("P_SF_BASE", "per sensor j (0 v_ref, 1 omega, 2 P_b): SF_N values at P_SF_BASE + SF_N j", 3 * SF_N)
P_AF_FLAG = _p("P_AF_FLAG", "1: an actuator fault acts in this landing")
P_AF_ON = _p("P_AF_ON", "its onset time within the landing, s")
P_AF_GAIN = _p("P_AF_GAIN", "factor on the commanded pressure from the onset (a leak: 1 - loss)")
P_AF_STUCK = _p("P_AF_STUCK", "0: valve free; 1: stuck at the last command before the onset; 2: stuck at P_AF_STUCKP")
P_AF_STUCKP = _p("P_AF_STUCKP", "pressure command of a valve stuck at a fixed position, Pa")
P_AF_WN = _p("P_AF_WN", "valve bandwidth from the onset, rad/s (0: unchanged)")
P_RW_N = _p("P_RW_N", "runway friction patches in this landing (0: one friction over the whole runway)")
RW_MAX = 3
P_RW_BASE = _p("P_RW_BASE", "patch i at P_RW_BASE + 4 i: (x_start m, th1, th2, th3); sorted by x_start", 4 * RW_MAX)
P_IRISE = _p("P_IRISE", "largest rise of the servo current per control period, A (inf: no limit)")
P_CLOCK_V = _p("P_CLOCK_V", "reward lock penalty per m/s of aircraft speed at the lock (0: none)")
N_PARAMS = PARAM_LAYOUT.size

# ---- state vector layout -------------------------------------------------------
STATE_LAYOUT = SlotLayout("state vector")
"""The state vector ``s`` (``S_*``): physical states, per-landing accumulators, the delay ring buffer."""
_s = STATE_LAYOUT.slot
S_X = _s("S_X", "position along the runway, m")
S_V = _s("S_V", "aircraft speed, m/s")
S_W = _s("S_W", "wheel speed, rad/s")
S_Z = _s("S_Z", "tire deflection, m")
S_ZD = _s("S_ZD", "tire deflection rate, m/s")
S_P = _s("S_P", "brake pressure, Pa")
S_PD = _s("S_PD", "brake pressure rate, Pa/s")
S_T = _s("S_T", "time since touchdown, s")
S_GAMMA = _s("S_GAMMA", "true gamma increment of this landing (multiplier included)")
S_ENERGY = _s("S_ENERGY", "true brake energy of this landing, J")
S_SLIP_SQ = _s("S_SLIP_SQ", "sum of (lambda - lambda_ref)^2 at control instants with v > lock_min_speed")
S_SLIP_N = _s("S_SLIP_N", "control instants counted in S_SLIP_SQ")
S_PEAK_SLIP = _s("S_PEAK_SLIP", "peak slip of this landing")
S_STEPS = _s("S_STEPS", "control steps of this landing")
S_DIDX = _s("S_DIDX", "ring-buffer index")
S_CURRENT = _s("S_CURRENT", "current applied in the last control step, A")
S_OVERRUN = _s("S_OVERRUN", "1 once x passed the runway length")
S_TB = _s("S_TB", "true brake torque at the end of the last control step, N m")
S_MUB = _s("S_MUB", "true mu_b at the end of the last control step")
S_SLIP = _s("S_SLIP", "true slip at the end of the last control step")
S_FZ = _s("S_FZ", "vertical load, N")
S_ARCHARD = _s("S_ARCHARD", "healthy-rate Archard increment of this landing (multiplier 1), Pa m")
S_TIRE_E = _s("S_TIRE_E", "tire slip energy of this landing, integral of F_x (v_a - omega r) dt, J")
S_HIGH_SLIP_T = _s("S_HIGH_SLIP_T", "time with the true slip above HIGH_SLIP at the control instants, s")
S_WHEEL_STOP_T = _s("S_WHEEL_STOP_T", "time with the wheel standing still while the aircraft rolls, s")
S_TIRE_PREV = _s("S_TIRE_PREV", "tire slip energy at the previous control instant, J (the reward's tire increment)")
S_HOLD = _s("S_HOLD", "last sample each sensor delivered (what a stuck or dropped-out sensor repeats)", 3)
S_HOLD_SET = _s("S_HOLD_SET", "bit j set once sensor j delivered a sample in this landing")
S_LAST_CMD = _s("S_LAST_CMD", "commanded pressure of the last control step, Pa (what a stuck valve keeps)")
N_DELAY_MAX = 128
S_DBUF = _s("S_DBUF", "transport-delay ring buffer of commanded pressures, Pa", N_DELAY_MAX)
N_STATE = STATE_LAYOUT.size

# ---- status codes of a control step -------------------------------------------
RUNNING = 0
STOPPED = 1
LOCKED = 2
END_OF_LIFE = 3
TIME_LIMIT = 4
STATUS_NAMES = ("running", "stopped", "locked", "end_of_life", "time_limit")

HIGH_SLIP = 0.3
"""Slip above which a landing's time is counted in ``S_HIGH_SLIP_T`` (past every runway's peak but cobblestone's)."""

# ---- observation layout ----------------------------------------------------------
OBS_LAYOUT = SlotLayout("observation")
"""The v0 observation (``OBS_*``, float32), each entry normalized."""
OBS_SPEED = OBS_LAYOUT.slot("OBS_SPEED", "measured speed / speed scale")
OBS_WHEEL = OBS_LAYOUT.slot("OBS_WHEEL", "measured wheel speed r / speed scale")
OBS_SLIP = OBS_LAYOUT.slot("OBS_SLIP", "slip from the measurements")
OBS_PRESSURE = OBS_LAYOUT.slot("OBS_PRESSURE", "measured pressure / maximum pressure")
OBS_ACTION = OBS_LAYOUT.slot("OBS_ACTION", "last action")
N_OBS = OBS_LAYOUT.size
OBS_LOW = np.array([0.0, 0.0, -1.0, -0.2, -1.0], dtype=np.float32)
OBS_HIGH = np.array([1.5, 1.5, 1.0, 1.2, 1.0], dtype=np.float32)

_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def burckhardt(lam, th1, th2, th3):
    """Tire friction mu(lambda) and d mu/d lambda for lambda in [-1, 1] (odd extension of paper eq. 3).

    One exponential for both; the slope is 0 at |lambda| = 1 (the clip of the slip).
    """
    a = abs(lam)
    ex = _exp(-th2 * a)
    m = th1 * (1.0 - ex) - th3 * a
    slope = th1 * th2 * ex - th3 if a < 1.0 else 0.0
    return (m if lam >= 0.0 else -m), slope


@nb.njit(**_JIT)
def true_slip(v, w, r):
    """Longitudinal slip 1 - omega r / v_a (paper eq. 2), clipped to [-1, 1]."""
    lam = 1.0 - w * r / max(v, 1e-3)
    return min(1.0, max(-1.0, lam))


@nb.njit(**_JIT)
def brake_friction(v, v0, level, shape_a, shape_b):
    """Brake friction mu_b: landing level times the payload-class speed shape (spec 4)."""
    sn = min(max(v / v0, 0.0), 1.0)
    return level * (1.0 + shape_a * (sn - 0.5) + shape_b * (sn * sn - 1.0 / 3.0))


@nb.njit(**_JIT)
def mu_brake(p, v):
    """:func:`brake_friction` with the landing's parameters."""
    return brake_friction(v, p[P_V0], p[P_MUB], p[P_SHAPE_A], p[P_SHAPE_B])


@nb.njit(**_JIT)
def commanded_pressure(p, i_b):
    """Static servo-valve map: current (A) -> commanded pressure (Pa), dead band and saturation."""
    u = (i_b - p[P_IDEAD]) / (p[P_ISAT] - p[P_IDEAD])
    u = min(max(u, 0.0), 1.0)
    return p[P_PMAX] * ((1.0 - p[P_BETA]) * u + p[P_BETA] * u * u)


@nb.njit(**_JIT)
def vertical_equilibrium(p, v):
    """Static tire deflection z with lift at speed v, m."""
    return max(0.0, (p[P_MASS] * p[P_G] - p[P_LIFT] * v * v) / p[P_KZ])


@nb.njit(**_JIT)
def init_state(s, p):
    """Touchdown: speed v0, vertical equilibrium, wheel free rolling, brake released."""
    s[:] = 0.0
    v0 = p[P_V0]
    z0 = vertical_equilibrium(p, v0)
    s[S_V] = v0
    s[S_Z] = z0
    s[S_W] = v0 / (p[P_RBAR] - z0)
    s[S_MUB] = mu_brake(p, v0)
    s[S_FZ] = p[P_KZ] * z0


@nb.njit(**_JIT, inline="always")
def _step_params(p):
    """The parameters one physics step reads, as a tuple (kept in registers by the loops)."""
    return (
        p[P_DT], p[P_KZ], p[P_CZ], p[P_RBAR], p[P_TH1], p[P_TH2], p[P_TH3], p[P_KB], p[P_REFF],
        p[P_WEARMULT], p[P_WN], p[P_ZETA], p[P_PMAX], p[P_J], p[P_THRUST0], p[P_VT], p[P_DRAG],
        p[P_MASS], p[P_G], p[P_LIFT], p[P_V0], p[P_MUB], p[P_SHAPE_A], p[P_SHAPE_B],
    )  # fmt: skip


@nb.njit(**_JIT, inline="always")
def _load(s):
    return (
        s[S_X], s[S_V], s[S_W], s[S_Z], s[S_ZD], s[S_P], s[S_PD], s[S_T],
        s[S_GAMMA], s[S_ARCHARD], s[S_ENERGY], s[S_TB], s[S_MUB], s[S_FZ], s[S_TIRE_E],
    )  # fmt: skip


@nb.njit(**_JIT, inline="always")
def _store(s, st):
    (s[S_X], s[S_V], s[S_W], s[S_Z], s[S_ZD], s[S_P], s[S_PD], s[S_T],
     s[S_GAMMA], s[S_ARCHARD], s[S_ENERGY], s[S_TB], s[S_MUB], s[S_FZ], s[S_TIRE_E]) = st  # fmt: skip


@nb.njit(**_JIT, inline="always")
def _actuator_step(P, Pd, p_in, dt, wn, zeta, pmax):
    """The actuator over one physics step: second-order lag, semi-implicit Euler, P in [0, P_max]."""
    Pd += dt * (wn * wn * (p_in - P) - 2.0 * zeta * wn * Pd)
    if abs(Pd) < 1e-150:
        Pd = 0.0  # a settled pressure: keep the rate out of subnormal floats (3x slower arithmetic)
    P += dt * Pd
    if P < 0.0:
        P = 0.0
        Pd = max(Pd, 0.0)
    elif P > pmax:
        P = pmax
        Pd = min(Pd, 0.0)
    return P, Pd


REPLAY_SLOTS = np.array([P_DT, P_NSUB, P_NDELAY, P_WN, P_ZETA, P_PMAX, P_IDEAD, P_ISAT, P_BETA, P_AF_FLAG])
"""The parameters :func:`replay_pressure` reads, and the actuator-fault flag (its replay has none).
A landing simulated with parameters equal to the replay's at these slots had the replay's actuator:
its true pressure at the control instants is the replay of its currents, bit for bit (the same
operations from the same released state; ``tests/test_sensor_checks.py`` holds it)."""


@nb.njit(**_JIT)
def replay_pressure(p, currents, out):
    """The brake pressure the healthy actuator model gives for the servo currents of a landing.

    ``currents[k]`` is the current held over control step k (k >= 1; ``currents[0]``, touchdown,
    is unused); ``out[k]`` the pressure at control instant k (``out[0]`` = 0, the brake released at
    touchdown). The same operations as the simulator's actuator (delay line, lag, limits), so on a
    healthy system ``out`` is the true pressure and P_meas - out is the sensor noise alone.
    """
    dt, wn, zeta, pmax = p[P_DT], p[P_WN], p[P_ZETA], p[P_PMAX]
    nd = int(p[P_NDELAY])
    nsub = int(p[P_NSUB])
    buf = np.zeros(max(nd, 1))
    k = 0
    P = 0.0
    Pd = 0.0
    out[0] = 0.0
    for i in range(1, currents.shape[0]):
        p_cmd = commanded_pressure(p, currents[i])
        for _ in range(nsub):
            if nd > 0:
                p_in = buf[k]
                buf[k] = p_cmd
                k = k + 1 if k + 1 < nd else 0
            else:
                p_in = p_cmd
            P, Pd = _actuator_step(P, Pd, p_in, dt, wn, zeta, pmax)
        out[i] = P


@nb.njit(**_JIT, inline="always")
def _friction_arg(st, q):
    """The argument of the tire friction's exponential at the start of a physics step, -theta2 |lambda|."""
    return -q[5] * abs(true_slip(st[1], st[2], q[3] - st[3]))


@nb.njit(**_JIT, inline="always")
def _friction_exp(st, q):
    """exp(-theta2 |lambda|) (:func:`brake_env.fastexp.exp`: the C library's exponential, bit for bit).

    Split from the rest of the step (:func:`_substep_ex`) so that the batched lane kernel
    (:mod:`brake_env.lanes`) can compute it vectorized across lanes; the single env composes the
    two, in the same order.
    """
    return _exp(_friction_arg(st, q))


@nb.njit(**_JIT, inline="always")
def _substep(st, q, p_in):
    """One physics step dt on the state tuple ``st`` with delayed commanded pressure p_in (Pa)."""
    return _substep_ex(st, q, p_in, _friction_exp(st, q))


@nb.njit(**_JIT, inline="always")
def _substep_ex(st, q, p_in, ex):
    """:func:`_substep` given the step's friction exponential ``ex`` (:func:`_friction_exp`).

    Branch-free in effect (every ``if`` is a select), so it vectorizes across lanes.
    """
    x, v, w, z, zd, P, Pd, t, gam, arch, en, _, _, _, et = st
    (dt, kz, cz, rbar, th1, th2, th3, kb, reff, wmult, wn, zeta, pmax, J, thr0, vt, drag, mass, g, lift,
     v0, mub0, sha, shb) = q  # fmt: skip

    fz = max(0.0, kz * z + cz * zd)
    r = rbar - z
    lam = true_slip(v, w, r)
    # Burckhardt friction and slope (burckhardt(), with the exponential given)
    a = abs(lam)
    m = th1 * (1.0 - ex) - th3 * a
    slope = th1 * th2 * ex - th3 if a < 1.0 else 0.0
    mu = m if lam >= 0.0 else -m
    fx = fz * mu
    mub = brake_friction(v, v0, mub0, sha, shb)
    tb = kb * mub * P

    # wear and energy with the state at the start of the step
    archard = P * w * reff * dt
    arch += archard
    gam += wmult * archard
    en += tb * w * dt
    et += fx * (v - w * r) * dt  # dissipated in the tire's contact patch (slip energy)

    P, Pd = _actuator_step(P, Pd, p_in, dt, wn, zeta, pmax)

    # wheel: linearly implicit in omega on the stabilizing part of the Jacobian
    f = r * fx - tb
    stiff = r * r * fz * max(slope, 0.0) / max(v, 1e-3)
    w_new = w + dt * f / (J + dt * stiff)
    if w_new < 0.0:
        w_new = 0.0  # the brake holds a locked wheel (Coulomb friction)

    # aircraft longitudinal motion
    thrust = thr0 * max(0.0, 1.0 - v / vt)
    acc = (-fx - drag * v * v + thrust) / mass
    v_new = max(0.0, v + dt * acc)

    # tire vertical spring-damper
    zdd = g - (lift * v * v + fz) / mass
    zd += dt * zdd
    z += dt * zd
    return (x + dt * v_new, v_new, w_new, z, zd, P, Pd, t + dt, gam, arch, en, tb, mub, fz, et)


@nb.njit(**_JIT, inline="always")
def _delayed(s, k, nd, p_cmd):
    """Transport delay: ring buffer of commanded pressures, nd physics steps long; (p_in, next k)."""
    if nd > 0:
        p_in = s[S_DBUF + k]
        s[S_DBUF + k] = p_cmd
        return p_in, (k + 1 if k + 1 < nd else 0)
    return p_cmd, k


@nb.njit(**_JIT, inline="always")
def _with_runway(q, p, x):
    """The step parameters with the friction of the runway patch at position x (``P_RW_*``)."""
    th1, th2, th3 = q[4], q[5], q[6]
    for i in range(int(p[P_RW_N])):
        b = P_RW_BASE + 4 * i
        if x >= p[b]:
            th1, th2, th3 = p[b + 1], p[b + 2], p[b + 3]
    return q[:4] + (th1, th2, th3) + q[7:]


@nb.njit(**_JIT)
def advance(s, p, p_cmd, nsub):
    """``nsub`` physics steps with commanded pressure p_cmd (Pa), the state held in registers."""
    q = _step_params(p)
    st = _load(s)
    nd = int(p[P_NDELAY])
    k = int(s[S_DIDX])
    if p[P_RW_N] == 0.0:
        for _ in range(nsub):
            p_in, k = _delayed(s, k, nd, p_cmd)
            st = _substep(st, q, p_in)
    else:  # friction patches: the tire meets the friction of where it is at every physics step
        for _ in range(nsub):
            p_in, k = _delayed(s, k, nd, p_cmd)
            st = _substep(st, _with_runway(q, p, st[0]), p_in)
    s[S_DIDX] = k
    _store(s, st)


@nb.njit(**_JIT)
def physics_step(s, p, p_cmd):
    """Advance the physical state by one physics step dt with commanded pressure p_cmd (Pa)."""
    advance(s, p, p_cmd, 1)


@nb.njit(**_JIT)
def action_to_current(p, a):
    """Action in [-1, 1] (already clipped) -> servo current in [0, i_max], A."""
    return 0.5 * (a + 1.0) * p[P_IMAX]


@nb.njit(**_JIT)
def _mix64(x):
    """splitmix64's finalizer: a well-mixed 64-bit integer from a counter."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@nb.njit(**_JIT)
def fault_uniform(key, sample, j, k):
    """A uniform number in [0, 1) for draw k of sensor j at sample index ``sample`` of a landing:
    counter-based (no generator state), so faults never shift the sensor noise stream."""
    c = np.uint64(key) + np.uint64(sample) * np.uint64(16) + np.uint64(4 * j + k)
    return float(_mix64(c) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(**_JIT)
def faulty_sensor(s, p, j, true_value, sigma, z):
    """Sensor j's sample under its fault (``P_SF_BASE`` block): before the onset time the healthy
    reading; from it on ``gain (x + noise_factor sigma z) + bias + drift (t - onset)``, plus a
    spike of +-size with the spike probability, while a stuck sensor repeats its last healthy
    sample and a dropped-out sample (dropout probability) repeats the last delivered one."""
    b = P_SF_BASE + SF_N * j
    bit = 1 << j
    held = (int(s[S_HOLD_SET]) & bit) != 0
    t = s[S_T]
    if t < p[b + SF_ON]:
        m = true_value + sigma * z
    else:
        if p[b + SF_STUCK] != 0.0 and held:
            return s[S_HOLD + j]
        m = p[b + SF_GAIN] * (true_value + sigma * p[b + SF_NOISE] * z) + p[b + SF_BIAS]
        m += p[b + SF_DRIFT] * (t - p[b + SF_ON])
        n = s[S_STEPS]
        if p[b + SF_SPIKE_P] > 0.0 and fault_uniform(p[P_SF_KEY], n, j, 0) < p[b + SF_SPIKE_P]:
            m += p[b + SF_SPIKE_A] if fault_uniform(p[P_SF_KEY], n, j, 1) < 0.5 else -p[b + SF_SPIKE_A]
        if p[b + SF_DROP_P] > 0.0 and held and fault_uniform(p[P_SF_KEY], n, j, 2) < p[b + SF_DROP_P]:
            return s[S_HOLD + j]
        if p[b + SF_STUCK] != 0.0:
            m = true_value + sigma * z  # stuck from the first sample: it repeats that one
    s[S_HOLD + j] = m
    s[S_HOLD_SET] = float(int(s[S_HOLD_SET]) | bit)
    return m


@nb.njit(**_JIT)
def actuator_fault(s, p, p_cmd):
    """The pressure command reaching the brake under an actuator fault (``P_AF_*``): from the
    onset time a leak scales it, a stuck valve holds it, a slow valve lowers the bandwidth."""
    if s[S_T] < p[P_AF_ON]:
        s[S_LAST_CMD] = p_cmd
        return p_cmd
    if p[P_AF_WN] > 0.0:
        p[P_WN] = p[P_AF_WN]  # read by the next advance(): the valve is slower from now on
    if p[P_AF_STUCK] == 1.0:
        p_cmd = s[S_LAST_CMD]
    elif p[P_AF_STUCK] == 2.0:
        p_cmd = p[P_AF_STUCKP]
    else:
        s[S_LAST_CMD] = p_cmd
    return p_cmd * p[P_AF_GAIN]


@nb.njit(**_JIT, inline="always")
def observe(s, p, noise, obs):
    """BCU measurements with sensor noise, normalized into ``obs`` (float32, clipped to the space).

    obs = [v_ref/v_scale, omega r_est/v_scale, slip_meas, P_b/P_max, last action], with
    r_est = r_bar - z_eq(v_ref) the loaded radius of the tire's static equilibrium under
    weight minus lift at the measured speed (the BCU knows the configuration).
    """
    if p[P_SF_FLAG] == 0.0:
        v_m = s[S_V] + p[P_SIG_V] * noise[0]
        w_m = s[S_W] + p[P_SIG_W] * noise[1]
        p_m = s[S_P] + p[P_SIG_P] * noise[2]
    else:
        v_m = faulty_sensor(s, p, 0, s[S_V], p[P_SIG_V], noise[0])
        w_m = faulty_sensor(s, p, 1, s[S_W], p[P_SIG_W], noise[1])
        p_m = faulty_sensor(s, p, 2, s[S_P], p[P_SIG_P], noise[2])
    vs = p[P_VSCALE]
    r_est = p[P_RBAR] - vertical_equilibrium(p, v_m)  # BCU's loaded radius with lift at v_ref
    slip_m = 1.0 - w_m * r_est / max(v_m, p[P_VSTOP])
    a_last = 2.0 * s[S_CURRENT] / p[P_IMAX] - 1.0
    obs[OBS_SPEED] = min(max(v_m / vs, OBS_LOW[0]), OBS_HIGH[0])
    obs[OBS_WHEEL] = min(max(w_m * r_est / vs, OBS_LOW[1]), OBS_HIGH[1])
    obs[OBS_SLIP] = min(max(slip_m, OBS_LOW[2]), OBS_HIGH[2])
    obs[OBS_PRESSURE] = min(max(p_m / p[P_PMAX], OBS_LOW[3]), OBS_HIGH[3])
    obs[OBS_ACTION] = min(max(a_last, OBS_LOW[4]), OBS_HIGH[4])
    return v_m, w_m, p_m


@nb.njit(**_JIT, inline="always")
def control_begin(s, p, a):
    """First part of a control step: clip ``a``, set the current (at most ``P_IRISE`` above the last
    one); returns (p_cmd, v, gamma, substeps)."""
    a = min(max(a, -1.0), 1.0)
    i_b = action_to_current(p, a)
    i_up = s[S_CURRENT] + p[P_IRISE]  # the rise-rate limit (inf: none; a release is never limited)
    if i_b > i_up:
        i_b = i_up
    p_cmd = commanded_pressure(p, i_b)
    if p[P_AF_FLAG] != 0.0:
        p_cmd = actuator_fault(s, p, p_cmd)
    s[S_CURRENT] = i_b
    return p_cmd, s[S_V], s[S_GAMMA], int(p[P_NSUB])


@nb.njit(**_JIT, inline="always")
def control_end(s, p, noise, obs, v_before, g_before, nsub):
    """Last part of a control step after the physics: statistics, reward, events, observation.

    Returns (reward, status, measured speed, measured wheel speed, measured pressure).
    The tire-wear term (``P_WTIRE`` > 0, v1) charges the tire slip energy of the step.
    """
    s[S_STEPS] += 1.0
    v = s[S_V]
    r = p[P_RBAR] - s[S_Z]
    lam = true_slip(v, s[S_W], r)
    s[S_SLIP] = lam
    t_ctrl = nsub * p[P_DT]
    if lam > HIGH_SLIP:
        s[S_HIGH_SLIP_T] += t_ctrl
    if s[S_W] <= 0.0 and v > p[P_VSTOP]:
        s[S_WHEEL_STOP_T] += t_ctrl  # also below the lock speed, where no lock is declared
    if v > p[P_VLOCK]:
        e = lam - p[P_LAMREF]
        s[S_SLIP_SQ] += e * e
        s[S_SLIP_N] += 1.0
        if lam > s[S_PEAK_SLIP]:
            s[S_PEAK_SLIP] = lam

    reward = (v_before - v) / p[P_V0] - nsub * p[P_DT] / p[P_TREF]
    reward -= p[P_WWEAR] * (s[S_GAMMA] - g_before) / p[P_GREF]
    if p[P_WTIRE] != 0.0:
        reward -= p[P_WTIRE] * (s[S_TIRE_E] - s[S_TIRE_PREV]) / p[P_TIRE_EREF]
        s[S_TIRE_PREV] = s[S_TIRE_E]
    if s[S_OVERRUN] == 0.0 and s[S_X] > p[P_XRUNWAY]:
        s[S_OVERRUN] = 1.0
        reward -= p[P_COVERRUN]

    status = RUNNING
    if lam >= p[P_LAMLOCK] and v > p[P_VLOCK]:
        status = LOCKED
        reward -= p[P_CLOCK]
        if p[P_CLOCK_V] != 0.0:
            reward -= p[P_CLOCK_V] * v
    elif p[P_EOL_ENDS] != 0.0 and p[P_GAMMA0] + s[S_GAMMA] >= p[P_GAMMAF]:
        status = END_OF_LIFE
    elif v <= p[P_VSTOP]:
        status = STOPPED
    elif s[S_T] >= p[P_TMAX] - 1e-9:
        status = TIME_LIMIT
    v_m, w_m, p_m = observe(s, p, noise, obs)
    return reward, status, v_m, w_m, p_m


@nb.njit(**_JIT, inline="always")
def step_cost(cw, status, overran, high_slip_s):
    """The safety cost of a step (:meth:`brake_env.cost.CostSpec.step_cost`, the same operations):
    weights ``cw`` (lock, overrun, per second of high slip), the step's status, 1.0 if it passed
    the runway end (else 0.0), its seconds above high slip (dt_ctrl or 0.0)."""
    return (cw[0] if status == LOCKED else 0.0) + cw[1] * overran + cw[2] * high_slip_s


@nb.njit(**_JIT, inline="always")
def cost_of_step(s, p, cw, status, overrun_before, high_slip_before):
    """:func:`step_cost` of the step just taken, from the kernel's overrun flag and high-slip clock
    before (the arguments) and after it (``s``)."""
    high = p[P_NSUB] * p[P_DT] if s[S_HIGH_SLIP_T] > high_slip_before else 0.0
    return step_cost(cw, status, s[S_OVERRUN] - overrun_before, high)


@nb.njit(**_JIT)
def control_step(s, p, a, noise, obs):
    """One control period: hold action ``a`` (clipped to [-1, 1]) for ``substeps`` physics steps.

    Writes the next observation into ``obs`` and returns (reward, status, measured
    speed, measured wheel speed, measured pressure). Reward (documented in the env):
    dv/v0 - dt_ctrl/t_ref - w_wear d_gamma/gamma_ref - lock and overrun penalties.
    """
    p_cmd, v_before, g_before, nsub = control_begin(s, p, a)
    advance(s, p, p_cmd, nsub)
    return control_end(s, p, noise, obs, v_before, g_before, nsub)


@nb.njit(**_JIT)
def control_step_noise(s, p, a, noise, row, obs, cw):
    """:func:`control_step` with noise row ``noise[row]``, also returning the step's safety cost
    (:func:`cost_of_step`): the single env's step in one compiled call. Returns (reward, status,
    measured speed, measured wheel speed, measured pressure, cost)."""
    ov, hs = s[S_OVERRUN], s[S_HIGH_SLIP_T]
    r, status, vm, wm, pm = control_step(s, p, a, noise[row], obs)
    return r, status, vm, wm, pm, cost_of_step(s, p, cw, status, ov, hs)
