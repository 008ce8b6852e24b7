//! The generic observer loop (runtime sizes) against the fixed-size one on the wing, and its
//! inputs checked with clear errors.

mod common;

use faer::Mat;
use tpkit::sim::{LoopSettings, LoopSpec, ParamSource, Schedule, SimError, SimSettings, SimStatus, WeightUpdate, WingPlant, simulate_loop};

fn wing_c() -> Mat<f64> {
    let c = tpkit::sim::AeroelasticWing::c_matrix();
    Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j])
}

/// The wing's loop under true-state scheduling, without saturation or signals.
fn wing_spec<'a>(model: &'a tpkit::core::TpModel, gains: &'a tpkit::core::Gains, plant: &WingPlant) -> LoopSpec<'a> {
    plant.loop_spec(model, gains)
}

#[test]
fn the_generic_loop_reproduces_the_fixed_size_loop_on_the_wing() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().expect("a solved design");
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    for (sched, estimated) in [(Schedule::TrueState(plant.schedule()), false), (Schedule::Estimated(plant.schedule()), true)] {
        let spec =
            LoopSpec { model: &art.model, c: wing_c(), gains: &gains, schedule: sched, saturation: None, disturbance: None, noise: None };
        let x0 = [0.01, 0.1, 0.0, 0.0];
        let g = simulate_loop(&plant, &spec, &x0, &LoopSettings { t_final: 2.0, ..Default::default() }).unwrap();
        let scheduling = if estimated { tpkit::sim::Scheduling::Estimated } else { tpkit::sim::Scheduling::TrueState };
        let f = common::simulate_wing_loop(&art, &SimSettings { t_final: 2.0, scheduling, ..Default::default() }).unwrap();
        assert_eq!(g.status, SimStatus::Completed);
        assert_eq!(g.time.len(), f.time.len());
        for (a, b) in g.states.iter().zip(&f.states).chain(g.estimates.iter().zip(&f.estimates)) {
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} vs {y}");
            }
        }
        for (a, b) in g.inputs.iter().zip(&f.inputs) {
            assert!((a[0] - b[0]).abs() <= 1e-12 * (1.0 + b[0].abs()));
        }
        // The recorded weights are the model's own at the recorded parameters (the loop blends
        // mode by mode and no longer keeps the full weight vector between stages).
        for (p, w) in g.params.iter().zip(&g.weights).step_by(97) {
            let expect = art.model.vertex_weights(&art.model.weights_at(p, tpkit::core::OutOfDomain::Clamp).unwrap());
            assert!(w.iter().zip(&expect).all(|(a, b)| (a - b).abs() <= 1e-14), "{w:?} vs {expect:?}");
        }
    }
}

#[test]
fn saturation_disturbance_and_noise_act_where_they_should() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = |sat: Option<Vec<(f64, f64)>>| LoopSpec {
        model: &art.model,
        c: wing_c(),
        gains: &gains,
        schedule: Schedule::TrueState(plant.schedule()),
        saturation: sat,
        disturbance: None,
        noise: None,
    };
    let s = LoopSettings { t_final: 1.0, record_every: 1, ..Default::default() };
    let free = simulate_loop(&plant, &spec(None), &[0.01, 0.1, 0.0, 0.0], &s).unwrap();
    let peak = free.inputs.iter().fold(0.0f64, |m, u| m.max(u[0].abs()));
    let limited = simulate_loop(&plant, &spec(Some(vec![(-0.2 * peak, 0.2 * peak)])), &[0.01, 0.1, 0.0, 0.0], &s).unwrap();
    assert!(limited.inputs.iter().all(|u| u[0].abs() <= 0.2 * peak + 1e-15));
    assert!(limited.inputs.iter().any(|u| (u[0].abs() - 0.2 * peak).abs() < 1e-15), "the bound is reached");
    // A constant disturbance from rest moves the plant; the observer sees only y.
    let mut d = spec(None);
    d.disturbance = Some(Box::new(|_t, out: &mut [f64]| {
        out[0] = 0.05;
        Ok(())
    }));
    let pushed = simulate_loop(&plant, &d, &[0.0; 4], &s).unwrap();
    assert!(pushed.states.last().unwrap().iter().any(|v| v.abs() > 1e-6));
    // Noise shows in the measured outputs, not in the states at t = 0.
    let mut v = spec(None);
    v.noise = Some(Box::new(|_t, out: &mut [f64]| {
        out[0] = 1e-3;
        out[1] = -1e-3;
        Ok(())
    }));
    let noisy = simulate_loop(&plant, &v, &[0.0; 4], &s).unwrap();
    assert_eq!(noisy.outputs[0], vec![1e-3, -1e-3]);
    assert_eq!(noisy.states[0], vec![0.0; 4]);
}

