//! The `tpkit` command line.
//!
//! `tpkit wing` runs the paper's aeroelastic-wing study on its built-in defaults.
use clap::{Parser, Subcommand};
use std::process::ExitCode;
use tpkit::core::{Domain, Grid, HosvdSettings, MaskSource, TransformSettings, tp_transform};
use tpkit::sim::AeroelasticWing;

#[derive(Parser)]
#[command(name = "tpkit", version, about = "TP model transformation and LMI control design for qLPV systems")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The aeroelastic wing with Coulomb friction (paper §5): TP model transformation.
    Wing {
        /// Grid points per axis (the paper uses 102).
        #[arg(long, default_value_t = 102, value_parser = clap::value_parser!(u32).range(2..=4096))]
        grid: u32,
        /// Ignore the model's dependency mask and stream the full grid (black-box path).
        #[arg(long)]
        no_mask: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Wing { grid, no_mask } => match wing(grid as usize, no_mask) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

fn wing(points: usize, no_mask: bool) -> Result<(), Box<dyn std::error::Error>> {
    let model = AeroelasticWing::default().qlpv();
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)])?;
    let grid = Grid::equidistant(&omega, &[points; 4])?;
    let settings = TransformSettings {
        hosvd: HosvdSettings { mask: if no_mask { MaskSource::None } else { MaskSource::Model }, ..Default::default() },
        ..Default::default()
    };
    println!("TP model transformation of the aeroelastic wing, Ω = [14,25]×[-0.1,0.1]×[-2.5,2.5]×[-2.5,2.5], {points}^4 grid");
    let (tp, rep) = tp_transform(&model, &grid, &settings)?;
    let names = ["U", "alpha", "hdot", "alphadot"];
    for (n, s) in rep.singular_values.iter().enumerate() {
        let kept: Vec<String> = s[..rep.ranks[n]].iter().map(|v| format!("{v:.6}")).collect();
        println!("  mode {n} ({:>8}): rank {}  σ = [{}]", names[n], rep.ranks[n], kept.join(", "));
    }
    println!("  vertex systems: {} (paper: 24)", tp.vertex_count());
    println!("  HOSVD time: {:.4} s", rep.hosvd_seconds);
    Ok(())
}
