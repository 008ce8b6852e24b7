//! The wing-shaped 4-parameter 4 × 5 model: mask, detected mask and streaming all equal the dense
//! full-array HOSVD; the paper's ranks, and the calibration check of the friction singular values.

use tpkit::core::*;
use tpkit::sim::{AeroelasticWing, WingQlpv};

fn omega() -> Domain {
    Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap()
}

#[test]
fn wing_hosvd_paths_agree_with_full_array_hosvd() {
    let wing = AeroelasticWing::default().qlpv();
    // Unequal, even sizes so that no index mix-up can hide and no node sits on v = 0.
    let grid = Grid::equidistant(&omega(), &[9, 8, 10, 12]).unwrap();
    let full = hosvd_full(&sample(&wing, &grid, 1 << 30).unwrap(), &HosvdSettings::default()).unwrap();
    let given = hosvd(&wing, &grid, &HosvdSettings::default()).unwrap();
    assert_eq!(given.mask_used(), MaskUsed::Given);
    let detected = hosvd(&Masked { model: &wing, mask: None }, &grid, &HosvdSettings::default()).unwrap();
    assert_eq!(detected.mask_used(), MaskUsed::Detected);
    let streamed = hosvd(&wing, &grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 500, ..Default::default() }).unwrap();
    // Slabs of (α, v) at 9·8·20 doubles: the black box's single pass over the grid.
    let once = hosvd(&wing, &grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 4000, ..Default::default() }).unwrap();
    for h in [&given, &detected, &streamed, &once] {
        assert_eq!(h.ranks(), &[3, 2, 2, 2]);
        assert_eq!(h.ranks(), full.ranks());
        for n in 0..4 {
            for i in 0..h.ranks()[n] {
                let (a, b) = (h.singular_values()[n][i], full.singular_values()[n][i]);
                assert!((a - b).abs() <= 1e-9 * b, "mode {n} σ{i}: {a} vs {b}");
            }
            // Same subspace and, with the sign convention, the same vectors.
            let (u, v) = (h.u(n), full.u(n));
            for j in 0..u.ncols() {
                for i in 0..u.nrows() {
                    assert!((u[(i, j)] - v[(i, j)]).abs() < 1e-8, "mode {n} U[{i},{j}]");
                }
            }
        }
        let scale = full.core().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in h.core().iter().zip(full.core()) {
            assert!((a - b).abs() <= 1e-9 * scale);
        }
    }
    // The detector finds exactly the wing's structure.
    let mask = detect_dependencies(&Masked { model: &wing, mask: None }, &omega(), &ProbeSettings::default()).unwrap();
    assert_eq!(mask, WingQlpv::mask());
}

/// The paper's ranks on its grid (an independent fact of the model: span{1, U, U²}, {1, k_α},
/// {1, σ(ḣ)}, {1, σ(α̇)}), and a **calibration check**: the friction magnitudes F̄_h, F̄_α were
/// *fitted* so that these two singular values equal the paper's (docs/wing-model.md), so this
/// guards the calibration against a change of the model or the grid; it does not confirm the
/// model independently.
#[test]
fn paper_grid_ranks_and_friction_calibration_check() {
    let wing = AeroelasticWing::default().qlpv();
    let grid = Grid::equidistant(&omega(), &[102; 4]).unwrap();
    let (tp, rep) = tp_transform(&wing, &grid, &TransformSettings::default()).unwrap();
    assert_eq!(rep.ranks, vec![3, 2, 2, 2]);
    assert_eq!(tp.vertex_count(), 24);
    // Calibration check (values fitted, not predicted).
    assert!((rep.singular_values[2][1] - 1009.52).abs() < 0.01, "{}", rep.singular_values[2][1]);
    assert!((rep.singular_values[3][1] - 51.7953).abs() < 1e-3, "{}", rep.singular_values[3][1]);
    // Exact weights (eq. 10) reconstruct the model off the grid.
    let acc = rep.accuracy.unwrap();
    assert!(acc.max_abs_exact.unwrap() < 1e-10 * acc.max_abs_model);
}

/// The wing as a black box (no mask) by the cross approximation: the paper's ranks and the
/// full-grid singular values from a small share of the 102⁴ grid. The full-grid values come from
/// the model's own dependency mask, which the suite above shows equal to the full stream and the
/// dense HOSVD; on a 20⁴ grid the cross is also checked against the dense HOSVD itself.
#[test]
fn the_cross_approximation_finds_the_wing_from_a_small_share_of_the_grid() {
    let wing = AeroelasticWing::default().qlpv();
    let grid = Grid::equidistant(&omega(), &[102; 4]).unwrap();
    let masked = hosvd(&wing, &grid, &HosvdSettings::default()).unwrap();
    let black_box = HosvdSettings { mask: MaskSource::None, ..Default::default() };
    let (h, rep) = hosvd_cross(&wing, &grid, &black_box, &CrossSettings::default()).unwrap();
    assert_eq!(h.ranks(), &[3, 2, 2, 2]);
    for n in 0..4 {
        for i in 0..4 {
            let (a, b) = (h.singular_values()[n].get(i), masked.singular_values()[n].get(i));
            if i < h.ranks()[n] {
                assert!((a.unwrap() - b.unwrap()).abs() <= 1e-8 * b.unwrap(), "mode {n} σ{i}: {a:?} vs {b:?}");
            }
        }
    }
    assert!(rep.evaluations <= 20_000, "{} evaluations", rep.evaluations);
    assert_eq!(rep.grid_points, 102f64.powi(4));
    let check = rep.check.unwrap();
    assert!(check.max_abs_error <= 1e-10 * check.max_abs_model, "{check:?}");
    let small = Grid::equidistant(&omega(), &[20, 21, 22, 20]).unwrap();
    let dense = hosvd_full(&sample(&wing, &small, 1 << 30).unwrap(), &HosvdSettings::default()).unwrap();
    let (c, _) = hosvd_cross(&wing, &small, &black_box, &CrossSettings::default()).unwrap();
    assert_eq!(c.ranks(), dense.ranks());
    for n in 0..4 {
        for i in 0..c.ranks()[n] {
            let (a, b) = (c.singular_values()[n][i], dense.singular_values()[n][i]);
            assert!((a - b).abs() <= 1e-8 * b, "20⁴ mode {n} σ{i}: {a} vs {b}");
        }
        let (u, v) = (c.u(n), dense.u(n));
        for j in 0..u.ncols() {
            for i in 0..u.nrows() {
                assert!((u[(i, j)] - v[(i, j)]).abs() < 1e-8, "20⁴ mode {n} U[{i},{j}]");
            }
        }
    }
}