#[test]
fn sizes_that_disagree_are_errors_not_panics() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let run = |schedule: Schedule<'_>, c: Mat<f64>| {
        let spec = LoopSpec { model: &art.model, c, gains: &gains, schedule, saturation: None, disturbance: None, noise: None };
        simulate_loop(&plant, &spec, &[0.01, 0.1, 0.0, 0.0], &LoopSettings { t_final: 0.01, ..Default::default() })
    };
    // A 2-parameter schedule for the wing's 4-parameter model.
    match run(Schedule::TrueState(vec![ParamSource::State(1), ParamSource::State(2)]), wing_c()) {
        Err(SimError::Shape { what, .. }) => assert!(what.contains("scheduling parameters"), "{what}"),
        other => panic!("{other:?}"),
    }
    match run(
        Schedule::TrueState(vec![ParamSource::Constant(20.0), ParamSource::State(1), ParamSource::State(2), ParamSource::State(7)]),
        wing_c(),
    ) {
        Err(SimError::Shape { what, .. }) => assert!(what.contains("state index"), "{what}"),
        other => panic!("{other:?}"),
    }
    match run(Schedule::TrueState(plant.schedule()), Mat::zeros(3, 4)) {
        Err(SimError::Shape { what, .. }) => assert!(what.contains("output matrix"), "{what}"),
        other => panic!("{other:?}"),
    }
    // A failing user rule is an error with the time, not a divergence.
    let rule = Schedule::Custom { nparams: 4, rule: Box::new(|t, _x, _xh, _p| if t > 0.005 { Err("sensor lost".into()) } else { Ok(()) }) };
    match run(rule, wing_c()) {
        Err(SimError::Model { time, source }) => assert!(time > 0.004 && source.to_string().contains("sensor lost")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_record_holds_what_the_memory_limit_counts() {
    // The limit counts Response::point_bytes for each point the horizon may record (every
    // `record_every`-th step, the first, the last and one at a divergence); the loops reserve
    // exactly that, so the record's buffers hold it to the byte.
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = wing_spec(&art.model, &gains, &plant);
    let rhs = wing_rhs(&plant);
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let (np, nv) = (art.model.grid().dim(), art.model.vertex_count());
    for every in [1, 7] {
        let s = LoopSettings { t_final: 0.05, record_every: every, ..Default::default() };
        let possible = (500 / every + 2) as f64;
        let g = simulate_loop(&plant, &spec, &x0, &s).unwrap();
        let f = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &spec, &x0, &s).unwrap();
        for (what, r) in [("generic", &g), ("fixed-size", &f)] {
            assert_eq!(r.time.len(), 500 / every + 1 + usize::from(500 % every != 0), "{what}, every {every}");
            assert_eq!(r.heap_bytes() as f64, possible * tpkit::sim::Response::point_bytes(&[4, 4, 1, 2, np, nv]), "{what}, every {every}");
        }
        let (Some(fr), Some(kr)) = (&art.design.controller.gains, &art.design.observer.gains) else { panic!("no gains") };
        let cr: Vec<Vec<f64>> = tpkit::sim::AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
        let mut ctrl = tpkit::sim::ObserverController::<4, 1, 2>::new(&art.model, Some(&cr), fr, kr).unwrap();
        let ss = SimSettings { t_final: 0.05, record_every: every, ..Default::default() };
        let r = tpkit::sim::simulate(&plant, &mut ctrl, &x0, &ss).unwrap();
        assert_eq!(r.heap_bytes() as f64, possible * tpkit::sim::Response::point_bytes(&[4, 4, 1, 2]), "simulate, every {every}");
    }
}

#[test]
fn a_recording_beyond_memory_is_refused_before_it_starts() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = wing_spec(&art.model, &gains, &plant);
    let s = LoopSettings { t_final: 1e4, record_every: 1, ..Default::default() };
    match simulate_loop(&plant, &spec, &[0.01, 0.1, 0.0, 0.0], &s) {
        Err(SimError::TooLarge { unit: "bytes", hint, .. }) => assert!(hint.contains("record_every"), "{hint}"),
        other => panic!("{:?}", other.map(|r| r.time.len())),
    }
}

