//! The `tpkit` command line.
//!
//! `tpkit wing` runs the paper's aeroelastic-wing study on its built-in defaults and writes
//! `report.json` and the figures; `tpkit wing --help` lists the flags.
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use tpkit::core::OptionName;
use tpkit::core::hull::HullKind;
use tpkit::figures::{Panel, Series, weighting_functions, write_figure};
use tpkit::lmi::ControllerObjective;
use tpkit::sim::{SignModel, WingParams};
use tpkit::studies::design::{DesignSearchReport, DesignSearchSettings, run_wing_design};
use tpkit::study::{DecayChoice, ObserverStart, StudyReport, WingStudySettings, run_wing_study};

#[derive(Parser)]
#[command(
    name = "tpkit",
    version,
    about = "TP model transformation, convex hulls and LMI control design for qLPV systems",
    after_help = "Exit codes: 0 success; 1 invalid settings or a computation that could not be done; \
                  2 no usable LMI design (report.json still written); 3 a closed-loop simulation diverged \
                  (report and figures written); 4 an output path could not be created or written (checked \
                  before the work starts); 64 a usage error (unknown or malformed flag)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Exit code: Theorem 1 has no usable (solved and verified) design; report.json is written.
const EXIT_DESIGN: u8 = 2;
/// Exit code: a closed-loop simulation diverged; report.json and the figures are written.
const EXIT_DIVERGED: u8 = 3;
/// Exit code: an output file or directory could not be created or written (the path is named).
const EXIT_IO: u8 = 4;
/// Exit code: the command line itself is wrong (clap's usage errors).
const EXIT_USAGE: u8 = 64;

fn parse_decay(s: &str) -> Result<DecayChoice, String> {
    if s == "max" {
        return Ok(DecayChoice::Largest { tol: 1e-3, max: 20.0 });
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(DecayChoice::Fixed(v)),
        _ => Err(format!("expected `max` or a non-negative number, got `{s}`")),
    }
}

fn parse_hull(s: &str) -> Result<HullKind, String> {
    s.parse::<HullKind>().map_err(|e| e.to_string())
}

/// `--hull`: a hull kind, or "auto" (chosen by the decay rate).
#[derive(Clone, Debug)]
enum HullArg {
    Kind(HullKind),
    Auto,
}

fn parse_hull_or_auto(s: &str) -> Result<HullArg, String> {
    if s.eq_ignore_ascii_case("auto") { Ok(HullArg::Auto) } else { parse_hull(s).map(HullArg::Kind) }
}

/// `--design`: the study's default design, or the search for the paper's closed-loop figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum DesignArg {
    /// Theorem 1 at the largest verified rate on the given hull (the main job).
    Default,
    /// Search hulls, rates, normalisations, observer rates and starts, pairs, pole regions, input
    /// bounds and an airspeed-dependent Lyapunov function for the paper's figures; the frontier
    /// goes into report.json (`design_search`) and `frontier.{png,svg}`.
    Paper,
}

/// `--observer-start`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ObserverStartArg {
    /// x̂(0) = 0.
    Zero,
    /// x̂(0) = C⁺ y(0): the measured h(0), α(0) and zero rates.
    Output,
}

fn parse_weight_update(s: &str) -> Result<tpkit::sim::WeightUpdate, String> {
    s.parse::<tpkit::sim::WeightUpdate>().map_err(|e| e.to_string())
}

fn parse_relaxation(s: &str) -> Result<tpkit::lmi::Relaxation, String> {
    s.parse::<tpkit::lmi::Relaxation>().map_err(|e| e.to_string())
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("expected a positive number, got `{s}`")),
    }
}

fn finite(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("expected a finite number, got `{s}`")),
    }
}

