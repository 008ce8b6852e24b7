//! The `tpkit` binary: the wing command writes its report and figures; bad flags get clear errors.

use std::process::Command;

fn tpkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tpkit"))
}

#[test]
fn wing_command_writes_report_and_figures() {
    let dir = std::env::temp_dir().join(format!("tpkit-cli-{}", std::process::id()));
    let out = tpkit().args(["wing", "--grid", "14", "--t-final", "2", "--decay", "1.5", "--out"]).arg(&dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("pitch settling time") && stdout.contains("0.2 s"), "{stdout}");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["ranks"], serde_json::json!([3, 2, 2, 2]));
    assert_eq!(report["metrics"].as_array().unwrap().len(), 2);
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
fn bad_flags_get_clear_messages() {
    for (args, needle) in [
        (vec!["wing", "--decay", "fast"], "expected `max` or a non-negative number"),
        (vec!["wing", "--hull", "round"], "unknown hull type"),
        (vec!["wing", "--grid", "1"], "--grid"),
        (vec!["wing", "--dt", "-1"], "expected a positive number"),
        (vec!["wing", "--speed", "40", "--grid", "6"], "outside"),
    ] {
        let out = tpkit().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