#[test]
fn a_batch_is_the_runs_one_by_one_in_order() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = wing_spec(&art.model, &gains, &plant);
    let s = LoopSettings { t_final: 0.5, ..Default::default() };
    let x0s: Vec<Vec<f64>> = (0..8).map(|k| vec![0.002 * k as f64, 0.1 - 0.02 * k as f64, 0.0, 0.0]).collect();
    let batch = tpkit::sim::simulate_batch(&plant, &spec, &x0s, &s, true).unwrap();
    assert_eq!(batch.len(), 8);
    for (x0, b) in x0s.iter().zip(&batch) {
        let one = simulate_loop(&plant, &spec, x0, &s).unwrap();
        assert_eq!(b.status, one.status);
        assert_eq!(&b.final_state, one.states.last().unwrap());
        assert_eq!(b.response.as_ref().unwrap().states, one.states);
        let peak_u = one.inputs.iter().fold(0.0f64, |m, u| m.max(u[0].abs()));
        assert_eq!(b.peak_input, vec![peak_u]);
    }
    let lean = tpkit::sim::simulate_batch(&plant, &spec, &x0s, &s, false).unwrap();
    assert!(lean.iter().all(|b| b.response.is_none()));
    assert!(tpkit::sim::simulate_batch(&plant, &spec, &[vec![0.0; 3]], &s, false).is_err());
}

/// The wing evaluated for a whole batch per call, counting its calls and the runs it is given.
struct VectorWing {
    plant: WingPlant,
    calls: std::sync::atomic::AtomicUsize,
    runs: std::sync::Mutex<Vec<usize>>,
}

impl tpkit::sim::BatchDynamics for VectorWing {
    fn n_states(&self) -> usize {
        4
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn rhs_batch(&self, t: f64, xs: &[f64], us: &[f64], dxs: &mut [f64]) -> Result<(), tpkit::core::ModelError> {
        use tpkit::sim::Dynamics;
        self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.runs.lock().unwrap().push(us.len());
        for (j, dx) in dxs.chunks_exact_mut(4).enumerate() {
            self.plant.rhs(t, &xs[4 * j..4 * j + 4], &us[j..j + 1], dx)?;
        }
        Ok(())
    }
}

#[test]
fn a_vectorised_plant_is_called_once_per_stage_and_gives_the_point_wise_runs() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = wing_spec(&art.model, &gains, &plant);
    let s = LoopSettings { t_final: 0.2, dt: 1e-3, stop_outside_domain: true, ..Default::default() };
    // Runs that complete, one that starts outside Ω (α = 0.15 > 0.1), one that leaves it later
    // (α̇(0) = 2.4 drives α out) and one beyond the divergence bound from the start.
    let x0s = vec![
        vec![0.01, 0.1, 0.0, 0.0],
        vec![0.0, 0.15, 0.0, 0.0],
        vec![-0.01, 0.05, 0.0, 0.0],
        vec![0.0, 0.09, 0.0, 2.4],
        vec![2e3, 0.0, 0.0, 0.0],
        vec![0.005, -0.08, 0.1, 0.0],
    ];
    let vw = VectorWing { plant: plant.clone(), calls: 0.into(), runs: Default::default() };
    let lock = tpkit::sim::simulate_vectorized(&vw, &spec, &x0s, &s, true).unwrap();
    let each = tpkit::sim::simulate_batch(&plant, &spec, &x0s, &s, true).unwrap();
    let names: Vec<&str> = lock.iter().map(|b| b.status.name()).collect();
    assert_eq!(names, ["Completed", "LeftDomain", "Completed", "LeftDomain", "Diverged", "Completed"]);
    assert!(lock[3].status.stopped_at().unwrap() > 0.0, "{:?}", lock[3].status);
    for (a, b) in lock.iter().zip(&each) {
        assert_eq!(a.status, b.status);
        assert_eq!(a.final_state, b.final_state);
        assert_eq!(a.peak_state, b.peak_state);
        assert_eq!(a.peak_input, b.peak_input);
        let (ra, rb) = (a.response.as_ref().unwrap(), b.response.as_ref().unwrap());
        assert_eq!((&ra.time, &ra.states, &ra.estimates, &ra.inputs), (&rb.time, &rb.states, &rb.estimates, &rb.inputs));
    }
    // 200 steps × 4 stages, each call with the runs still going: 5 at first (one diverged at
    // t = 0 before its first stage), 4 after the start outside Ω, 3 after the later exit.
    assert_eq!(vw.calls.into_inner(), 800);
    let sizes = vw.runs.into_inner().unwrap();
    assert_eq!(sizes[0], 5);
    assert_eq!(sizes[1], 4);
    assert_eq!(*sizes.last().unwrap(), 3);
    assert!(sizes.windows(2).all(|w| w[1] <= w[0]));
}

