//! The closed-loop wing simulation (5 s, dt = 1e-4, both scheduling modes; the plant alone as the
//! floor) and the whole main job.
//! `cargo bench --bench pipeline`
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tpkit::sim::{
    AeroelasticWing, LoopSettings, LoopSpec, ObserverController, Schedule, Scheduling, SimSettings, WeightUpdate, WingPlant, simulate,
    simulate_batch, simulate_loop,
};
use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10);
    let s = WingStudySettings { decay: DecayChoice::Fixed(2.0), t_final: 0.1, ..Default::default() };
    let (_, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    let f = art.design.controller.gains.clone().unwrap();
    let k = art.design.observer.gains.clone().unwrap();
    let cr: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    for (name, sched) in [("true_state", Scheduling::TrueState), ("estimated", Scheduling::Estimated)] {
        let mut ctrl = ObserverController::<4, 1, 2>::new(&art.model, Some(&cr), &f, &k).unwrap();
        let ss = SimSettings { scheduling: sched, record_every: 100, ..Default::default() };
        g.bench_function(format!("simulate_5s_dt1e-4_{name}"), |b| {
            b.iter(|| black_box(simulate(&plant, &mut ctrl, &[0.01, 0.1, 0.0, 0.0], &ss).unwrap()))
        });
        // The zero-order hold of the weights (an option: a different trajectory, O(dt)).
        let held = SimSettings { weight_update: WeightUpdate::PerStep, ..ss };
        g.bench_function(format!("simulate_5s_dt1e-4_{name}_weights_held"), |b| {
            b.iter(|| black_box(simulate(&plant, &mut ctrl, &[0.01, 0.1, 0.0, 0.0], &held).unwrap()))
        });
    }
    // The plant alone over the same 5 s (RK4 at dt = 1e-4, u = 0, no controller or observer):
    // the floor under the loops above.
    g.bench_function("wing_plant_alone_5s_dt1e-4", |b| {
        use tpkit::sim::Plant;
        b.iter(|| {
            let mut x = nalgebra::Vector4::new(0.01, 0.1, 0.0, 0.0);
            let u = nalgebra::Vector1::new(0.0);
            let mut f = |t: f64, x: &nalgebra::Vector4<f64>| plant.rhs(t, x, &u);
            for k in 0..50_000 {
                x = tpkit::sim::rk4::rk4_step(&mut f, k as f64 * 1e-4, &x, 1e-4);
            }
            black_box(x)
        })
    });
    // The generic loop (runtime sizes) on the same run: what the fixed-size path buys.
    let gains = art.design.gains().unwrap();
    let cm = faer::Mat::from_fn(2, 4, |i, j| cr[i][j]);
    let spec = LoopSpec {
        model: &art.model,
        c: cm,
        gains: &gains,
        schedule: Schedule::TrueState(plant.schedule()),
        saturation: None,
        disturbance: None,
        noise: None,
    };
    let ls = LoopSettings { record_every: 100, ..Default::default() };
    g.bench_function("simulate_loop_5s_dt1e-4_true_state", |b| {
        b.iter(|| black_box(simulate_loop(&plant, &spec, &[0.01, 0.1, 0.0, 0.0], &ls).unwrap()))
    });
    // 1000 runs of the 5 s loop from initial states on an h(0) × α(0) grid, in parallel.
    let x0s: Vec<Vec<f64>> =
        (0..1000).map(|k| vec![0.02 * ((k % 40) as f64 / 39.0 - 0.5), 0.2 * ((k / 40) as f64 / 24.0 - 0.5), 0.0, 0.0]).collect();
    let ls_batch = LoopSettings { record_every: 1000, ..Default::default() };
    g.bench_function("simulate_batch_1000x5s", |b| b.iter(|| black_box(simulate_batch(&plant, &spec, &x0s, &ls_batch, false).unwrap())));
    // The same batch in the loop of compile-time sizes (what Python runs for the built-in wing).
    let rhs = |t: f64, x: &nalgebra::Vector4<f64>, u: &nalgebra::Vector1<f64>| tpkit::sim::Plant::<4, 1, 2>::rhs(&plant, t, x, u);
    g.bench_function("simulate_batch_fixed_1000x5s", |b| {
        b.iter(|| black_box(tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, &spec, &x0s, &ls_batch, false).unwrap()))
    });
    g.bench_function("main_job_default", |b| b.iter(|| black_box(run_wing_study(&WingStudySettings::default(), &mut |_, _| {}).unwrap())));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
