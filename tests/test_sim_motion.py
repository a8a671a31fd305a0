import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from husp.rotations import body_rates, dcm_nb, euler_rates
from husp.sim.earth import SALAMANCA
from husp.sim.motion import KeyframeMotion, servo_test, truth


def test_dcm_is_zyx_and_third_column_is_tilt_state():
    rng = np.random.default_rng(0)
    e = rng.uniform([-3, -1.4, -3], [3, 1.4, 3], (50, 3))
    m = dcm_nb(e)
    ref = Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix().transpose(0, 2, 1)
    np.testing.assert_allclose(m, ref, atol=1e-12)
    f, t = e[:, 0], e[:, 1]
    x = np.stack([-np.sin(t), np.sin(f) * np.cos(t), np.cos(f) * np.cos(t)], 1)  # eq. 7
    np.testing.assert_allclose(m[:, :, 2], x, atol=1e-12)


def test_body_rates_invert_eq6():
    rng = np.random.default_rng(1)
    e = rng.uniform([-3, -1.3, -3], [3, 1.3, 3], (100, 3))
    w = rng.normal(size=(100, 3))
    np.testing.assert_allclose(body_rates(e, euler_rates(e, w)), w, atol=1e-9)


def test_body_rates_match_dcm_derivative():
    # dE/dt = −[ω×]·E for the frame b rotating with body rate ω.
    p = servo_test(2)
    t = np.array([11.0, 11.5, 24.0])  # during the moves
    h = 1e-5
    tr = truth(p, t)
    e0, e1 = dcm_nb(p.sample(t - h).euler), dcm_nb(p.sample(t + h).euler)
    de = (e1 - e0) / (2 * h)
    skew = -de @ dcm_nb(p.sample(t).euler).transpose(0, 2, 1)
    w = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], 1)
    np.testing.assert_allclose(w, tr.gyr, atol=1e-6)


def test_integrating_eq6_reproduces_the_profile():
    p = servo_test(3)

    def rhs(t, y):
        w = truth(p, np.array([t])).gyr[0]
        return euler_rates(y, w)

    sol = solve_ivp(rhs, (9.0, 30.0), p.sample(np.array([9.0])).euler[0], max_step=0.005)
    np.testing.assert_allclose(sol.y[:, -1], p.sample(np.array([30.0])).euler[0], atol=2e-4)


def test_servo_profiles_match_the_paper():
    for n, axis, wps, rate in [
        (1, 2, [75, 34, 75, -8, 75], 0.3),
        (2, 0, [0, -40, 0, -80, 0], 0.3),
        (3, 1, [0, 40, 0, 80, 0], 0.6),
    ]:
        p = servo_test(n)
        holds = p.holds()
        assert len(holds) == 5
        np.testing.assert_allclose([np.degrees(h.euler[axis]) for h in holds], wps, atol=1e-9)
        assert all(abs(h.t_end - h.t_start - 10.0) < 1e-9 for h in holds)
        t = np.arange(0, p.duration, 0.001)
        s = p.sample(t)
        assert np.max(np.abs(s.euler_rate[:, axis])) <= rate + 1e-12
        assert np.isclose(np.max(np.abs(s.euler_rate[:, axis])), rate)
        # Angle derivative = stated rate.
        d = np.gradient(s.euler[:, axis], t)
        assert np.max(np.abs(d - s.euler_rate[:, axis])[5:-5]) < 0.01
        others = [i for i in range(3) if i != axis]
        assert np.all(s.euler[:, others] == 0)  # the probe otherwise level


def test_specific_force_and_field_at_rest():
    p = servo_test(1)
    tr = truth(p, np.array([5.0]))
    np.testing.assert_allclose(tr.acc[0], [0, 0, -SALAMANCA.gravity], atol=1e-12)
    assert np.isclose(np.linalg.norm(tr.mag[0]), SALAMANCA.total_intensity_ut)
    assert np.allclose(tr.gyr[0], 0)


def test_keyframe_position_second_derivative_is_the_acceleration():
    m = KeyframeMotion([0, 1, 2, 3], [[0, 0, 0], [10, 0, 0], [0, 5, 30], [0, 0, 30]],
                       [[0, 0], [20, 5], [30, -5], [30, 0]])  # fmt: skip
    t = np.linspace(0.2, 2.8, 50)
    h = 1e-4
    s, sp, sm = m.sample(t), m.sample(t + h), m.sample(t - h)
    np.testing.assert_allclose((sp.pos - 2 * s.pos + sm.pos) / h**2, s.acc, atol=1e-4)
    np.testing.assert_allclose((sp.euler - sm.euler) / (2 * h), s.euler_rate, atol=1e-6)
    # Specific force includes the dynamic acceleration, rotated into b.
    tr = truth(m, t)
    f_n = s.acc - SALAMANCA.gravity_ned
    np.testing.assert_allclose(np.einsum("nij,nj->ni", dcm_nb(s.euler), f_n), tr.acc)


def test_accel_mag_angles_invert_the_ideal_sensors():
    from husp.sim.angles import accel_mag_angles

    rng = np.random.default_rng(3)
    e = rng.uniform([-3, -1.4, -3], [3, 1.4, 3], (200, 3))
    m = dcm_nb(e)
    acc = -SALAMANCA.gravity * m[:, :, 2]
    mag = m @ SALAMANCA.field_ned
    np.testing.assert_allclose(accel_mag_angles(acc, mag), e, atol=1e-9)