/// The wing with a biased sensor of its own: y = (h, α) + 0.01.
struct BiasedWing(WingPlant);

impl tpkit::sim::Dynamics for BiasedWing {
    fn n_states(&self) -> usize {
        4
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), tpkit::core::ModelError> {
        self.0.rhs(t, x, u, dx)
    }
    fn output(&self, _t: f64, x: &[f64], y: &mut [f64]) -> Result<bool, tpkit::core::ModelError> {
        y[0] = x[0] + 0.01;
        y[1] = x[1] + 0.01;
        Ok(true)
    }
}

#[test]
fn a_plants_own_output_is_measured_and_every_method_runs() {
    use tpkit::sim::{Dynamics, Integrator};
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let s = LoopSettings { t_final: 0.3, ..Default::default() };
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let biased = simulate_loop(&BiasedWing(plant.clone()), &wing_spec(&art.model, &gains, &plant), &x0, &s).unwrap();
    let offset = LoopSpec {
        noise: Some(Box::new(|_t, v: &mut [f64]| {
            v.fill(0.01);
            Ok(())
        })),
        ..wing_spec(&art.model, &gains, &plant)
    };
    let noisy = simulate_loop(&plant, &offset, &x0, &s).unwrap();
    assert_eq!(biased.states, noisy.states);
    assert_eq!(biased.outputs, noisy.outputs);
    assert!(!plant.output(0.0, &x0, &mut [0.0; 2]).unwrap(), "the wing measures y = C x");
    // Every method ends close to RK4 at this small step (the methods' orders are checked in
    // py/tests/test_simulate.py against an exact LTI loop).
    let rk4 = simulate_loop(&plant, &wing_spec(&art.model, &gains, &plant), &x0, &s).unwrap();
    for m in [Integrator::Midpoint, Integrator::Heun, Integrator::Euler] {
        let r = simulate_loop(&plant, &wing_spec(&art.model, &gains, &plant), &x0, &LoopSettings { integrator: m, ..s.clone() }).unwrap();
        let err = r.states.last().unwrap().iter().zip(rk4.states.last().unwrap()).fold(0.0f64, |e, (a, b)| e.max((a - b).abs()));
        assert!(err < if m == Integrator::Euler { 1e-2 } else { 1e-5 }, "{m:?}: {err}");
    }
}

