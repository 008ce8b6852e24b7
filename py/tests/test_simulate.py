"""The generic closed loop from Python: a user's own plant, the qLPV model as the plant, schedules,
signals, python-control, and the wing simulated with the parameters its model was built from."""
import numpy as np
import pytest

import tpkit

WING_OMEGA = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]


def scalar_qlpv(p):
    """xdot = (-1 + p/2) x + u, scheduled on p = x in [-1, 1]."""
    return [[-1.0 + 0.5 * p[0], 1.0]]


@pytest.fixture(scope="module")
def scalar():
    tp = tpkit.transform(scalar_qlpv, [(-1, 1)], 41).hull("cno")
    design = tpkit.output_feedback(*tpkit.vertex_systems(tp, 1, 1, C=[[1.0]]), 1.0, 3.0, objective="feasibility", model=tp)
    assert design.success
    return tp, design


def plant(t, x, u):
    return (-1.0 + 0.5 * x) * x + u


def test_a_users_plant_agrees_with_scipy_on_the_same_closed_loop(scalar):
    from scipy.integrate import solve_ivp

    tp, d = scalar
    r = tpkit.simulate(plant, tp, d, x0=[0.8], t_final=3.0, dt=1e-3, x0_estimate=[0.1], record_every=1)
    assert r.success and r.params.shape == (len(r.time), 1) and r.weights.shape == (len(r.time), tp.vertex_count)
    A, B = tp.vertices[:, :, :1], tp.vertices[:, :, 1:]
    F, K = d.controller_gains, d.observer_gains

    def loop(t, z):
        x, xh = z[:1], z[1:]
        w = tp.vertex_weights([float(np.clip(x[0], -1, 1))])
        u = -np.tensordot(w, F, axes=1) @ xh
        dxh = np.tensordot(w, A, axes=1) @ xh + np.tensordot(w, B, axes=1) @ u + np.tensordot(w, K, axes=1) @ (x - xh)
        return np.r_[plant(t, x, u), dxh]

    ref = solve_ivp(loop, (0, 3.0), [0.8, 0.1], t_eval=r.time, rtol=1e-10, atol=1e-12, max_step=1e-2)
    err = np.abs(np.c_[r.states, r.estimates] - ref.y.T).max()
    assert err < 1e-6 * np.abs(ref.y).max(), err


def test_the_qlpv_model_as_its_own_plant_and_a_custom_schedule(scalar):
    tp, d = scalar
    base = tpkit.simulate(plant, tp, d, x0=[0.8], t_final=1.0)
    own = tpkit.simulate("qlpv", tp, d, x0=[0.8], t_final=1.0)
    np.testing.assert_allclose(own.states, base.states, rtol=0, atol=1e-12)
    custom = tpkit.simulate(plant, tp, d, x0=[0.8], t_final=1.0, scheduling=lambda t, x, xh: x)
    np.testing.assert_allclose(custom.states, base.states, rtol=0, atol=1e-15)
    est = tpkit.simulate(plant, tp, d, x0=[0.8], t_final=1.0, scheduling="estimated")
    assert est.success and not np.allclose(est.states, base.states)
    with pytest.raises(tpkit.InvalidInputError, match="original qLPV model"):
        tpkit.simulate("qlpv", tpkit.TPModel.from_arrays(tp.core, [tp.weights(0)], [tp.grid_points(0)]), d, x0=[0.8])


def test_saturation_disturbance_noise_and_exceptions_from_python(scalar):
    tp, d = scalar
    r = tpkit.simulate(plant, tp, d, x0=[0.9], t_final=1.0, saturation=[(-0.05, 0.05)], record_every=1)
    assert np.abs(r.inputs).max() <= 0.05 + 1e-15
    pushed = tpkit.simulate(plant, tp, d, x0=[0.0], t_final=1.0, disturbance=[0.2])
    assert abs(pushed.states[-1, 0]) > 1e-3
    noisy = tpkit.simulate(plant, tp, d, x0=[0.0], t_final=0.1, noise=lambda t: [0.01])
    assert noisy.outputs[0, 0] == pytest.approx(0.01)

    def broken(t, x, u):
        if t > 0.05:
            raise RuntimeError("plant offline")
        return plant(t, x, u)

    with pytest.raises(RuntimeError, match="plant offline") as e:
        tpkit.simulate(broken, tp, d, x0=[0.5], t_final=0.2)
    assert any("closed loop at t =" in n for n in getattr(e.value, "__notes__", []))
    with pytest.raises(tpkit.ShapeError):
        tpkit.simulate(plant, tp, d, x0=[0.5, 0.1])
    with pytest.raises(tpkit.ShapeError):
        tpkit.simulate(plant, tp, d, x0=[0.5], disturbance=[0.1, 0.2])