#[derive(Subcommand)]
enum Command {
    /// TP forms of the friction models (paper §4) and Figures 1 and 2.
    Friction {
        /// Output directory for `friction.json` and the figures.
        #[arg(long, default_value = "out/friction")]
        out: PathBuf,
    },
    /// The aeroelastic wing with Coulomb friction (paper §5), end to end.
    Wing {
        /// Free-stream speed U of the simulation, m/s (inside Ω's [14, 25]).
        #[arg(long, default_value_t = 20.0, value_parser = positive, allow_hyphen_values = true)]
        speed: f64,
        /// Elastic-axis position a.
        #[arg(long = "elastic-axis", default_value_t = -0.4, value_parser = finite, allow_hyphen_values = true)]
        a: f64,
        /// Initial plunge h(0), m.
        #[arg(long, default_value_t = 0.01, value_parser = finite, allow_hyphen_values = true)]
        h0: f64,
        /// Initial pitch α(0), rad.
        #[arg(long, default_value_t = 0.1, value_parser = finite, allow_hyphen_values = true)]
        alpha0: f64,
        /// Hull type: cno, snnn, irno, ino, mvs, box, …, or auto (every kind scored by the largest
        /// verified controller decay rate; the table and the gridded bound go into the report).
        #[arg(long, default_value = "cno", value_parser = parse_hull_or_auto)]
        hull: HullArg,
        /// Vertex-pair conditions of both LMI halves: plain (Tanaka–Wang), tuan (Tuan et al. 2001) or
        /// slack (Liu & Zhang 2003).
        #[arg(long, default_value = "plain", value_parser = parse_relaxation)]
        relaxation: tpkit::lmi::Relaxation,
        /// Pole region of the controller: every frozen closed loop's damping ratio at least this.
        #[arg(long, value_parser = positive)]
        min_damping: Option<f64>,
        /// Pole region of the controller: no closed-loop pole faster than this, 1/s.
        #[arg(long, value_parser = positive)]
        max_speed: Option<f64>,
        /// Controller decay rate: `max` (largest feasible, bisection) or a value in 1/s.
        #[arg(long, default_value = "max", value_parser = parse_decay)]
        decay: DecayChoice,
        /// Observer decay rate as a multiple of the controller's.
        #[arg(long, default_value_t = 3.0, value_parser = positive, allow_hyphen_values = true)]
        observer_factor: f64,
        /// Controller gains by feasibility only (X ⪰ I) instead of the minimal input bound.
        #[arg(long)]
        feasibility_gains: bool,
        /// Grid points per axis (the paper uses 102).
        #[arg(long, default_value_t = 102, value_parser = clap::value_parser!(u32).range(3..=4096))]
        grid: u32,
        /// Simulation horizon, s.
        #[arg(long, default_value_t = 5.0, value_parser = positive, allow_hyphen_values = true)]
        t_final: f64,
        /// RK4 step, s.
        #[arg(long, default_value_t = 1e-4, value_parser = positive, allow_hyphen_values = true)]
        dt: f64,
        /// Use the discontinuous sign in the plant's friction (the qLPV model keeps the smooth one).
        #[arg(long)]
        true_sign: bool,
        /// Ignore the dependency mask and stream the full grid (black-box path, ~30 s at 102⁴).
        #[arg(long)]
        no_mask: bool,
        /// Schedule with the exact weighting functions (eq. 10) instead of interpolated ones.
        #[arg(long)]
        exact_weights: bool,
        /// Solve the LMIs on the vertex data as given (no exact power-of-two state scaling).
        #[arg(long)]
        no_scaling: bool,
        /// Skip the guarantee: where it holds (the certified multiple of x(0)) and the loop's L2
        /// gain at the study's speed (about 1 s).
        #[arg(long)]
        no_guarantee: bool,
        /// The observer's initial state: zero, or built from the measured y(0).
        #[arg(long, value_enum, default_value = "zero")]
        observer_start: ObserverStartArg,
        /// The simulated loop's weights: `stage` re-evaluates them at every RK4 stage (the loop as
        /// designed); `step` holds each step's first (first order in dt, about 0.7× the time).
        #[arg(long, default_value = "stage", value_parser = parse_weight_update)]
        weight_update: tpkit::sim::WeightUpdate,
        /// `paper`: search the project's design levers for the paper's closed-loop figures (pitch
        /// settling ≤ 0.2 s without overshoot, plunge settling ≤ 0.75 s, plunge overshoot ≤ 110 %,
        /// max |u| ≤ 52) and report the frontier; the study's report is then the closest design's.
        #[arg(long, value_enum, default_value = "default")]
        design: DesignArg,
        /// With `--design paper`: the hulls searched, comma separated (`auto` is the hull chosen by
        /// the largest verified decay rate).
        /// [default: snnn,ino,irno,cno,mvs,box,auto]
        #[arg(long, value_delimiter = ',', value_parser = parse_hull_or_auto)]
        design_hulls: Option<Vec<HullArg>>,
        /// Output directory for the report and figures.
        #[arg(long, default_value = "out/wing")]
        out: PathBuf,
        /// Path of the JSON report (default OUT/report.json).
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// The conservatism ladder on the wing: the largest verified controller decay rate per hull
    /// with plain, Tuan and slack pairs and with parameter-dependent Lyapunov functions, and the
    /// fastest-settling pole-region design within the paper's control peak.
    Ladder {
        /// Grid points per axis (the paper uses 102).
        #[arg(long, default_value_t = 102, value_parser = clap::value_parser!(u32).range(3..=4096))]
        grid: u32,
        /// The hulls compared, comma separated.
        #[arg(long, default_value = "cno,snnn,irno,mvs", value_delimiter = ',', value_parser = parse_hull)]
        hulls: Vec<HullKind>,
        /// Skip the parameter-dependent Lyapunov functions (the slowest rungs).
        #[arg(long)]
        no_pdlf: bool,
        /// The pitch-rate bound |α̇| of the pitch-dependent Lyapunov function, rad/s.
        #[arg(long, default_value_t = 2.5, value_parser = positive)]
        pitch_rate: f64,
        /// Output directory for ladder.json.
        #[arg(long, default_value = "out/ladder")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(EXIT_USAGE) } else { ExitCode::SUCCESS };
        }
    };
    let result = match cli.command {
        Command::Friction { out } => friction(&out),
        Command::Wing {
            speed,
            a,
            h0,
            alpha0,
            hull,
            relaxation,
            min_damping,
            max_speed,
            decay,
            observer_factor,
            feasibility_gains,
            grid,
            t_final,
            dt,
            true_sign,
            no_mask,
            exact_weights,
            no_scaling,
            no_guarantee,
            observer_start,
            weight_update,
            design,
            design_hulls,
            out,
            report,
        } => {
            let s = WingStudySettings {
                params: WingParams::set_a().with_elastic_axis(a),
                grid_points: grid as usize,
                hull: if let HullArg::Kind(k) = &hull { k.clone() } else { HullKind::Cno },
                hull_auto: matches!(hull, HullArg::Auto),
                decay,
                observer_factor,
                controller_objective: if feasibility_gains { ControllerObjective::Feasibility } else { ControllerObjective::MinInputBound },
                speed,
                initial_state: [h0, alpha0, 0.0, 0.0],
                t_final,
                dt,
                plant_sign: if true_sign { SignModel::True } else { SignModel::Smooth },
                no_mask,
                exact_weights,
                scaling: !no_scaling,
                relaxation,
                pole_region: tpkit::lmi::PoleRegion { disk: None, min_damping, max_speed },
                guarantee: !no_guarantee,
                observer_start: match observer_start {
                    ObserverStartArg::Zero => ObserverStart::Zero,
                    ObserverStartArg::Output => ObserverStart::FromOutput,
                },
                weight_update,
                ..Default::default()
            };
            if design == DesignArg::Default && design_hulls.is_some() {
                eprintln!("error: --design-hulls needs --design paper");
                return ExitCode::from(EXIT_USAGE);
            }
            // The search sets these levers itself: a value given with it would be silently unused.
            let levers = [
                ("--hull", !matches!(&hull, HullArg::Kind(HullKind::Cno))),
                ("--decay", decay != DecayChoice::Largest { tol: 1e-3, max: 20.0 }),
                ("--feasibility-gains", feasibility_gains),
                ("--relaxation", relaxation != tpkit::lmi::Relaxation::Plain),
                ("--min-damping", min_damping.is_some()),
                ("--max-speed", max_speed.is_some()),
                ("--observer-start", observer_start != ObserverStartArg::Zero),
            ];
            if design == DesignArg::Paper {
                let given: Vec<&str> = levers.iter().filter(|(_, g)| *g).map(|(n, _)| *n).collect();
                if !given.is_empty() {
                    eprintln!("error: --design paper searches {} itself; drop them (or use --design default)", given.join(", "));
                    return ExitCode::from(EXIT_USAGE);
                }
            }
            let search = (design == DesignArg::Paper).then(|| match &design_hulls {
                None => DesignSearchSettings::default(),
                Some(h) => DesignSearchSettings {
                    hulls: h.iter().filter_map(|h| if let HullArg::Kind(k) = h { Some(k.clone()) } else { None }).collect(),
                    auto_hull: h.iter().any(|h| matches!(h, HullArg::Auto)),
                    ..Default::default()
                },
            });
            wing(&s, search.as_ref(), &out, report)
        }
        Command::Ladder { grid, hulls, no_pdlf, pitch_rate, out } => {
            let s = tpkit::studies::ladder::LadderSettings {
                grid_points: grid as usize,
                hulls,
                parameter_dependent: !no_pdlf,
                pitch_rate_bound: pitch_rate,
                ..Default::default()
            };
            ladder(&s, &out)
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            if e.downcast_ref::<IoError>().is_some() { ExitCode::from(EXIT_IO) } else { ExitCode::FAILURE }
        }
    }
}