/// The loop of eqs. 25–26 written out plainly: at every RK4 stage the full weight vector from
/// tp-core's own interpolation (`weights_at`, `vertex_weights`), A, B, F, K summed over all R
/// vertices, and the wing's equations of motion. An independent statement of what the loop
/// computes, whatever the loop's kernels do to be fast.
fn plain_wing_loop(model: &tpkit::core::TpModel, gains: &tpkit::core::Gains, x0: [f64; 4], dt: f64, steps: usize) -> Vec<[f64; 8]> {
    let wing = tpkit::sim::AeroelasticWing::default();
    let verts = model.vertices();
    let (f, k) = (gains.controller(), gains.observer());
    let rhs = |z: &[f64; 8]| -> [f64; 8] {
        let p = [20.0, z[1], z[2], z[3]];
        let w = model.vertex_weights(&model.weights_at(&p, tpkit::core::OutOfDomain::Clamp).unwrap());
        let mut s = [[0.0; 5]; 4];
        let (mut fb, mut kb) = ([0.0; 4], [[0.0; 2]; 4]);
        for (r, wr) in w.iter().enumerate() {
            for i in 0..4 {
                for j in 0..5 {
                    s[i][j] += wr * verts[r][(i, j)];
                }
                fb[i] += wr * f[r][(0, i)];
                for j in 0..2 {
                    kb[i][j] += wr * k[r][(i, j)];
                }
            }
        }
        let (x, xh) = (&z[..4], &z[4..]);
        let u = -(0..4).map(|i| fb[i] * xh[i]).sum::<f64>();
        let dx = wing.rhs(20.0, &[x[0], x[1], x[2], x[3]], u);
        let innov = [x[0] - xh[0], x[1] - xh[1]];
        let mut out = [0.0; 8];
        out[..4].copy_from_slice(&dx);
        for i in 0..4 {
            out[4 + i] = (0..4).map(|j| s[i][j] * xh[j]).sum::<f64>() + s[i][4] * u + kb[i][0] * innov[0] + kb[i][1] * innov[1];
        }
        out
    };
    let axpy = |z: &[f64; 8], a: f64, d: &[f64; 8]| std::array::from_fn::<f64, 8, _>(|i| z[i] + a * d[i]);
    let mut z = [x0[0], x0[1], x0[2], x0[3], 0.0, 0.0, 0.0, 0.0];
    let mut path = vec![z];
    for _ in 0..steps {
        let k1 = rhs(&z);
        let k2 = rhs(&axpy(&z, dt / 2.0, &k1));
        let k3 = rhs(&axpy(&z, dt / 2.0, &k2));
        let k4 = rhs(&axpy(&z, dt, &k3));
        z = std::array::from_fn(|i| z[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        path.push(z);
    }
    path
}

#[test]
fn both_loops_equal_a_plain_rk4_of_the_full_vertex_blend_over_the_5_s() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().expect("a solved design");
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = wing_spec(&art.model, &gains, &plant);
    // The benchmark's run: 5 s at dt = 1e-4.
    let (x0, dt, steps) = ([0.01, 0.1, 0.0, 0.0], 1e-4, 50_000);
    let plain = plain_wing_loop(&art.model, &gains, x0, dt, steps);
    let settings = LoopSettings { t_final: steps as f64 * dt, dt, record_every: 1, ..Default::default() };
    let generic = simulate_loop(&plant, &spec, &x0, &settings).unwrap();
    let fixed =
        common::simulate_wing_loop(&art, &SimSettings { t_final: steps as f64 * dt, dt, record_every: 1, ..Default::default() }).unwrap();
    let fixed_spec = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&wing_rhs(&plant), &spec, &x0, &settings).unwrap();
    // Relative to each signal's peak over the run (the signals pass through zero).
    let peak: Vec<f64> = (0..8).map(|i| plain.iter().map(|z| z[i].abs()).fold(0.0, f64::max)).collect();
    for (name, fast) in [("generic", &generic), ("fixed-size", &fixed), ("fixed-size (LoopSpec)", &fixed_spec)] {
        assert_eq!(fast.status, SimStatus::Completed);
        assert_eq!(fast.states.len(), plain.len());
        let mut worst = 0.0f64;
        for (k, z) in plain.iter().enumerate() {
            let got: Vec<f64> = fast.states[k].iter().chain(&fast.estimates[k]).copied().collect();
            for i in 0..8 {
                worst = worst.max((got[i] - z[i]).abs() / peak[i]);
            }
        }
        println!("{name} loop: largest deviation from the plain loop over 5 s {worst:.2e} of the signal's peak");
        assert!(worst <= 1e-9, "{name} loop: largest deviation from the plain loop: {worst:.2e} of the signal's peak");
    }
}

/// The wing's ẋ at compile-time sizes, for [`tpkit::sim::simulate_loop_fixed`].
fn wing_rhs(plant: &WingPlant) -> impl Fn(f64, &nalgebra::Vector4<f64>, &nalgebra::Vector1<f64>) -> nalgebra::Vector4<f64> + '_ {
    |t, x, u| tpkit::sim::Plant::<4, 1, 2>::rhs(plant, t, x, u)
}

/// Entry-wise |a − b| ≤ tol (1 + |b|) over two records of the same shape.
fn close(what: &str, a: &tpkit::sim::Samples, b: &tpkit::sim::Samples, tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: number of points");
    assert_eq!(a.width(), b.width(), "{what}: width");
    for (k, (ra, rb)) in a.iter().zip(b).enumerate() {
        assert_eq!(ra.len(), rb.len(), "{what}[{k}]");
        for (x, y) in ra.iter().zip(rb) {
            assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{what}[{k}]: {x} vs {y}");
        }
    }
}