def test_to_control_gives_a_time_response(scalar):
    control = pytest.importorskip("control")
    tp, d = scalar
    r = tpkit.simulate(plant, tp, d, x0=[0.8], t_final=0.5)
    data = r.to_control()
    assert isinstance(data, control.TimeResponseData)
    np.testing.assert_array_equal(np.ravel(data.states), r.states[:, 0])


def test_simulate_wing_uses_the_parameters_the_model_was_built_from():
    tp_b = tpkit.transform(tpkit.models.aeroelastic_wing(set="b"), WING_OMEGA, 10).hull("cno")
    assert tpkit.wing_plant(20.0, model=tp_b).params["m_w"] == pytest.approx(2.049)
    d = tpkit.output_feedback(*tpkit.vertex_systems(tp_b, 4, 1, C=np.eye(2, 4)), 1.0, 3.0, model=tp_b)
    own = tpkit.simulate_wing(tp_b, d, t_final=0.5)
    as_b = tpkit.simulate_wing(tp_b, d, t_final=0.5, set="b")
    as_a = tpkit.simulate_wing(tp_b, d, t_final=0.5, set="a")
    np.testing.assert_array_equal(own.states, as_b.states)
    assert np.abs(own.states - as_a.states).max() > 1e-8  # set A is another plant
    # A model that does not say which wing it is: the parameters must be given.
    bare = tpkit.TPModel.from_arrays(tp_b.core, [tp_b.weights(n) for n in range(4)], [tp_b.grid_points(n) for n in range(4)])
    with pytest.raises(tpkit.InvalidInputError, match="cannot be known"):
        tpkit.simulate_wing(bare, d.bind(bare), t_final=0.1)
    assert tpkit.simulate_wing(bare, d, t_final=0.1, set="b").success


def test_a_two_parameter_model_is_a_clear_error_not_a_panic():
    def wing2(p):
        return np.asarray(tpkit.models.aeroelastic_wing()([p[0], p[1], 0.0, 0.0]))

    tp = tpkit.transform(wing2, [(14, 25), (-0.1, 0.1)], 8, shape=(4, 5)).hull("cno")
    d = tpkit.output_feedback(*tpkit.vertex_systems(tp, 4, 1, C=np.eye(2, 4)), 0.5, 1.5, model=tp)
    with pytest.raises(tpkit.ShapeError, match="tpkit.simulate"):
        tpkit.simulate_wing(tp, d, t_final=0.1)
    # The generic loop runs it, with the wing's plant and p = (U, alpha).
    r = tpkit.simulate(tpkit.wing_plant(20.0, set="a"), tp, d, x0=[0.01, 0.1, 0, 0], t_final=0.2,
                       schedule_states=[1], fixed_params={0: 20.0})
    assert r.params.shape[1] == 2 and np.all(r.params[:, 0] == 20.0)


def test_a_batch_is_the_single_runs_in_order(scalar):
    tp, d = scalar
    x0s = np.array([[0.9], [-0.4], [0.1], [-0.95]])
    b = tpkit.simulate_batch("qlpv", tp, d, x0s, t_final=1.0, dt=1e-3, keep_trajectories=True)
    assert b.success.all() and b.final_states.shape == (4, 1) and len(b.responses) == 4
    for k, x0 in enumerate(x0s):
        one = tpkit.simulate("qlpv", tp, d, x0=x0, t_final=1.0, dt=1e-3)
        np.testing.assert_array_equal(b.responses[k].states, one.states)
        assert b.final_states[k, 0] == one.states[-1, 0]
        assert b.peak_inputs[k, 0] == np.abs(one.inputs).max()
    with pytest.raises(TypeError, match="unexpected"):
        tpkit.simulate_batch("qlpv", tp, d, x0s, t_finale=1.0)


