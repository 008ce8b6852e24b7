//! TP forms of the friction models (paper §4) and the figure command.

use tpkit::friction::friction_tp_forms;

#[test]
fn vertex_counts_convexity_and_exact_reconstruction() {
    let forms = friction_tp_forms().unwrap();
    assert_eq!(forms.len(), 6);
    for (f, models) in &forms {
        for (h, m) in f.hulls.iter().zip(models) {
            // Convexity of every hull, every mode.
            for n in 0..m.grid().dim() {
                let w = m.weights(n);
                for i in 0..w.nrows() {
                    let s: f64 = (0..w.ncols()).map(|j| w[(i, j)]).sum();
                    assert!((s - 1.0).abs() < 1e-12, "{} {}: SN", f.model, h.kind);
                    assert!((0..w.ncols()).all(|j| w[(i, j)] >= -1e-12), "{} {}: NN", f.model, h.kind);
                }
            }
            assert!(h.relative_error_exact <= 1e-9, "{} {}: {:e}", f.model, h.kind, h.relative_error_exact);
        }
        if f.model.starts_with("LuGre") {
            // Ranks (2, 2): a sampled scalar function of two variables has equal row and column
            // rank. The paper's 3 × 2 = 6 are the hull's vertices (no constant in the v weights).
            assert_eq!(f.ranks, vec![2, 2]);
            for h in &f.hulls {
                assert_eq!(h.vertices, vec![3, 2], "{}", h.kind);
            }
        } else {
            assert_eq!(f.ranks, vec![1], "{}", f.model);
            for h in &f.hulls {
                assert_eq!(h.vertices, vec![2], "{} {}", f.model, h.kind);
            }
        }
    }
}

#[test]
fn friction_command_writes_figures() {
    let dir = std::env::temp_dir().join(format!("tpkit-friction-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tpkit")).args(["friction", "--out"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["fig1_coulomb", "fig2abc_stribeck", "fig2d_lugre"] {
        for ext in ["png", "svg"] {
            let p = dir.join(format!("{f}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0) > 1000, "{}", p.display());
        }
    }
    assert!(dir.join("friction.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
