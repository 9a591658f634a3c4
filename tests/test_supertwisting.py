"""The super-twisting law's discretizations and anti-windup: scalar properties, then the robot.

Scalar tests drive the controller's own kernel through one channel of S (M = I, h = 0, the other
seven channels at rest), on dx/dt = u + w with exact zero-order hold: S = x, and the law's
super-twisting input is -u.
"""

import numpy as np
import pytest

from tiltquad.control.supertwisting import ANTI_WINDUPS, DISCRETIZATIONS, PARAMS, STATE, bstsmc_law, implicit_step

T = 1e-3
K1, RHO1, RHO2 = 8.0, 14.5, 100.0


def _scalar(disc, aw, x0, w, n, U=np.inf, sub=40):
    """Run one channel for ``n`` samples; returns x (n,), the applied u (n,) and the integral z (n,)."""
    params = PARAMS.pack(k1=K1, rho1=RHO1, rho2=RHO2, discretization=DISCRETIZATIONS[disc], anti_windup=ANTI_WINDUPS[aw])
    state = np.zeros(STATE.size)
    eye, zeros = np.eye(8), np.zeros(8)
    achieved = np.zeros(8)
    x = x0
    xs, us, zs = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        dxi = np.zeros(8)
        dxi[0] = -x  # S_0 = K1 (0 - 0) + (0 - dxi_0) = x
        f, s = np.empty(8), np.empty(8)
        assert bstsmc_law(k * T, T, zeros, dxi, zeros, zeros, zeros, eye, zeros, achieved, zeros, params, state, f, s) == 0
        assert s[0] == x
        p = K1 * x  # K1 e2 + ddx1d of channel 0
        u = float(np.clip(-(f[0] - p), -U, U))  # the plant input, limited
        achieved = f.copy()
        achieved[0] = p - u
        ts = k * T + (np.arange(sub) + 0.5) * T / sub
        x = x + T * u + np.mean(w(ts)) * T
        xs[k], us[k], zs[k] = x, u, state[0]
    return xs, us, zs


def _zero(t):
    return 0.0 * t


def test_the_implicit_step_solves_its_equation():
    for s in (-3.0, -1e-3, -5e-5, 0.0, 2e-5, 1e-4, 0.7):
        s_next, w = implicit_step(s, T, RHO1, RHO2)
        assert abs(s_next + T * RHO1 * np.sqrt(abs(s_next)) * np.sign(s_next) + T * T * RHO2 * w - s) < 1e-15
        assert -1 <= w <= 1 and (s_next == 0 or w == np.sign(s_next))


@pytest.mark.parametrize("aw", ["none", "conditioned", "clamp"])
def test_without_disturbance_the_implicit_law_reaches_zero_exactly_and_stays(aw):
    xs, us, _ = _scalar("implicit", aw, 0.5, _zero, 3000)
    first = int(np.argmax(xs == 0.0))
    assert xs[first] == 0.0 and first < 500  # finitely many samples
    assert np.all(xs[first:] == 0.0) and np.all(us[first + 1:] == 0.0)


def test_the_explicit_law_keeps_a_limit_cycle_instead():
    xs, us, _ = _scalar("explicit", "none", 0.5, _zero, 3000)
    tail_x, tail_u = xs[-1000:], us[-1000:]
    assert not np.any(tail_x == 0.0)
    amplitude, jitter = np.abs(tail_x).max(), np.std(np.diff(tail_u))
    assert 1e-6 < amplitude < 1e-3 and jitter > 0.01  # measured: about 5e-5 and 0.1


@pytest.mark.parametrize("L", [1.0, 5.0, 20.0])
def test_under_a_disturbance_of_bounded_slope_the_implicit_law_stays_within_L_T2(L):
    def w(t):
        return 2.0 + np.sin(L * t)  # |dw/dt| <= L, and an offset the integral must carry

    xs, _, zs = _scalar("implicit", "none", 0.0, w, 6000)
    steady = np.abs(xs[2000:]).max()
    assert steady <= L * T**2 * (1 + 1e-6), (steady, L * T**2)
    assert abs(RHO2 * zs[-1] - w(6000 * T)) < 0.05  # the integral holds the disturbance estimate
    explicit, _, _ = _scalar("explicit", "none", 0.0, w, 6000)
    assert np.abs(explicit[2000:]).max() > 5 * steady  # the explicit law's limit cycle is far above it


@pytest.mark.parametrize("disc", ["explicit", "implicit"])
def test_under_a_limit_the_conditioned_law_recovers_and_the_plain_one_winds_up(disc):
    def w(t):
        return 1.0 + 0.0 * t

    n, U = 4000, 2.0  # 4 s; |u| <= 2 against a disturbance of 1: 1 to spare
    plain, _, z_plain = _scalar(disc, "none", 3.0, w, n, U=U)
    cond, u_cond, z_cond = _scalar(disc, "conditioned", 3.0, w, n, U=U)
    clamp, _, _ = _scalar(disc, "clamp", 3.0, w, n, U=U)
    # saturated while x comes down from 3 at 1 m/s: the plain integral grows T per sample all along
    saturated = int(np.argmax(np.abs(plain) < 1.0))
    assert np.all(np.diff(z_plain[:saturated]) > 0) and z_plain[saturated] > 0.9 * saturated * T
    assert abs(plain[-1]) > 0.1  # still unwinding at the end: it overshot and has not come back
    assert abs(cond[-1]) < 1e-3 and abs(clamp[-1]) < 1e-3  # both anti-windups recover
    # the conditioned integral is kept where the demand equals what was applied: bounded by the limit
    # and the proportional term, however long the saturation lasts, and it ends at the disturbance
    assert RHO2 * np.abs(z_cond).max() <= U + RHO1 * np.sqrt(3.0) + RHO2 * T
    assert abs(u_cond[-500:].mean() + 1.0) < 0.01  # it cancels the disturbance (the explicit law cycles about it)
    if disc == "implicit":
        assert abs(RHO2 * z_cond[-1] - 1.0) < 1e-6  # and its integral holds the estimate