def test_a_vectorised_plant_is_called_once_per_stage_for_the_whole_batch(scalar):
    tp, d = scalar
    x0s = np.array([[0.9], [-0.4], [0.1], [5e3], [-0.95]])
    shapes = []

    def vplant(t, X, U):
        shapes.append((X.shape, U.shape))
        return (-1.0 + 0.5 * X) * X + U

    opts = dict(t_final=0.5, dt=1e-3, keep_trajectories=True)
    v = tpkit.simulate_batch(vplant, tp, d, x0s, vectorized=True, **opts)
    each = tpkit.simulate_batch(plant, tp, d, x0s, **opts)
    assert [s.value for s in v.status] == ["Completed", "Completed", "Completed", "Diverged", "Completed"]
    assert v.status == each.status
    for a, b in zip(v.responses, each.responses):
        np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-15)
    # 500 steps x 4 stages, one call each, with the 4 runs still going (x0 = 5e3 is beyond the
    # divergence bound at t = 0, before any call).
    assert len(shapes) == 2000 and set(shapes) == {((1, 4), (1, 4))}
    one = tpkit.simulate(vplant, tp, d, x0=[0.9], t_final=0.5, dt=1e-3, vectorized=True)
    np.testing.assert_array_equal(one.states, v.responses[0].states)
    with pytest.raises(tpkit.ShapeError, match="shape"):
        tpkit.simulate_batch(lambda t, X, U: X[:, :1], tp, d, x0s[:3], vectorized=True, t_final=0.01, dt=1e-3)
    with pytest.raises(tpkit.InvalidInputError, match="vectorized"):
        tpkit.simulate_batch("qlpv", tp, d, x0s, vectorized=True, t_final=0.01)


def test_to_iosystem_interconnected_with_the_plant_agrees_with_simulate(scalar):
    control = pytest.importorskip("control")
    tp, d = scalar
    ctrl = d.to_iosystem()
    plant_sys = control.nlsys(lambda t, x, u, params: plant(t, x, u), lambda t, x, u, params: x, states=1,
                              inputs=["u[0]"], outputs=["y[0]"], name="plant")
    loop = control.interconnect([plant_sys, ctrl], inplist=[], outlist=["y[0]", "u[0]"])
    T = np.linspace(0, 2.0, 201)
    x0 = [0.8, 0.1]  # plant, then controller (estimate) states
    resp = control.input_output_response(loop, T, 0, x0, solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12, max_step=1e-2))
    ours = tpkit.simulate(plant, tp, d, x0=[0.8], x0_estimate=[0.1], t_final=2.0, dt=1e-3, scheduling="estimated", record_every=10)
    np.testing.assert_allclose(ours.time, T, atol=1e-12)
    scale = np.abs(ours.states).max()
    assert np.abs(resp.states[0] - ours.states[:, 0]).max() < 1e-6 * scale
    assert np.abs(resp.states[1] - ours.estimates[:, 0]).max() < 1e-6 * scale


def test_each_method_has_its_order_against_the_exact_lti_loop():
    """On an LTI plant the loop is z' = M z: expm gives the exact answer, and halving dt must
    cut each method's error by 2^order."""
    from scipy.linalg import expm

    tp = tpkit.transform(lambda p: [[0.0 * p[0], 1.0, 0.0], [-2.0, -0.5, 1.0]], [(-1, 1)], 5).hull("cno")
    assert tp.ranks == [1]
    A, B, C = tpkit.vertex_systems(tp, 2, 1, C=[[1.0, 0.0]])
    d = tpkit.output_feedback(A, B, C, 0.5, 1.5, model=tp)
    F, K = d.controller.gains[0], d.observer.gains[0]
    M = np.block([[A[0], -B[0] @ F], [K @ C[0], A[0] - B[0] @ F - K @ C[0]]])  # (x, x_hat)
    z0 = np.array([0.5, -0.2, 0.0, 0.0])
    exact = expm(M * 2.0) @ z0

    def lti(t, x, u):
        return A[0] @ x + B[0] @ u

    orders = {"euler": 1, "midpoint": 2, "heun": 2, "rk4": 4}
    for method, p in orders.items():
        err = []
        for dt in (0.02, 0.01):
            r = tpkit.simulate(lti, tp, d, x0=z0[:2], t_final=2.0, dt=dt, method=method, record_every=1)
            err.append(np.abs(np.concatenate([r.states[-1], r.estimates[-1]]) - exact).max())
        assert 2 ** p * 0.8 < err[0] / err[1] < 2 ** p * 1.25, (method, err)
    with pytest.raises(tpkit.InvalidInputError, match="rk4"):
        tpkit.simulate(lti, tp, d, x0=z0[:2], t_final=0.1, method="rk45")