#[test]
fn the_fixed_size_run_of_a_spec_is_the_generic_run_in_every_record_and_status() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let rhs = wing_rhs(&plant);
    let spec = |sched: Schedule<'static>, sat: Option<Vec<(f64, f64)>>| LoopSpec {
        model: &art.model,
        c: wing_c(),
        gains: &gains,
        schedule: sched,
        saturation: sat,
        disturbance: None,
        noise: None,
    };
    let base = LoopSettings { t_final: 0.5, dt: 1e-3, record_every: 7, ..Default::default() };
    let cases: Vec<(&str, LoopSpec<'_>, [f64; 4], LoopSettings)> = vec![
        ("true state", spec(Schedule::TrueState(plant.schedule()), None), [0.01, 0.1, 0.0, 0.0], base.clone()),
        (
            "estimate, from an estimate",
            spec(Schedule::Estimated(plant.schedule()), None),
            [0.01, 0.1, 0.0, 0.0],
            LoopSettings { initial_estimate: Some(vec![0.0, 0.05, 0.0, 0.0]), ..base.clone() },
        ),
        ("saturated", spec(Schedule::TrueState(plant.schedule()), Some(vec![(-0.02, 0.02)])), [0.01, 0.1, 0.0, 0.0], base.clone()),
        // α̇(0) = 2.4 drives α out of Ω: saturated weights (time outside), or a stop.
        ("leaves Ω", spec(Schedule::TrueState(plant.schedule()), None), [0.0, 0.09, 0.0, 2.4], base.clone()),
        (
            "stops outside Ω",
            spec(Schedule::TrueState(plant.schedule()), None),
            [0.0, 0.09, 0.0, 2.4],
            LoopSettings { stop_outside_domain: true, ..base.clone() },
        ),
        // Beyond a small divergence bound after a while, at a step that is not recorded.
        (
            "diverges",
            spec(Schedule::TrueState(plant.schedule()), None),
            [0.01, 0.1, 0.0, 0.0],
            LoopSettings { divergence_bound: 0.5, record_every: 5, ..base.clone() },
        ),
        // The zero-order hold of the weights, on the estimate and out of Ω.
        (
            "weights held, estimate",
            spec(Schedule::Estimated(plant.schedule()), None),
            [0.01, 0.1, 0.0, 0.0],
            LoopSettings { weight_update: WeightUpdate::PerStep, initial_estimate: Some(vec![0.0, 0.05, 0.0, 0.0]), ..base.clone() },
        ),
        (
            "weights held, leaves Ω",
            spec(Schedule::TrueState(plant.schedule()), None),
            [0.0, 0.09, 0.0, 2.4],
            LoopSettings { weight_update: WeightUpdate::PerStep, ..base.clone() },
        ),
    ];
    for (name, sp, x0, s) in &cases {
        let g = simulate_loop(&plant, sp, x0, s).unwrap();
        let f = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, sp, x0, s).unwrap();
        assert_eq!(f.status, g.status, "{name}");
        assert_eq!(f.time, g.time, "{name}");
        for (what, a, b) in [
            ("states", &f.states, &g.states),
            ("estimates", &f.estimates, &g.estimates),
            ("inputs", &f.inputs, &g.inputs),
            ("outputs", &f.outputs, &g.outputs),
            ("params", &f.params, &g.params),
            ("weights", &f.weights, &g.weights),
        ] {
            close(&format!("{name}: {what}"), a, b, 1e-12);
        }
        assert!((f.time_outside_domain - g.time_outside_domain).abs() < 1e-12, "{name}");
    }
    // The cases do what their names say.
    let status = |i: usize| tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &cases[i].1, &cases[i].2, &cases[i].3).unwrap();
    assert!(status(2).inputs.iter().any(|u| (u[0].abs() - 0.02).abs() < 1e-15), "the saturation is reached");
    assert!(status(3).time_outside_domain > 0.0);
    assert_eq!(status(4).status.name(), "LeftDomain");
    let d = status(5);
    assert_eq!(d.status.name(), "Diverged");
    let stop = d.status.stopped_at().unwrap();
    assert!(stop > 0.0 && !((stop / 1e-3).round() as usize).is_multiple_of(5), "stopped at {stop}");
    assert_eq!(d.time.iter().filter(|&&t| t == stop).count(), 1, "the stop is recorded once");
    assert!(status(7).time_outside_domain > 0.0);
    // The hold changes the run (it is not the every-stage run under another name).
    let every = |i: usize| LoopSettings { weight_update: WeightUpdate::EveryStage, ..cases[i].3.clone() };
    let stage = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &cases[6].1, &cases[6].2, &every(6)).unwrap();
    let gap = stage.states.iter().zip(&status(6).states).flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max);
    assert!(gap > 1e-9, "the held run equals the every-stage run ({gap:e})");
}

/// The largest |a − b| over a run's states and estimates, relative to the peak |b| of each
/// signal (the two runs on the same record grid).
fn deviation_of_peak(a: &tpkit::sim::Response, b: &tpkit::sim::Response) -> f64 {
    let mut worst = 0.0f64;
    for (ra, rb) in [(&a.states, &b.states), (&a.estimates, &b.estimates)] {
        assert_eq!(ra.len(), rb.len());
        for i in 0..rb[0].len() {
            let peak = rb.iter().map(|r| r[i].abs()).fold(0.0, f64::max);
            let gap = ra.iter().zip(rb.iter()).map(|(x, y)| (x[i] - y[i]).abs()).fold(0.0, f64::max);
            if peak > 0.0 {
                worst = worst.max(gap / peak);
            }
        }
    }
    worst
}

