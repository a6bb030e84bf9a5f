"""The kernels' slot layouts come from one ordered list of names (``kernels.SlotLayout``); these
tests pin the layout the hand-numbered constants had, so the generated one is proven unchanged."""

from __future__ import annotations

import pytest

from baselines import pid
from brake_env import kernels as K

# the hand-numbered layout before the slots were generated (kernel ABI: baselines.fastpath,
# baselines.lockstep, brake_env.lanes and saved parameter/state vectors depend on it)
OLD_PARAMS = dict(
    P_MASS=0, P_V0=1, P_TH1=2, P_TH2=3, P_TH3=4, P_G=5, P_RBAR=6, P_J=7, P_KZ=8, P_CZ=9, P_LIFT=10, P_DRAG=11,
    P_THRUST0=12, P_VT=13, P_IMAX=14, P_IDEAD=15, P_ISAT=16, P_BETA=17, P_WN=18, P_ZETA=19, P_NDELAY=20,
    P_PMAX=21, P_KB=22, P_REFF=23, P_MUB=24, P_SHAPE_A=25, P_SHAPE_B=26, P_WEARMULT=27, P_DT=28, P_NSUB=29,
    P_VSTOP=30, P_VLOCK=31, P_LAMLOCK=32, P_GAMMAF=33, P_LAMREF=34, P_TMAX=35, P_SIG_V=36, P_SIG_W=37,
    P_SIG_P=38, P_XRUNWAY=39, P_TREF=40, P_WWEAR=41, P_GREF=42, P_CLOCK=43, P_COVERRUN=44, P_GAMMA0=45,
    P_VSCALE=46, P_WTIRE=47, P_TIRE_EREF=48, P_EOL_ENDS=49, P_SF_FLAG=50, P_SF_KEY=51, P_SF_BASE=52,
    P_AF_FLAG=79, P_AF_ON=80, P_AF_GAIN=81, P_AF_STUCK=82, P_AF_STUCKP=83, P_AF_WN=84, P_RW_N=85, P_RW_BASE=86,
    P_IRISE=98, P_CLOCK_V=99,  # (appended after the runway patches: every earlier slot keeps its index)
)  # fmt: skip
OLD_STATE = dict(
    S_X=0, S_V=1, S_W=2, S_Z=3, S_ZD=4, S_P=5, S_PD=6, S_T=7, S_GAMMA=8, S_ENERGY=9, S_SLIP_SQ=10, S_SLIP_N=11,
    S_PEAK_SLIP=12, S_STEPS=13, S_DIDX=14, S_CURRENT=15, S_OVERRUN=16, S_TB=17, S_MUB=18, S_SLIP=19, S_FZ=20,
    S_ARCHARD=21, S_TIRE_E=22, S_HIGH_SLIP_T=23, S_WHEEL_STOP_T=24, S_TIRE_PREV=25, S_HOLD=26, S_HOLD_SET=29,
    S_LAST_CMD=30, S_DBUF=31,
)  # fmt: skip
OLD_SENSOR_FAULT = dict(
    SF_ON=0, SF_GAIN=1, SF_BIAS=2, SF_DRIFT=3, SF_NOISE=4, SF_STUCK=5, SF_SPIKE_P=6, SF_SPIKE_A=7, SF_DROP_P=8
)
OLD_OBS = dict(OBS_SPEED=0, OBS_WHEEL=1, OBS_SLIP=2, OBS_PRESSURE=3, OBS_ACTION=4)
OLD_CONTROLLER = dict(C_I=0, C_D=1, C_LAM_PREV=2, C_U=3, C_INIT=4)

LAYOUTS = [
    (K.PARAM_LAYOUT, K, "P_", OLD_PARAMS, ("N_PARAMS", 100)),
    (K.STATE_LAYOUT, K, "S_", OLD_STATE, ("N_STATE", 159)),
    (K.SENSOR_FAULT_LAYOUT, K, "SF_", OLD_SENSOR_FAULT, ("SF_N", 9)),
    (K.OBS_LAYOUT, K, "OBS_", OLD_OBS, ("N_OBS", 5)),
    (pid.CONTROLLER_LAYOUT, pid, "C_", OLD_CONTROLLER, ("N_CSTATE", 5)),
]


@pytest.mark.parametrize("layout, module, prefix, old, total", LAYOUTS, ids=[x[2] for x in LAYOUTS])
def test_generated_layout_is_the_old_one(layout, module, prefix, old, total):
    assert layout.index() == old
    assert getattr(module, total[0]) == layout.size == total[1]
    # the module's constants are the layout's (plain ints, what numba compiles as constants)
    consts = {n: v for n, v in vars(module).items() if n.startswith(prefix) and type(v) is int and n != total[0]}
    assert consts == old


@pytest.mark.parametrize("layout", [x[0] for x in LAYOUTS], ids=[x[2] for x in LAYOUTS])
def test_slots_tile_the_vector_without_overlap(layout):
    covered = []
    for _, index, size, _ in layout.slots:
        covered.extend(range(index, index + size))
    assert covered == list(range(layout.size))


def test_blocks_have_their_sizes():
    sizes = {n: size for n, _, size, _ in K.PARAM_LAYOUT.slots + K.STATE_LAYOUT.slots}
    assert sizes["P_SF_BASE"] == 3 * K.SF_N and sizes["P_RW_BASE"] == 4 * K.RW_MAX
    assert sizes["S_HOLD"] == 3 and sizes["S_DBUF"] == K.N_DELAY_MAX
    assert sum(sizes.values()) == K.N_PARAMS + K.N_STATE


def test_a_slot_is_declared_once():
    lay = K.SlotLayout("test")
    assert (lay.slot("A"), lay.slot("B", size=4), lay.slot("C")) == (0, 1, 5)
    with pytest.raises(ValueError, match="declared twice"):
        lay.slot("A")
    with pytest.raises(ValueError, match="size >= 1"):
        lay.slot("D", size=0)