def test_a_plants_own_output_is_what_the_observer_measures(scalar):
    tp, d = scalar
    base = tpkit.simulate(plant, tp, d, x0=[0.5], t_final=1.0, dt=1e-3)
    same = tpkit.simulate(plant, tp, d, x0=[0.5], t_final=1.0, dt=1e-3, output=lambda t, x: x)
    np.testing.assert_array_equal(base.states, same.states)
    # A sensor with an offset is the same loop as y = C x with a constant noise of that offset.
    biased = tpkit.simulate(plant, tp, d, x0=[0.5], t_final=1.0, dt=1e-3, output=lambda t, x: x + 0.05)
    noisy = tpkit.simulate(plant, tp, d, x0=[0.5], t_final=1.0, dt=1e-3, noise=[0.05])
    np.testing.assert_allclose(biased.states, noisy.states, rtol=0, atol=1e-15)
    np.testing.assert_allclose(biased.outputs, noisy.outputs, rtol=0, atol=1e-15)
    assert np.abs(biased.states - base.states).max() > 1e-3
    # Vectorised: h(t, X) with one column per run.
    x0s = [[0.5], [-0.3]]
    vb = tpkit.simulate_batch(lambda t, X, U: (-1.0 + 0.5 * X) * X + U, tp, d, x0s, vectorized=True, t_final=1.0, dt=1e-3,
                              output=lambda t, X: X + 0.05, keep_trajectories=True)
    np.testing.assert_allclose(vb.responses[0].states, biased.states, rtol=0, atol=1e-15)
    with pytest.raises(tpkit.InvalidInputError, match="output"):
        tpkit.simulate("qlpv", tp, d, x0=[0.5], t_final=0.01, output=lambda t, x: x)


def test_the_wing_runs_the_same_in_the_fixed_size_loop_as_in_the_generic_one(wing_cno, wing_design):
    """The built-in wing runs in the loop of compile-time sizes unless the run needs the generic
    loop (here: a noise signal, identically zero): every record agrees to 1e-12."""
    design = wing_design[3]
    opts = dict(x0=[0.01, 0.1, 0.0, 0.0], t_final=0.5, dt=1e-3, record_every=3, schedule_states=(1, 2, 3),
                fixed_params={0: 20.0}, C=np.eye(2, 4))
    for extra in [{}, {"scheduling": "estimated", "x0_estimate": [0.0, 0.05, 0.0, 0.0]}, {"saturation": [(-0.02, 0.02)]},
                  {"weight_update": "step"}]:
        fast = tpkit.simulate(tpkit.wing_plant(20.0, model=wing_cno), wing_cno, design, **opts, **extra)
        generic = tpkit.simulate(tpkit.wing_plant(20.0, model=wing_cno), wing_cno, design, **opts, **extra,
                                 noise=lambda t: np.zeros(2))
        assert fast.status is generic.status is tpkit.SimStatus.COMPLETED
        np.testing.assert_array_equal(fast.time, generic.time)
        for what in ["states", "estimates", "inputs", "outputs", "params", "weights"]:
            np.testing.assert_allclose(getattr(fast, what), getattr(generic, what), rtol=1e-12, atol=1e-12, err_msg=what)
        # The two loops sum in another order: equal to rounding (over 5 s at dt = 1e-4 the states
        # differ by about 5e-16; on this short run they may agree to the bit).
    wing = tpkit.simulate_wing(wing_cno, design, t_final=0.5, dt=1e-3, record_every=3)
    np.testing.assert_allclose(wing.states, tpkit.simulate(tpkit.wing_plant(20.0, model=wing_cno), wing_cno, design, **opts,
                                                           noise=lambda t: np.zeros(2)).states, rtol=1e-12, atol=1e-12)