#[test]
fn the_zero_order_hold_of_the_weights_is_first_order_in_the_step() {
    // Held over a step, the weights are off by O(h) within it: a local error O(h²) and a global
    // error O(h) against the every-stage run, whose own error is O(h⁴). So halving h halves the
    // gap between the two runs.
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let rhs = wing_rhs(&plant);
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let spec = wing_spec(&art.model, &gains, &plant);
    let gap = |dt: f64, every: usize| {
        let s = LoopSettings { t_final: 1.0, dt, record_every: every, ..Default::default() };
        let held = LoopSettings { weight_update: WeightUpdate::PerStep, ..s.clone() };
        let a = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &spec, &x0, &held).unwrap();
        let b = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &spec, &x0, &s).unwrap();
        assert_eq!((a.status.name(), b.status.name()), ("Completed", "Completed"));
        deviation_of_peak(&a, &b)
    };
    let (g1, g2, g3) = (gap(4e-4, 5), gap(2e-4, 10), gap(1e-4, 20));
    let (r1, r2) = (g1 / g2, g2 / g3);
    println!("zero-order hold against every stage, 1 s: {g1:.3e} (dt 4e-4), {g2:.3e} (2e-4), {g3:.3e} (1e-4); ratios {r1:.3}, {r2:.3}");
    assert!((1.7..2.3).contains(&r1) && (1.7..2.3).contains(&r2), "ratios {r1}, {r2}: not first order");
    assert!(g3 < 3e-3, "{g3}");
}

#[test]
fn the_fixed_size_batch_is_the_generic_batch_in_every_summary_and_trajectory() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let rhs = wing_rhs(&plant);
    let spec = wing_spec(&art.model, &gains, &plant);
    // Runs that complete, one that leaves Ω (saturated weights), and under a small bound runs
    // that diverge; with and without the hold of the weights.
    let mut x0s: Vec<Vec<f64>> = (0..5).map(|k| vec![0.002 * k as f64, 0.1 - 0.03 * k as f64, 0.0, 0.0]).collect();
    x0s.push(vec![0.0, 0.09, 0.0, 2.4]);
    let base = LoopSettings { t_final: 0.4, dt: 1e-3, record_every: 3, ..Default::default() };
    for s in [
        base.clone(),
        LoopSettings { divergence_bound: 0.5, ..base.clone() },
        LoopSettings { weight_update: WeightUpdate::PerStep, ..base.clone() },
    ] {
        for keep in [true, false] {
            let g = tpkit::sim::simulate_batch(&plant, &spec, &x0s, &s, keep).unwrap();
            let f = tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, &spec, &x0s, &s, keep).unwrap();
            assert_eq!(f.len(), g.len());
            for (k, (a, b)) in f.iter().zip(&g).enumerate() {
                let what = format!("run {k}, bound {}, {:?}, keep {keep}", s.divergence_bound, s.weight_update);
                assert_eq!(a.status, b.status, "{what}");
                for (name, x, y) in [
                    ("final state", &a.final_state, &b.final_state),
                    ("peak state", &a.peak_state, &b.peak_state),
                    ("peak input", &a.peak_input, &b.peak_input),
                ] {
                    let one = |v: &Vec<f64>| tpkit::sim::Samples::from_rows(std::slice::from_ref(v)).unwrap();
                    close(&format!("{what}: {name}"), &one(x), &one(y), 1e-12);
                }
                assert!((a.time_outside_domain - b.time_outside_domain).abs() < 1e-12, "{what}");
                match (&a.response, &b.response) {
                    (Some(ra), Some(rb)) => {
                        assert_eq!(ra.time, rb.time, "{what}");
                        close(&format!("{what}: states"), &ra.states, &rb.states, 1e-12);
                        close(&format!("{what}: weights"), &ra.weights, &rb.weights, 1e-12);
                    }
                    (None, None) => assert!(!keep),
                    _ => panic!("{what}: one batch kept the trajectory and the other did not"),
                }
            }
            if s.divergence_bound < 1.0 {
                assert!(f.iter().any(|b| b.status.name() == "Diverged"), "the small bound stops a run");
            } else {
                assert!(f[5].time_outside_domain > 0.0 && f.iter().all(|b| b.status.name() == "Completed"));
            }
        }
    }
    let mut noisy = wing_spec(&art.model, &gains, &plant);
    noisy.noise = Some(Box::new(|_t, out: &mut [f64]| {
        out.fill(0.0);
        Ok(())
    }));
    let err = tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, &noisy, &x0s, &base, false).unwrap_err();
    assert!(matches!(&err, SimError::Settings(m) if m.contains("noise")), "{err}");
    // Every point of 6.9·10⁶ steps (320 bytes a point, 2.2 GB a run): a lean batch is left to
    // the generic loop (which records nothing); two kept runs (4.4 GB) are refused before any
    // run, by both.
    let long = LoopSettings { t_final: 690.0, record_every: 1, ..Default::default() };
    assert_eq!(tpkit::sim::Response::point_bytes(&[4, 4, 1, 2, 4, 24]), 320.0);
    let x0s = &x0s[..2];
    let what = tpkit::sim::fixed_batch_obstacle(&spec, &long, false).unwrap();
    assert!(what.contains("without trajectories"), "{what}");
    let err = tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, &spec, x0s, &long, false).unwrap_err();
    assert!(matches!(&err, SimError::Settings(m) if m.contains("without trajectories")), "{err}");
    assert!(tpkit::sim::fixed_batch_obstacle(&spec, &long, true).is_none());
    let kept_fixed = tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, &spec, x0s, &long, true).unwrap_err();
    // (Before this check the generic batch ran them, each under the limit alone, and held both.)
    let kept_generic = tpkit::sim::simulate_batch(&plant, &spec, x0s, &long, true).unwrap_err();
    assert!(matches!(kept_fixed, SimError::TooLarge { .. }), "{kept_fixed}");
    assert_eq!(kept_fixed.to_string(), kept_generic.to_string());
    assert!(tpkit::sim::fixed_batch_obstacle(&spec, &base, false).is_none());
}

