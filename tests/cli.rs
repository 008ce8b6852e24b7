//! The `tpkit` binary: the wing command writes its report and figures; bad flags get clear errors.

use std::process::Command;

fn tpkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tpkit"))
}

#[test]
fn wing_command_writes_report_and_figures() {
    let dir = std::env::temp_dir().join(format!("tpkit-cli-{}", std::process::id()));
    let out = tpkit()
        .args([
            "wing",
            "--grid",
            "14",
            "--t-final",
            "2",
            "--decay",
            "1.5",
            "--elastic-axis",
            "-0.45",
            "--relaxation",
            "tuan",
            "--max-speed",
            "150",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("pitch settling time"), "{stdout}");
    assert!(stdout.contains("tuan pairs, controller poles: speed ≤ 150 1/s") && stdout.contains("\nGuarantee ("), "{stdout}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["settings"]["relaxation"], "Tuan");
    assert_eq!(report["settings"]["pole_region"]["max_speed"].as_f64(), Some(150.0));
    // The guarantee is reported by default: where it holds and how well.
    assert!(report["guarantee"]["certified_scale"].as_f64().is_some_and(|b| b > 0.0), "{}", report["guarantee"]);
    assert!(report["guarantee"]["l2_gain"].as_f64().is_some_and(|g| g.is_finite() && g > 0.0), "{}", report["guarantee"]);
    assert_eq!(report["transform"]["ranks"], serde_json::json!([3, 2, 2, 2]));
    // The elastic axis is one parameter of the wing, with the quantities that follow it.
    let params = &report["settings"]["params"];
    assert_eq!(params["a"].as_f64(), Some(-0.45));
    assert!((params["x_alpha"].as_f64().unwrap() - (-0.3533 + 0.45)).abs() < 1e-12, "{params}");
    assert_eq!(report["metrics"].as_array().unwrap().len(), 2);
    // The table's computed columns are the report's numbers (the paper's column is fixed text).
    let row = stdout.lines().find(|l| l.trim_start().starts_with("pitch settling time")).expect("a pitch settling row");
    let cells: Vec<&str> = row.split("  ").map(str::trim).filter(|c| !c.is_empty()).collect();
    for (k, m) in report["metrics"].as_array().unwrap().iter().enumerate() {
        let want = match m["pitch"]["settling_time"].as_f64() {
            Some(t) => format!("{t:.3} s"),
            None => "-".into(),
        };
        assert_eq!(cells[2 + k], want, "run {k} in {row:?}");
    }
    let peak = stdout.lines().find(|l| l.contains("max |u|")).expect("a max |u| row");
    let peak_k = format!("{:.3}", report["metrics"][0]["peak_control"].as_f64().unwrap());
    assert!(peak.contains(&peak_k), "{peak:?} lacks {peak_k}");
    for f in ["weights", "response_true_state", "response_estimated"] {
        for ext in ["png", "svg"] {
            let p = dir.join(format!("{f}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} is missing or empty", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_weights_can_be_held_over_each_step_of_the_simulated_loop() {
    // The same design simulated with the weights at every RK4 stage and held per step: the
    // report says which, and the held run is near the other (first order in dt) but not it.
    let mut peaks = Vec::new();
    for (flag, name) in [("stage", "EveryStage"), ("step", "PerStep")] {
        let dir = std::env::temp_dir().join(format!("tpkit-cli-hold-{flag}-{}", std::process::id()));
        let out = tpkit()
            .args(["wing", "--grid", "14", "--decay", "1.5", "--t-final", "1", "--no-guarantee", "--weight-update", flag, "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(stdout.contains("weights held over each step"), flag == "step", "{stdout}");
        let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
        assert_eq!(report["settings"]["weight_update"], name);
        let m = report["metrics"].as_array().unwrap();
        assert!(m.iter().all(|r| r["status"] == "Completed"), "{m:?}");
        peaks.push(m.iter().map(|r| r["peak_control"].as_f64().unwrap()).collect::<Vec<_>>());
        let _ = std::fs::remove_dir_all(&dir);
    }
    for (every, held) in peaks[0].iter().zip(&peaks[1]) {
        let gap = (every - held).abs() / every.abs();
        assert!(gap > 0.0 && gap < 1e-2, "peak |u|: every stage {every}, held {held}");
    }
}

#[test]
fn bad_flags_get_clear_messages() {
    for (args, needle) in [
        (vec!["wing", "--decay", "fast"], "expected `max` or a non-negative number"),
        (vec!["wing", "--hull", "round"], "unknown hull kind `round`; expected one of: sn, nn, snnn"),
        (vec!["wing", "--relaxation", "lifted"], "unknown pair relaxation `lifted`; expected one of: plain, tuan, slack"),
        (vec!["wing", "--grid", "1"], "--grid"),
        (vec!["wing", "--dt", "-1"], "expected a positive number"),
        (vec!["wing", "--speed", "40", "--grid", "6"], "outside"),
        (vec!["wing", "--weight-update", "sometimes"], "unknown weight_update `sometimes`; expected one of: stage, step"),
    ] {
        let out = tpkit().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn an_infeasible_design_still_writes_its_report_and_exits_2() {
    let dir = std::env::temp_dir().join(format!("tpkit-cli-infeasible-{}", std::process::id()));
    // No common quadratic Lyapunov function gives the wing a decay rate of 50 s⁻¹.
    let out = tpkit().args(["wing", "--grid", "14", "--decay", "50", "--out"]).arg(&dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{stderr}");
    assert!(stderr.contains("no usable design"), "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let lmi = &report["lmi"];
    assert_eq!(lmi["failed_part"], "Controller", "{lmi}");
    assert!(["Infeasible", "InfeasibleInaccurate", "VerificationFailed"].contains(&lmi["status"].as_str().unwrap()), "{lmi}");
    assert!(lmi["hint"].as_str().unwrap().contains("controller"), "{lmi}");
    assert!(!lmi["controller"]["failing_blocks"].as_array().unwrap().is_empty() || lmi["status"] != "VerificationFailed");
    assert_eq!(report["metrics"].as_array().unwrap().len(), 0);
    assert!(dir.join("weights.png").exists(), "the figures that can be drawn are drawn");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn usage_errors_have_their_own_exit_code() {
    let out = tpkit().args(["wing", "--no-such-flag"]).output().unwrap();
    assert_eq!(out.status.code(), Some(64));
    let help = tpkit().args(["--help"]).output().unwrap();
    assert!(help.status.success());
    assert!(String::from_utf8_lossy(&help.stdout).contains("Exit codes"));
}

#[test]
fn bad_output_paths_fail_before_the_work_and_name_the_path() {
    // Regression: `--report DIR` failed after the whole run with a bare "Is a directory (os error
    // 21)", and `--report` did not create its parent.
    let dir = std::env::temp_dir().join(format!("tpkit-cli-paths-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let t = std::time::Instant::now();
    let out = tpkit().args(["wing", "--grid", "14", "--decay", "1.0", "--out"]).arg(&dir).arg("--report").arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains(&dir.display().to_string()) && err.contains("directory"), "{err}");
    assert!(!err.contains("lmi:"), "the check comes before the work: {err}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
    // A report in a directory that does not exist yet is created with its parent.
    let nested = dir.join("a/b/report.json");
    let out = tpkit()
        .args(["wing", "--grid", "14", "--decay", "1.0", "--t-final", "0.1", "--out"])
        .arg(dir.join("figs"))
        .arg("--report")
        .arg(&nested)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(nested.is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ladder_command_prints_the_table_and_writes_its_report() {
    let dir = std::env::temp_dir().join(format!("tpkit-ladder-{}", std::process::id()));
    let out = tpkit().args(["ladder", "--grid", "12", "--hulls", "cno", "--no-pdlf", "--out"]).arg(&dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("plain") && stdout.contains("refused") && stdout.contains("Pole-region designs"), "{stdout}");
    assert!(stdout.contains("On the slice U = 20 m/s"), "{stdout}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("ladder.json")).unwrap()).unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    for row in rows {
        let (plain, tuan) = (row["plain"]["rate"].as_f64().unwrap(), row["tuan"]["rate"].as_f64().unwrap());
        assert!(plain > 0.0 && tuan >= plain - 2e-3, "{row}");
        assert!(row["pdlf_pitch"].is_null());
        assert_eq!(row["pole_candidates"].as_array().unwrap().len(), 12);
    }
    let bad = tpkit().args(["ladder", "--hulls", "cnx"]).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("cno"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `tpkit wing --hull auto`: the hull of every mode chosen by the controller's largest verified
/// decay rate, the candidates and the gridded bound in report.json and on stdout (issue 19's
/// `hull(tp, "auto")` in the study, issue 18's `--hull auto`).
#[test]
fn wing_hull_auto_reports_the_candidates_and_the_bound() {
    let dir = std::env::temp_dir().join(format!("tpkit-cli-auto-{}", std::process::id()));
    let out = tpkit()
        .args(["wing", "--hull", "auto", "--grid", "12", "--t-final", "0.2", "--decay", "1.0", "--no-guarantee", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("hull chosen by the largest verified controller decay rate") && stdout.contains("gridded bound"), "{stdout}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let choice = &report["hull_choice"];
    let value = choice["value"].as_f64().unwrap();
    let values: Vec<f64> = choice["candidates"].as_array().unwrap().iter().filter_map(|c| c["value"].as_f64()).collect();
    assert!(values.len() >= 6 && values.iter().all(|&v| v <= value) && values.contains(&value), "{choice}");
    let refused = choice["bounds"][0]["refused"].as_f64().unwrap();
    assert!(value <= refused + 1e-9, "{choice}");
    // The chosen hull is what the study designed on: its vertex count is the report's.
    let chosen = choice["candidates"].as_array().unwrap().iter().find(|c| c["value"].as_f64() == Some(value)).unwrap();
    assert_eq!(chosen["vertices"], report["vertices"]);
    assert_eq!(report["settings"]["hull_auto"], true);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wing_design_paper_writes_the_frontier_and_the_binding_target() {
    let dir = std::env::temp_dir().join(format!("tpkit-cli-design-{}", std::process::id()));
    let out = tpkit()
        .args(["wing", "--design", "paper", "--design-hulls", "box", "--grid", "10", "--t-final", "1.5", "--no-guarantee", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("Design search") && stdout.contains("closest to the paper's targets"), "{stdout}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let d = &report["design_search"];
    let frontier = d["frontier"].as_array().unwrap();
    assert!(frontier.len() >= 8, "{d}");
    assert_eq!(d["ceilings"].as_array().unwrap().len(), 1);
    assert_eq!(d["ceilings"][0]["hull"]["Kind"], "box");
    // The study's report is the closest point's design: its true-state peak is the point's.
    let best = &frontier[d["best"].as_u64().unwrap() as usize];
    assert_eq!(report["metrics"][0]["peak_control"], best["peak_control"]);
    assert_eq!(report["settings"]["observer_start"], best["observer_start"]);
    assert!(frontier.iter().any(|p| p["pareto_plunge"] == true) && frontier.iter().any(|p| p["pareto_pitch"] == true));
    for f in ["frontier.png", "frontier.svg", "response_true_state.png"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
    // The search's hull list without the search, or a lever the search sets itself given with it,
    // is a usage error, not silently ignored.
    let out = tpkit().args(["wing", "--design-hulls", "box", "--grid", "6"]).output().unwrap();
    assert_eq!(out.status.code(), Some(64), "{}", String::from_utf8_lossy(&out.stderr));
    let out = tpkit().args(["wing", "--design", "paper", "--decay", "1.0", "--grid", "6"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(64) && err.contains("--decay"), "{err}");
}

#[test]
fn the_progress_bar_is_drawn_on_a_terminal_and_not_when_piped() {
    // A terminal from util-linux `script` (stdout and stderr on a pseudo-terminal).
    if Command::new("script").arg("--version").output().is_err() {
        eprintln!("skipped: no `script` (util-linux) to give the CLI a terminal");
        return;
    }
    let dir = std::env::temp_dir().join(format!("tpkit-cli-bar-{}", std::process::id()));
    let cmd = format!("{} wing --grid 14 --t-final 1 --out {}", env!("CARGO_BIN_EXE_tpkit"), dir.display());
    let tty = Command::new("script").args(["-qec", &cmd, "/dev/null"]).output().unwrap();
    let shown = String::from_utf8_lossy(&tty.stdout);
    assert!(tty.status.success(), "{shown}");
    assert!(shown.contains("decay-rate search (solves)") && shown.contains('█'), "no bar on a terminal:\n{shown}");
    // Piped: the same run draws nothing.
    let piped = tpkit().args(["wing", "--grid", "14", "--t-final", "1", "--out"]).arg(&dir).output().unwrap();
    assert!(piped.status.success());
    let (out, err) = (String::from_utf8_lossy(&piped.stdout), String::from_utf8_lossy(&piped.stderr));
    assert!(!out.contains('█') && !err.contains('█') && !err.contains("(solves)"), "a bar when piped:\n{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
