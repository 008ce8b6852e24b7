//! What a recorded trajectory costs: the wing's closed loop (the main job's design at α = 2,
//! true-state scheduling, dt = 10⁻⁵) recording every step, in the generic loop (`simulate_loop`,
//! which records t, x, x̂, u, y, p and the 24 vertex weights) and in the fixed-size loop
//! (`simulate`, t, x, x̂, u, y), each in a fresh child process so that its peak memory is its own:
//!
//! ```text
//! cargo build --release --example record_memory
//! target/release/examples/record_memory [seconds]
//! ```
//! For each loop it prints the recorded points, the bytes per point that the loops' memory limit
//! counts (`Response::point_bytes`), the peak resident memory the run added (VmHWM after the run
//! minus VmRSS before it, from /proc/self/status) per point, and the run's wall time. Default
//! horizon 10 s (10⁶ points per run).
use std::time::Instant;
use tpkit::sim::{
    AeroelasticWing, LoopSettings, LoopSpec, ObserverController, Response, Schedule, SimSettings, WingPlant, simulate, simulate_loop,
};
use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

/// A field of /proc/self/status in bytes (its value is in kB).
fn status_bytes(field: &str) -> Result<f64, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string("/proc/self/status")?;
    let line = text.lines().find(|l| l.starts_with(field)).ok_or_else(|| format!("no {field} in /proc/self/status"))?;
    let kb: f64 = line.trim_start_matches(field).trim().trim_end_matches("kB").trim().parse()?;
    Ok(kb * 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let first = args.next();
    if let Some(which) = first.as_deref().and_then(|a| a.strip_prefix("--child=")) {
        let seconds: f64 = args.next().ok_or("the child needs the horizon")?.parse()?;
        return child(which, seconds);
    }
    let seconds = first.unwrap_or_else(|| "10".into());
    let me = std::env::current_exe()?;
    for which in ["generic", "fixed"] {
        let out = std::process::Command::new(&me).arg(format!("--child={which}")).arg(&seconds).output()?;
        if !out.status.success() {
            return Err(format!("the {which} run failed: {}", String::from_utf8_lossy(&out.stderr)).into());
        }
        print!("{}", String::from_utf8_lossy(&out.stdout));
    }
    Ok(())
}

/// One loop's run, measured in this process.
fn child(which: &str, seconds: f64) -> Result<(), Box<dyn std::error::Error>> {
    let s = WingStudySettings { decay: DecayChoice::Fixed(2.0), t_final: 0.1, ..Default::default() };
    let (_, art) = run_wing_study(&s, &mut |_, _| {})?;
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    let cr: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let dt = 1e-5;
    let (rows, before, t0, r): (Vec<usize>, f64, Instant, Response) = match which {
        "generic" => {
            let gains = art.design.gains().ok_or("the design has no gains")?;
            let spec = LoopSpec {
                model: &art.model,
                c: faer::Mat::from_fn(2, 4, |i, j| cr[i][j]),
                gains: &gains,
                schedule: Schedule::TrueState(plant.schedule()),
                saturation: None,
                disturbance: None,
                noise: None,
            };
            let ls = LoopSettings { dt, t_final: seconds, record_every: 1, ..Default::default() };
            let rows = vec![4, 4, 1, 2, art.model.grid().dim(), art.model.vertex_count()];
            let before = status_bytes("VmRSS:")?;
            let t0 = Instant::now();
            (rows, before, t0, simulate_loop(&plant, &spec, &x0, &ls)?)
        }
        "fixed" => {
            let (Some(f), Some(k)) = (&art.design.controller.gains, &art.design.observer.gains) else {
                return Err("the design has no gains".into());
            };
            let mut ctrl = ObserverController::<4, 1, 2>::new(&art.model, Some(&cr), f, k)?;
            let ss = SimSettings { dt, t_final: seconds, record_every: 1, ..Default::default() };
            let before = status_bytes("VmRSS:")?;
            let t0 = Instant::now();
            (vec![4, 4, 1, 2], before, t0, simulate(&plant, &mut ctrl, &x0, &ss)?)
        }
        other => return Err(format!("unknown loop {other:?}").into()),
    };
    let elapsed = t0.elapsed().as_secs_f64();
    let peak = status_bytes("VmHWM:")? - before;
    let points = r.time.len();
    println!(
        "{which:>7} loop: {points} points ({:?}), limit's count {:.0} B/point, peak added {:.0} B/point, {elapsed:.3} s",
        r.status.name(),
        Response::point_bytes(&rows),
        peak / points as f64
    );
    Ok(())
}