#[test]
fn what_the_fixed_size_loop_cannot_run_is_an_error_that_names_it() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let rhs = wing_rhs(&plant);
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let s = LoopSettings { t_final: 0.01, ..Default::default() };
    let mut noisy = wing_spec(&art.model, &gains, &plant);
    noisy.noise = Some(Box::new(|_t, out: &mut [f64]| {
        out.fill(0.0);
        Ok(())
    }));
    let err = tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &noisy, &x0, &s).unwrap_err();
    assert!(matches!(&err, SimError::Settings(m) if m.contains("noise")), "{err}");
    let midpoint = LoopSettings { integrator: tpkit::sim::Integrator::Midpoint, ..s.clone() };
    let plain = wing_spec(&art.model, &gains, &plant);
    assert!(tpkit::sim::fixed_size_obstacle(&plain, &s).is_none());
    assert!(tpkit::sim::fixed_size_obstacle(&plain, &midpoint).unwrap().contains("RK4"));
    // Sizes: three outputs for gains with two, a schedule state beyond the plant's.
    let wrong_q = |t: f64, x: &nalgebra::Vector4<f64>, u: &nalgebra::Vector1<f64>| tpkit::sim::Plant::<4, 1, 2>::rhs(&plant, t, x, u);
    assert!(matches!(tpkit::sim::simulate_loop_fixed::<4, 1, 3>(&wrong_q, &plain, &x0, &s), Err(SimError::Shape { .. })));
    let far = LoopSpec {
        schedule: Schedule::TrueState(vec![
            ParamSource::Constant(20.0),
            ParamSource::State(7),
            ParamSource::State(2),
            ParamSource::State(3),
        ]),
        ..wing_spec(&art.model, &gains, &plant)
    };
    assert!(matches!(tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, &far, &x0, &s), Err(SimError::Shape { .. })));
}

#[test]
fn a_divergence_at_the_last_step_is_recorded_once() {
    // The coarse design's run passes |α̇| = 0.5 at t = 0.021 (step 21 at dt = 1e-3): with the
    // horizon ending there and points every 5 steps, the last point is both the horizon's and
    // the divergence's (the fixed-size loop recorded it twice before 21f6e09).
    let art = common::coarse_wing_design();
    let s = SimSettings { t_final: 0.021, dt: 1e-3, record_every: 5, divergence_bound: 0.5, ..Default::default() };
    let r = common::simulate_wing_loop(&art, &s).unwrap();
    assert_eq!(r.status.name(), "Diverged", "{:?}", r.status);
    assert_eq!(r.status.stopped_at(), Some(0.021));
    assert_eq!(r.time.iter().filter(|&&t| t == 0.021).count(), 1, "{:?}", r.time);
    assert_eq!(r.time.len(), r.states.len());
}