fn friction(out: &std::path::Path) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let (forms, files) = tpkit::friction::friction_figures(out)?;
    println!("{:<48} {:>8} {:>22} {:>16} {:>12}", "model", "ranks", "σ (first)", "vertices S/C/I", "exact err");
    for f in &forms {
        let v: Vec<String> = f.hulls.iter().map(|h| h.vertices.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("×")).collect();
        let err = f.hulls.iter().map(|h| h.relative_error_exact).fold(0.0f64, f64::max);
        println!(
            "{:<48} {:>8} {:>22} {:>16} {:>12.2e}",
            f.model,
            format!("{:?}", f.ranks),
            format!("{:.6}", f.singular_values[0][0]),
            v.join(" / "),
            err
        );
    }
    std::fs::create_dir_all(out).map_err(|e| IoError::at(out, e))?;
    let json = out.join("friction.json");
    std::fs::write(&json, serde_json::to_string_pretty(&forms)?).map_err(|e| IoError::at(&json, e))?;
    println!("\nwrote {}", json.display());
    for f in files {
        println!("wrote {}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn rung(r: Option<&tpkit::studies::ladder::Rung>) -> String {
    match r {
        None => "—".into(),
        Some(r) => match r.rate {
            Some(v) => format!("{v:.4} ({:.1} s)", r.seconds),
            None if r.solves == 0 => "refused".into(),
            None => "none".into(),
        },
    }
}

fn ladder(s: &tpkit::studies::ladder::LadderSettings, out: &std::path::Path) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let json = out.join("ladder.json");
    prepare_outputs(out, &json)?;
    let rep = tpkit::studies::ladder::run_ladder(s, &mut |stage, what| eprintln!("[{stage}] {what}"))?;
    std::fs::write(&json, serde_json::to_string_pretty(&rep)?).map_err(|e| IoError::at(&json, e))?;
    println!("Largest verified controller decay rate, 1/s (wall time), wing {}^4:", s.grid_points);
    println!(
        "{:<6} {:>4} {:>18} {:>18} {:>10} {:>18} {:>18} {:>18}",
        "hull", "R", "plain", "tuan", "slack", "P(U)", "P(U,α) |α̇|≤ρ", "P(U,α) α frozen*"
    );
    for r in &rep.rows {
        println!(
            "{:<6} {:>4} {:>18} {:>18} {:>10} {:>18} {:>18} {:>18}",
            r.hull.to_string(),
            r.vertices,
            rung(Some(&r.plain)),
            rung(Some(&r.tuan)),
            rung(Some(&r.slack)),
            rung(r.pdlf_speed.as_ref()),
            rung(r.pdlf_pitch.as_ref()),
            rung(r.pdlf_frozen.as_ref())
        );
    }
    println!("* a bound for slowly varying pitch, not a guarantee; slack is refused when its R·n × R·n block exceeds 48.");
    println!("\nOn the slice U = {} m/s (U held constant, as in the simulation):", s.slice_speed);
    println!("{:<6} {:>4} {:>18} {:>18} {:>18}", "hull", "R", "plain", "tuan", "slack");
    for r in &rep.rows {
        let [p, t, k] = &r.slice;
        println!("{:<6} {:>4} {:>18} {:>18} {:>18}", r.hull.to_string(), r.slice_vertices, rung(Some(p)), rung(Some(t)), rung(Some(k)));
    }
    println!(
        "\nPole-region designs (Theorem 1 at {} 1/s, true-state scheduling), the fastest settling with max|u| < {}:",
        s.pole_decay_rate, s.peak_limit
    );
    println!(
        "{:<6} {:>11} {:>6} {:>6} {:>10} {:>10} {:>9} {:>9} {:>8}",
        "hull", "gains", "h", "ζ", "pitch Ts", "plunge Ts", "pitch OS", "plunge OS", "max|u|"
    );
    let f = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
    for r in &rep.rows {
        match r.pole_best.map(|k| &r.pole_candidates[k]) {
            Some(c) => println!(
                "{:<6} {:>11} {:>6} {:>6} {:>10} {:>10} {:>8}% {:>8}% {:>8}",
                r.hull.to_string(),
                c.objective.name(),
                f(c.max_speed, 0),
                f(c.min_damping, 2),
                f(c.pitch_settling, 3),
                f(c.plunge_settling, 3),
                f(c.pitch_overshoot, 1),
                f(c.plunge_overshoot, 1),
                f(c.peak_control, 1)
            ),
            None => println!("{:<6} no candidate settled within max|u| < {}", r.hull.to_string(), s.peak_limit),
        }
    }
    println!("\nwrote {} ({:.1} s)", json.display(), rep.seconds);
    Ok(ExitCode::SUCCESS)
}

