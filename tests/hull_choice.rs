//! Issue 19 on the paper's wing and on the TORA example: the hull chosen by the decay rate is at
//! least as good as every fixed kind (recomputed here independently of the choice's own table),
//! stays below the gridded bound, the stochastic hulls' decay rates no longer depend on the seed,
//! and the vertex-spread diagnostics flag the hulls whose vertices reach far beyond the samples.

use tpkit::core::hull::{HullChoiceSettings, HullKind, HullSettings, HullWarning, VERTEX_SPREAD_WARNING, convex_hull};
use tpkit::core::{Domain, Grid, TpModel, TransformSettings, tp_transform};
use tpkit::hull_choice::{HullObjective, auto_hull};
use tpkit::lmi::{DecayObjective, DecaySearchSettings};

fn tora(points: usize) -> TpModel {
    let omega = Domain::new(&[(-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4), (-0.5, 0.5)]).unwrap();
    let grid = Grid::equidistant(&omega, &[points; 2]).unwrap();
    tp_transform(&tpkit::studies::systems::tora().qlpv, &grid, &TransformSettings::default()).unwrap().0
}

fn wing(points: usize) -> TpModel {
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap();
    let grid = Grid::equidistant(&omega, &[points; 4]).unwrap();
    tp_transform(&tpkit::sim::AeroelasticWing::default().qlpv(), &grid, &TransformSettings::default()).unwrap().0
}

fn objective(max_rate: f64, tol: f64) -> DecayObjective {
    let mut d = DecayObjective::new(4, 1);
    d.search = DecaySearchSettings { tol, max_rate, ..Default::default() };
    d
}

/// The rate of `kind` on every mode, computed without the choice machinery.
fn fixed_rate(tp: &TpModel, kind: HullKind, d: &DecayObjective) -> Option<f64> {
    let (cvx, _) = convex_hull(tp, &[HullSettings::of(kind)]).unwrap();
    d.rate(&cvx).unwrap()
}

fn check_auto(tp: &TpModel, d: DecayObjective, settings: &HullChoiceSettings, fixed: &[HullKind]) -> tpkit::hull_choice::AutoHull {
    let auto = auto_hull(tp, &mut HullObjective::DecayRate(Box::new(d.clone())), settings, true).unwrap();
    let chosen = auto.choice.value;
    // The chosen model's rate, recomputed.
    let again = d.rate(&auto.choice.model).unwrap().unwrap();
    assert!((again - chosen).abs() <= 1e-9, "chosen {chosen} vs recomputed {again}");
    // A uniform fixed kind is a candidate only up to the choice's deduplication (weights that
    // agree to 10⁻⁶ are one option: on the wing's two-vertex modes box and CNO are the same
    // segment), so its model may differ from the candidate scored by that much, and each rate is
    // a search's result to its tolerance: the fixed kind may not beat the choice by more.
    for kind in fixed {
        let r = fixed_rate(tp, kind.clone(), &d);
        assert!(r.is_none_or(|r| r <= chosen + d.search.tol), "{kind}: {r:?} beats the choice {chosen}");
    }
    assert!(auto.choice.candidates.iter().all(|c| c.value.is_none_or(|v| v <= chosen)));
    for b in &auto.bounds {
        // The bound lies in [rate, refused]; no hull's verified rate may exceed `refused`.
        let refused = b.refused.expect("the bound's search stops below max_rate");
        assert!(chosen <= refused + 1e-9, "mode {}: the choice {chosen} exceeds the gridded bound's refused rate {refused}", b.mode);
    }
    auto
}

#[test]
fn auto_is_at_least_every_fixed_kind_on_the_tora_and_below_its_bound() {
    let tp = tora(101);
    let settings = HullChoiceSettings { seeds: vec![0, 1], ..Default::default() };
    check_auto(&tp, objective(5.0, 1e-3), &settings, &[HullKind::Snnn, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box]);
}

#[test]
fn auto_is_at_least_every_fixed_kind_on_the_wing_and_offers_polygons() {
    // A coarse grid and a 10⁻² tolerance keep this to a minute; `cargo run --release --example
    // auto_hull` is the full-size run (102⁴, 10⁻³).
    let tp = wing(17);
    // The default (CNO), the wing's best uniform kind (box: 2.656 s⁻¹ on 102⁴ against CNO's
    // 2.485) and a polygon; every kind is scored on the TORA above and in the full-size example.
    let kinds = vec![HullKind::Cno, HullKind::Box];
    let settings = HullChoiceSettings { kinds: kinds.clone(), seeds: vec![0], polygon_vertices: vec![5], passes: 1, ..Default::default() };
    let auto = check_auto(&tp, objective(4.0, 1e-2), &settings, &kinds);
    assert!(auto.choice.candidates.iter().any(|c| c.modes[0].kind == HullKind::Polygon(5) && c.vertices == 5 * 8));
}

/// Issue 19's TORA: with the Nelder–Mead multistart the largest decay rate depended on the seed
/// (CNO 0.078–0.135, MVS 0.114–0.220 over seeds 0–7; `cargo run --release --example hull_seeds`
/// against 5367e92); now the default seed's rate is within 5 % of the best of 8 seeds.
#[test]
fn the_tora_decay_rate_no_longer_depends_on_the_hull_seed() {
    let tp = tora(201);
    let d = objective(5.0, 1e-3);
    for kind in [HullKind::Cno, HullKind::Mvs] {
        let rates: Vec<f64> = (0..8)
            .map(|seed| {
                let (cvx, _) = convex_hull(&tp, &[HullSettings { kind: kind.clone(), seed, ..Default::default() }]).unwrap();
                d.rate(&cvx).unwrap().unwrap_or(0.0)
            })
            .collect();
        let best = rates.iter().copied().fold(0.0, f64::max);
        assert!(rates[0] >= 0.95 * best && rates[0] > 0.0, "{kind}: seed 0 {} vs best {best} ({rates:?})", rates[0]);
    }
}

#[test]
fn the_vertex_spread_flags_hulls_far_outside_the_samples() {
    for (tp, mode) in [(tora(101), 0), (wing(102), 0)] {
        let spread = |kind| {
            let (_, d) = convex_hull(&tp, &[HullSettings::of(kind)]).unwrap();
            let warned = d[mode].warnings.iter().any(|w| matches!(w, HullWarning::VerticesFarOutside { .. }));
            (d[mode].vertex_spread.unwrap(), warned)
        };
        let (snnn, cno, mvs) = (spread(HullKind::Snnn), spread(HullKind::Cno), spread(HullKind::Mvs));
        assert!(snnn.0 > VERTEX_SPREAD_WARNING && snnn.1, "SNNN {snnn:?}");
        assert!(cno.0 < 2.0 && !cno.1 && mvs.0 < 2.0 && !mvs.1, "CNO {cno:?} MVS {mvs:?}");
    }
}