def test_holding_the_weights_over_a_step_is_an_option_of_first_order_in_dt(wing_cno, wing_design):
    """weight_update="step" holds p and the weights of each step's first stage through its other
    stages: the gap to the every-stage run halves with dt (first order), in the fixed-size loop
    (the built-in wing) and in the generic one (the model's own qLPV form)."""
    design = wing_design[3]
    opts = dict(x0=[0.01, 0.1, 0.0, 0.0], t_final=0.5, schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4))

    def gap(plant, dt):
        every = round(2e-3 / dt)
        held = tpkit.simulate(plant, wing_cno, design, dt=dt, record_every=every, weight_update="step", **opts)
        stage = tpkit.simulate(plant, wing_cno, design, dt=dt, record_every=every, **opts)
        assert held.success and stage.success
        peak = np.abs(stage.states).max(axis=0)
        return float((np.abs(held.states - stage.states).max(axis=0) / peak).max())

    for plant in [tpkit.wing_plant(20.0, model=wing_cno), "qlpv"]:
        g = [gap(plant, dt) for dt in (4e-4, 2e-4, 1e-4)]
        ratios = [g[0] / g[1], g[1] / g[2]]
        assert all(1.7 < r < 2.3 for r in ratios), (plant, g, ratios)
    with pytest.raises(tpkit.InvalidInputError, match="weight_update"):
        tpkit.simulate("qlpv", wing_cno, design, dt=1e-3, weight_update="sometimes", **opts)
    # simulate_wing passes it on.
    held = tpkit.simulate(tpkit.wing_plant(20.0, model=wing_cno), wing_cno, design, dt=1e-3, weight_update="step", **opts)
    wing = tpkit.simulate_wing(wing_cno, design, t_final=0.5, dt=1e-3, weight_update="step")
    np.testing.assert_allclose(wing.states, held.states, rtol=1e-12, atol=1e-12)


def test_a_batch_of_the_wing_runs_the_same_in_the_fixed_size_loop_as_in_the_generic_one(wing_cno, wing_design):
    """A built-in wing's batch runs in the loop of compile-time sizes unless it needs the generic
    loop (here forced by a noise signal that is identically zero): the same statuses, summaries and
    trajectories to 1e-12, with a run that leaves Omega and, under a small bound, runs that diverge."""
    design = wing_design[3]
    x0s = [[0.002 * k, 0.1 - 0.03 * k, 0.0, 0.0] for k in range(4)] + [[0.0, 0.09, 0.0, 2.4]]
    opts = dict(t_final=0.4, dt=1e-3, record_every=3, schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4),
                keep_trajectories=True)
    plant = tpkit.wing_plant(20.0, model=wing_cno)
    for extra in [{}, {"divergence_bound": 0.5}, {"weight_update": "step"}]:
        fast = tpkit.simulate_batch(plant, wing_cno, design, x0s, **opts, **extra)
        generic = tpkit.simulate_batch(plant, wing_cno, design, x0s, **opts, **extra, noise=lambda t: np.zeros(2))
        assert fast.status == generic.status, extra
        for what in ["final_states", "peak_states", "peak_inputs", "time_outside_domain"]:
            np.testing.assert_allclose(getattr(fast, what), getattr(generic, what), rtol=1e-12, atol=1e-12, err_msg=what)
        for a, b in zip(fast.responses, generic.responses):
            np.testing.assert_allclose(a.states, b.states, rtol=1e-12, atol=1e-12)
        if "divergence_bound" in extra:
            assert tpkit.SimStatus.DIVERGED in fast.status
        else:
            assert fast.success.all() and fast.time_outside_domain[-1] > 0