/// An I/O failure with the path it concerns.
#[derive(Debug)]
struct IoError {
    path: PathBuf,
    source: std::io::Error,
}

impl IoError {
    fn at(path: &std::path::Path, source: std::io::Error) -> Self {
        IoError { path: path.to_path_buf(), source }
    }
}

impl std::fmt::Display for IoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for IoError {}

/// Creates the output directory and the report's parent, and checks that the report path is a
/// writable file, before any work is done.
fn prepare_outputs(out: &std::path::Path, report: &std::path::Path) -> Result<(), IoError> {
    std::fs::create_dir_all(out).map_err(|e| IoError::at(out, e))?;
    if let Some(parent) = report.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| IoError::at(parent, e))?;
    }
    if report.is_dir() {
        return Err(IoError::at(report, std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory, not a file")));
    }
    std::fs::OpenOptions::new().create(true).append(true).open(report).map(drop).map_err(|e| IoError::at(report, e))
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("not settled".into(), |x| format!("{x:.3} {unit}"))
}

/// Runs `f` with a progress bar of the long native work (sampling, searches, batches) on stderr
/// when stdout is a terminal; without one (output piped or redirected) there is no bar.
fn with_progress_bar<T>(f: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        return f();
    }
    let bar = indicatif::ProgressBar::new(0);
    let style = indicatif::ProgressStyle::with_template("{msg:>20} {bar:30} {pos}/{len} {per_sec}")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    let shown = bar.clone();
    let out = tpkit::core::progress::with_progress(
        std::sync::Arc::new(move |p: &tpkit::core::progress::Progress| {
            shown.set_message(format!("{} ({})", p.stage, p.unit));
            shown.set_length(p.total.unwrap_or(p.done.max(1)));
            shown.set_position(p.done);
        }),
        f,
    );
    bar.finish_and_clear();
    out
}

