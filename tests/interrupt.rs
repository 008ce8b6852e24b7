//! Interruptible native calls (robustness issue, item 2): a request from another thread stops a
//! long transformation, a long LMI solve and a long simulation within a second, as a typed
//! `Interrupted` error. One test function, run alone in this binary: the request is process-wide.

mod common;

use std::time::{Duration, Instant};
use tpkit::core::{CoreError, Domain, Grid, HosvdSettings, MaskSource, hosvd, interrupt};

/// Runs `work` on this thread while another requests a stop after `after`; returns the work's
/// result and the time from the request to its return.
fn interrupted<T>(after: Duration, work: impl FnOnce() -> T) -> (T, Duration) {
    std::thread::scope(|s| {
        let requested = s.spawn(move || {
            std::thread::sleep(after);
            interrupt::request();
            Instant::now()
        });
        let out = work();
        let done = Instant::now();
        let at = requested.join().unwrap();
        interrupt::clear();
        (out, done.saturating_duration_since(at))
    })
}

#[test]
fn a_request_stops_transform_lmi_and_simulation_within_a_second() {
    // Transformation: the wing streamed without its mask takes ~30 s.
    let wing = tpkit::sim::AeroelasticWing::default().qlpv();
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap();
    let grid = Grid::equidistant(&omega, &[102; 4]).unwrap();
    let t0 = Instant::now();
    let (r, latency) =
        interrupted(Duration::from_millis(500), || hosvd(&wing, &grid, &HosvdSettings { mask: MaskSource::None, ..Default::default() }));
    assert!(matches!(r, Err(CoreError::Interrupted)), "{:?}", r.map(|h| h.ranks().to_vec()));
    assert!(latency < Duration::from_secs(1), "transform stopped {latency:?} after the request");
    assert!(t0.elapsed() < Duration::from_secs(5));
    // A cleared flag lets the next call run.
    assert!(hosvd(&wing, &Grid::equidistant(&omega, &[8; 4]).unwrap(), &HosvdSettings::default()).is_ok());

    // One LMI solve: 60 random unstable vertices with all pairs (1830 blocks, seconds per solve).
    let mut rng = tpkit::core::rng::SplitMix64::new(5);
    let n = 6;
    let a: Vec<faer::Mat<f64>> = (0..60).map(|_| faer::Mat::from_fn(n, n, |_, _| rng.normal())).collect();
    let b: Vec<faer::Mat<f64>> = (0..60).map(|_| faer::Mat::from_fn(n, 2, |_, _| rng.normal())).collect();
    let c = vec![faer::Mat::<f64>::identity(n, n); 60];
    let sys = tpkit::lmi::PolytopicSystem::new(a, b, c).unwrap();
    let settings = tpkit::lmi::ControllerSettings { decay_rate: 0.1, ..Default::default() };
    let (r, latency) = interrupted(Duration::from_millis(300), || tpkit::lmi::decay_state_feedback(&sys, &settings));
    assert!(matches!(r, Err(tpkit::lmi::LmiError::Interrupted)), "{:?}", r.map(|d| d.status));
    assert!(latency < Duration::from_secs(1), "LMI stopped {latency:?} after the request");

    // A simulation of 2000 s at dt = 1e-4 (2·10⁷ steps, tens of seconds).
    let art = common::coarse_wing_design();
    let sim = tpkit::sim::SimSettings { t_final: 2000.0, record_every: 100_000, ..Default::default() };
    let (r, latency) = interrupted(Duration::from_millis(300), || common::simulate_wing_loop(&art, &sim));
    assert!(matches!(r, Err(tpkit::sim::SimError::Interrupted { .. })), "{:?}", r.map(|x| x.status));
    assert!(latency < Duration::from_secs(1), "simulation stopped {latency:?} after the request");
}