# --- the robot ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tracking():
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import tabulate_reference

    sc = scenarios.load("paper-tracking")
    return sc, tabulate_reference(sc)


@pytest.mark.parametrize("wind", [False, True])
def test_on_the_paper_tracking_the_implicit_law_removes_the_limit_cycle_and_keeps_table_iii(tracking, wind):
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.config import BSTSMCConfig, NoWindConfig
    from tiltquad.analysis.metrics import rms, sample_jitter

    sc, table = tracking
    if not wind:
        sc = sc.model_copy(update={"wind": NoWindConfig()})
    runs = {d: run_scenario(sc.model_copy(update={"controller": BSTSMCConfig(discretization=d)}), reference=table)
            for d in ("explicit", "implicit")}
    assert all(r.ok and r.meta["backend"] == "compiled" for r in runs.values())
    k = int(round(15.0 / sc.sample_time))
    jitter = {d: sample_jitter(r.w, k).max() for d, r in runs.items()}
    if not wind:
        assert jitter["implicit"] <= 0.1 * jitter["explicit"], jitter
    for a, b in sc.rms_windows:
        ratio = rms(runs["implicit"].t, runs["implicit"].e1, a, b) / rms(runs["explicit"].t, runs["explicit"].e1, a, b)
        assert ratio.max() <= 2.0, (wind, a, b, ratio)


@pytest.fixture(scope="module")
def realistic_conditioned():
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
    from tiltquad.config import BSTSMCConfig, NoWindConfig

    out = {}
    for name in ("realistic-stabilization", "realistic-tracking"):
        # the shipped files fly the ADRC (tests/test_adrc.py); here the conditioned BSTSMC, which flew them before
        sc = scenarios.load(name).model_copy(update={"controller": BSTSMCConfig(anti_windup="conditioned")})
        table = tabulate_reference(sc)
        for wind in (True, False):
            run = sc if wind else sc.model_copy(update={"wind": NoWindConfig()})
            out[(name, wind)] = (run, run_scenario(run, reference=table))
    return out


def test_the_conditioned_bstsmc_flies_the_realistic_scenarios_and_settles_after_the_pick_up(realistic_conditioned):
    from tiltquad.analysis.metrics import settling_after

    for (name, wind), (sc, res) in realistic_conditioned.items():
        assert res.ok and res.meta["backend"] == "compiled", (name, wind, res.message)
        after = settling_after(res.t, res.e1[:, :3], sc.payload.t_attach, 0.02)
        assert after < 5.0, (name, wind, after)  # inf: never settled
        assert np.abs(res.e1[-1, :3]).max() < 5e-3


def test_the_variants_agree_on_both_paths():
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
    from tiltquad.config import BSTSMCConfig

    base = scenarios.load("realistic-stabilization").model_copy(update={"duration": 0.6})
    table = tabulate_reference(base)
    for disc, aw in (("explicit", "conditioned"), ("implicit", "clamp")):
        sc = base.model_copy(update={"controller": BSTSMCConfig(discretization=disc, anti_windup=aw)})
        fast, slow = run_scenario(sc, reference=table), run_scenario(sc, reference=table, backend="python")
        assert fast.meta["backend"] == "compiled" and slow.meta["backend"] == "python"
        assert fast.status == slow.status and fast.samples == slow.samples
        # the parity the BSTSMC has everywhere: its gain near S = 0 amplifies the paths' rounding
        np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=1e-7)


def test_the_full_map_conditioning_puts_the_x_shortfall_into_the_pitch_integral_on_the_1_m_step():
    # docs/supertwisting.md: on the realistic 1 m step the conditioned law's pitch runs to the singularity
    # because the conditioning maps the x channel's shortfall through M^-1 into the pitch channel's
    # integral; conditioning each channel on its own force shortfall does not. A user-compiled copy of
    # the law does both (mode 1: the shipped map, which it reproduces; mode 2: per channel).
    from pathlib import Path

    from tiltquad.studies import study
    from tiltquad.scenarios.assemble import make_controller, run_scenario
    from tiltquad.model.dynamics import Dynamics

    law = str(Path(__file__).parent / "data" / "bstsmc_conditioning.py") + ":bstsmc_conditioning"
    base = study._decoupling_scenario("realistic", "translate", "bstsmc-conditioned")
    shipped = run_scenario(base)
    assert shipped.status == "singularity"
    z_theta, runs = {}, {}
    for mode in (1.0, 2.0):
        changes = {"kind": "compiled", "law": law, "params": [8.0] * 8 + [14.5, 100.0, mode], "state": [0.0] * 105}
        short = base.with_changes(duration=0.01, controller=changes)
        ctrl = make_controller(short.controller, Dynamics(short.robot))
        run_scenario(short, controller=ctrl)
        z_theta[mode] = 100.0 * ctrl.state[4]  # rho2 z_theta after 10 ms (rad/s^2)
        runs[mode] = run_scenario(base.with_changes(controller=changes))
    assert runs[1.0].status == "singularity" and runs[1.0].samples == shipped.samples  # the copy is the law
    assert z_theta[1.0] > 30.0 and z_theta[2.0] < 0.0, z_theta
    assert runs[2.0].ok and np.degrees(np.abs(runs[2.0].xi[:, 4]).max()) < 40.0