fn wing(
    s: &WingStudySettings,
    search: Option<&DesignSearchSettings>,
    out: &std::path::Path,
    report_path: Option<PathBuf>,
) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let t0 = Instant::now();
    let mut progress = |stage: &str, msg: &str| eprintln!("[{:>7.3} s] {stage}: {msg}", t0.elapsed().as_secs_f64());
    // Output locations are checked (and created) before the work, not after it.
    let report_path = report_path.unwrap_or_else(|| out.join("report.json"));
    prepare_outputs(out, &report_path)?;
    let (rep, art) = with_progress_bar(|| match search {
        Some(ds) => run_wing_design(s, ds, &mut progress),
        None => run_wing_study(s, &mut progress),
    })?;
    print_summary(&rep);
    if let Some(d) = &rep.design_search {
        print_design_search(d);
    }
    std::fs::write(&report_path, serde_json::to_string_pretty(&rep)?).map_err(|e| IoError::at(&report_path, e))?;
    let names = ["U [m/s]", "alpha [rad]", "hdot [m/s]", "alphadot [rad/s]"];
    let mut files = weighting_functions(
        &art.model,
        &names,
        &format!("{} weighting functions of the wing (paper Fig. 3)", rep.hull[0].kind),
        &out.join("weights"),
    )?;
    if let Some(d) = &rep.design_search {
        let title = format!("Verified designs of the wing at U = {} m/s: settling against the control peak", s.speed);
        files.extend(tpkit::figures::design_frontier(d, &title, &out.join("frontier"))?);
    }
    for (r, m) in art.responses.iter().zip(&rep.metrics) {
        let tag = match m.scheduling {
            tpkit::sim::Scheduling::TrueState => "true_state",
            tpkit::sim::Scheduling::Estimated => "estimated",
        };
        let panels = vec![
            Panel {
                title: "pitch".into(),
                x_label: "t [s]".into(),
                y_label: "alpha [rad]".into(),
                series: vec![Series { label: "alpha".into(), x: &r.time, y: r.state(1) }],
            },
            Panel {
                title: "plunge".into(),
                x_label: "t [s]".into(),
                y_label: "h [m]".into(),
                series: vec![Series { label: "h".into(), x: &r.time, y: r.state(0) }],
            },
            Panel {
                title: "control".into(),
                x_label: "t [s]".into(),
                y_label: "beta".into(),
                series: vec![Series { label: "u".into(), x: &r.time, y: r.input(0) }],
            },
        ];
        let title =
            format!("Closed loop at U = {} m/s, a = {}, scheduling on the {} (paper Fig. 4)", s.speed, s.params.a, tag.replace('_', " "));
        files.extend(write_figure(&out.join(format!("response_{tag}")), &title, &panels, 1, (900, 900))?);
    }
    println!("\nwrote {}", report_path.display());
    for f in &files {
        println!("wrote {}", f.display());
    }
    if !rep.lmi.status.is_feasible() {
        eprintln!("error: no usable design: {} (see report.json: lmi)", rep.lmi.message);
        return Ok(ExitCode::from(EXIT_DESIGN));
    }
    let diverged = rep.metrics.iter().any(|m| !m.completed());
    if diverged {
        eprintln!("error: a closed-loop simulation diverged (see report.json: metrics[].status)");
        return Ok(ExitCode::from(EXIT_DIVERGED));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_design_search(d: &DesignSearchReport) {
    println!("\nDesign search ({} designs, {} frontier points, {:.1} s)", d.designs.len(), d.frontier.len(), d.seconds);
    for c in &d.ceilings {
        println!(
            "  {:<6} {:>3} vertices: ceiling {} 1/s",
            c.hull.to_string(),
            c.vertices,
            c.rate.map_or("infeasible".into(), |r| format!("{r:.4}"))
        );
    }
    println!(
        "  {:>3} {:<11} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>7} {:>7}  design",
        "#", "x̂(0)", "pitch s", "pitch %", "plunge s", "plunge %", "max |u|", "est. h s", "rate", "β"
    );
    let mut order: Vec<usize> = (0..d.frontier.len()).filter(|&k| d.frontier[k].pareto_plunge || d.frontier[k].pareto_pitch).collect();
    if let Some(b) = d.best
        && !order.contains(&b)
    {
        order.push(b);
    }
    order.sort_by(|&a, &b| d.frontier[a].peak_control.total_cmp(&d.frontier[b].peak_control));
    for k in order {
        let p = &d.frontier[k];
        println!(
            "  {:>3} {:<11} {:>8.3} {:>8.1} {:>8.3} {:>8.1} {:>9.2} {:>9} {:>7.4} {:>7.3}  {}{}",
            k,
            format!("{:?}", p.observer_start),
            p.pitch_settling,
            p.pitch_overshoot,
            p.plunge_settling,
            p.plunge_overshoot,
            p.peak_control,
            p.estimated_plunge_settling.map_or("-".into(), |v| format!("{v:.3}")),
            p.certified_decay_rate,
            p.certified_scale,
            d.designs[p.design].levers.label(),
            if Some(k) == d.best { "  ← closest to the paper's targets" } else { "" }
        );
    }
    println!(
        "  (rows: the Pareto points of plunge or pitch settling against max |u|, and the closest point; scheduled on the true state, \
         est. h s: the plunge settling scheduled on the estimate; rate: certified; β: certified multiple of x(0))"
    );
    for start in [ObserverStart::Zero, ObserverStart::FromOutput] {
        let pts: Vec<_> = d.frontier.iter().filter(|p| p.observer_start == start).collect();
        let min = |f: &dyn Fn(&&tpkit::studies::design::FrontierPoint) -> f64| pts.iter().map(f).fold(f64::INFINITY, f64::min);
        println!(
            "  from x̂(0) {start:?}: {} runs, smallest pitch overshoot {:.1} %, shortest pitch settling {:.3} s, shortest plunge settling {:.3} s",
            pts.len(),
            min(&|p| p.pitch_overshoot),
            min(&|p| p.pitch_settling),
            min(&|p| p.plunge_settling)
        );
    }
    println!("  {:<18} {:>8} {:>8} {:>12} {:>22}", "target", "paper", "met by", "best", "best meeting the rest");
    for t in &d.targets {
        let v = |x: Option<f64>| x.map_or("none".into(), |v| format!("{v:.4}"));
        println!("  {:<18} {:>8} {:>8} {:>12} {:>22}", t.target.to_string(), t.paper, t.met_by, v(t.best), v(t.best_meeting_others));
    }
    println!("  {}", d.conclusion);
}

fn print_summary(rep: &StudyReport) {
    let t = &rep.transform;
    println!("\nTP model transformation ({}^4 grid, {:.1} ms)", t.grid[0], 1e3 * rep.timings.transform);
    let names = ["U", "alpha", "hdot", "alphadot"];
    for (n, (sv, &rank)) in t.singular_values.iter().zip(&t.ranks).enumerate() {
        let kept: Vec<String> = sv[..rank].iter().map(|v| format!("{v:.6}")).collect();
        let first_discarded = sv.get(rank).map_or("none".to_string(), |d| format!("{d:.2e}"));
        println!("  mode {n} ({:>8}): rank {}  σ = [{}]  first discarded {first_discarded}", names[n], rank, kept.join(", "));
    }
    println!("  ranks {:?} → {} vertex systems (paper: 3, 2, 2, 2 → 24)", t.ranks, rep.vertices);
    println!(
        "  paper's friction singular values: hdot 1009.52, alphadot 51.7953 (its other printed values are not reproducible, see README)"
    );
    if let Some(c) = &rep.hull_choice {
        println!("\nhull chosen by the largest verified controller decay rate ({} candidates):", c.candidates.len());
        for k in &c.candidates {
            let v = k.value.map_or("infeasible".to_string(), |v| format!("{v:.4}"));
            let modes: Vec<String> = k.modes.iter().map(ToString::to_string).collect();
            println!("  {:<8} {:>3} vertices  {v:>10}  {}", k.stage, k.vertices, modes.join(" | "));
        }
        println!("  chosen: {} → {:.4} 1/s", c.modes.join(" | "), c.value);
        for b in &c.bounds {
            let r = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.4}"));
            println!(
                "  gridded bound along mode {} ({} frozen systems): verified {}, refused {} 1/s (no hull certifies more)",
                b.mode,
                b.points,
                r(b.rate),
                r(b.refused)
            );
        }
    }
    println!("\n{} hull ({:.1} ms): per-mode smallest column max (1 = normal):", rep.hull[0].kind, 1e3 * rep.timings.hull);
    for (n, d) in rep.hull.iter().enumerate() {
        println!(
            "  mode {n}: {} vertices, max weights {:?}",
            d.vertices,
            d.column_max.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>()
        );
    }
    let l = &rep.lmi;
    let region = &rep.settings.pole_region;
    let region = if region.is_empty() {
        String::new()
    } else {
        let parts: Vec<String> =
            [region.min_damping.map(|z| format!("damping ≥ {z}")), region.max_speed.map(|h| format!("speed ≤ {h} 1/s"))]
                .into_iter()
                .flatten()
                .collect();
        format!(", controller poles: {}", parts.join(", "))
    };
    println!("\nTheorem 1 ({:.2} s, {} pairs{region}): {}", rep.timings.lmi, rep.settings.relaxation.name(), l.status.name());
    println!("  {}", l.message);
    if let Some(b) = &l.search {
        let hi = b.bracket.1.map_or("max".into(), |h| format!("{h:.4}"));
        println!(
            "  decay-rate search ({:?}): bracket [{:.4}, {hi}] 1/s, set by the {}, {} solves in {:.2} s",
            b.method,
            b.bracket.0,
            b.limited_by.map_or("design".into(), |p| p.to_string()),
            b.solves,
            b.seconds
        );
    }
    let part = |name: &str, bound: &str, p: &tpkit::study::PartReport| {
        println!(
            "  {name}: α = {:.4} (certified {}), {bound} = {}, {} blocks, worst slack {:.2e} ({}), {}",
            p.decay_rate,
            p.certified_decay_rate.map_or("-".into(), |c| format!("{c:.4}")),
            p.bound.map_or("-".into(), |b| format!("{b:.4}")),
            p.blocks,
            p.worst_slack,
            p.worst_block,
            p.status.name()
        );
    };
    part("controller", "input bound μ", &l.controller);
    part("observer", "gain bound κ", &l.observer);
    if let Some(h) = &l.hint {
        println!("  hint: {h}");
    }
    if let Some(g) = &rep.guarantee {
        println!(
            "\nGuarantee ({:.2} s): x(0) certified up to {:.4} times it ({}: {}), L2 gain from the input to (x, u) ≤ {} ({})",
            g.seconds,
            g.certified_scale,
            g.certificate.name(),
            if g.initial_state_certified { "x(0) is inside the invariant ellipsoid" } else { "x(0) itself is not covered" },
            g.l2_gain.map_or("-".into(), |v| format!("{v:.4}")),
            g.l2_gain_status.name()
        );
    }
    if rep.metrics.len() < 2 {
        println!("\nno closed-loop simulation: the design is not usable");
        println!("\ntotal {:.3} s", rep.timings.total);
        return;
    }
    println!(
        "\nClosed loop at U = {} m/s, a = {}, h(0) = {}, α(0) = {}, {}{} ({:.3} s)",
        rep.settings.speed,
        rep.settings.params.a,
        rep.settings.initial_state[0],
        rep.settings.initial_state[1],
        match rep.settings.observer_start {
            ObserverStart::Zero => "observer from 0",
            ObserverStart::FromOutput => "observer from y(0)",
        },
        match rep.settings.weight_update {
            tpkit::sim::WeightUpdate::EveryStage => "",
            tpkit::sim::WeightUpdate::PerStep => ", weights held over each step",
        },
        rep.timings.simulate
    );
    println!("  {:<26} {:>12} {:>16} {:>16}", "metric (2 % band)", "paper", "ours: true p", "ours: estimated p");
    let m = &rep.metrics;
    let row = |name: &str, paper: &str, f: &dyn Fn(&tpkit::study::RunMetrics) -> String| {
        println!("  {:<26} {:>12} {:>16} {:>16}", name, paper, f(&m[0]), f(&m[1]));
    };
    // A run that did not complete has no metrics: shown as "-".
    let metric = |m: &Option<tpkit::sim::SignalMetrics>, f: &dyn Fn(&tpkit::sim::SignalMetrics) -> String| m.as_ref().map_or("-".into(), f);
    row("pitch settling time", "0.2 s", &|r| metric(&r.pitch, &|p| opt(p.settling_time, "s")));
    row("pitch oscillations", "none", &|r| metric(&r.pitch, &|p| p.oscillations.to_string()));
    row("pitch overshoot", "none", &|r| metric(&r.pitch, &|p| format!("{:.1} %", p.overshoot_percent)));
    row("plunge settling time", "0.75 s", &|r| metric(&r.plunge, &|p| opt(p.settling_time, "s")));
    row("plunge oscillations", "4", &|r| metric(&r.plunge, &|p| p.oscillations.to_string()));
    row("plunge max overshoot", "110 %", &|r| metric(&r.plunge, &|p| format!("{:.1} %", p.overshoot_percent)));
    row("max |u| (\"torque\")", "52", &|r| format!("{:.3}", r.peak_control));
    row("time outside Ω", "-", &|r| format!("{:.4} s", r.time_outside_domain));
    row("run", "-", &|r| if r.completed() { "completed".into() } else { "STOPPED".into() });
    println!("\ntotal {:.3} s", rep.timings.total);
}
