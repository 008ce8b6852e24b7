//! The worked systems beyond the wing, end to end: `cargo run --release --example worked_systems
//! -- [pendulum|tora|all] [grid points per axis]` prints each report (JSON) and writes
//! `out/<system>/response.{png,svg}`.

use tpkit::figures::{Panel, Series, write_figure};
use tpkit::studies::systems::{WorkedSystem, pendulum, run_system, tora};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which = args.first().map_or("all", String::as_str);
    let grid: usize = args.get(1).map_or(Ok(41), |g| g.parse())?;
    let systems: Vec<WorkedSystem> = match which {
        "pendulum" => vec![pendulum()],
        "tora" => vec![tora()],
        "all" => vec![pendulum(), tora()],
        other => return Err(format!("unknown system `{other}` (pendulum, tora, all)").into()),
    };
    for sys in systems {
        let (rep, _, r) = run_system(&sys, grid, 10.0)?;
        println!("{} ({}):\n{}", sys.name, sys.source, serde_json::to_string_pretty(&rep)?);
        let panels: Vec<Panel<'_>> = (0..sys.plant_states())
            .map(|i| Panel {
                title: format!("x{i}"),
                x_label: "t [s]".into(),
                y_label: format!("x{i}"),
                series: vec![Series { label: format!("x{i}"), x: &r.time, y: r.state(i) }],
            })
            .chain(std::iter::once(Panel {
                title: "input".into(),
                x_label: "t [s]".into(),
                y_label: "u".into(),
                series: vec![Series { label: "u".into(), x: &r.time, y: r.input(0) }],
            }))
            .collect();
        let files = write_figure(
            &std::path::Path::new("out").join(sys.name).join("response"),
            &format!("{}: closed loop of the nonlinear plant", sys.name),
            &panels,
            1,
            (800, 900),
        )?;
        for f in files {
            println!("wrote {}", f.display());
        }
    }
    Ok(())
}
